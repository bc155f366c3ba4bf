#pragma once
// What makes a map picture readable (OpenCV): a legend, a scale bar, a north arrow, labels with a
// halo, and a strip of time series under the map. Shared by the route picture (`autopilot route
// --png`) and the mission report (`--report`). Pictures are BGR, north up (the ENU map frame).
// Thread-safety: pure functions of their arguments.

#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

namespace autopilot::mapping::picture {

enum class Mark { kLine, kThickLine, kDot, kRing, kCross, kStar, kBox };

struct LegendEntry {
  std::string label;
  cv::Scalar colour;
  Mark mark = Mark::kLine;
};

// A boxed legend, one entry a row, its top-left corner at `at`.
void DrawLegend(cv::Mat& img, const std::vector<LegendEntry>& entries, cv::Point at);
// A bar of a round length (1, 2, 5 x 10^k m) near a fifth of the width, ending at `bottom_right`.
void DrawScaleBar(cv::Mat& img, double px_per_m, cv::Point bottom_right);
// An arrow up with "N" under `top_right`.
void DrawNorthArrow(cv::Mat& img, cv::Point top_right);
// Text at `at` (its baseline's left end) on a white halo, so it reads over any map.
void DrawLabel(cv::Mat& img, cv::Point at, const std::string& text, const cv::Scalar& colour,
               double scale = 0.5);

struct TimeSeries {
  std::string label;  // with its unit, e.g. "speed m/s"
  cv::Scalar colour;
  std::vector<std::pair<double, double>> points;  // (t s, value), t increasing
};
// `img` with a strip under it, one panel per series (its own value axis from 0 to its max),
// a shared time axis in s.
cv::Mat WithTimeStrip(const cv::Mat& img, const std::vector<TimeSeries>& series,
                      int panel_height_px = 70);

}  // namespace autopilot::mapping::picture
