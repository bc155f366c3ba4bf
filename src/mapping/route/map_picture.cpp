#include "autopilot/mapping/map_picture.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace autopilot::mapping::picture {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kInk(40, 40, 40);

// 1, 2 or 5 x 10^k at or below x.
double RoundDown(double x) {
  if (!(x > 0.0)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0}) {
    if (m * p <= x) return m * p;
  }
  return p;
}

std::string Number(double v) {
  char s[32];
  std::snprintf(s, sizeof(s), v >= 10.0 || v == std::floor(v) ? "%.0f" : "%.1f", v);
  return s;
}

}  // namespace

void DrawLabel(cv::Mat& img, cv::Point at, const std::string& text, const cv::Scalar& colour,
               double scale) {
  cv::putText(img, text, at, kFont, scale, cv::Scalar(255, 255, 255), 4, cv::LINE_AA);
  cv::putText(img, text, at, kFont, scale, colour, 1, cv::LINE_AA);
}

void DrawLegend(cv::Mat& img, const std::vector<LegendEntry>& entries, cv::Point at) {
  if (entries.empty()) return;
  constexpr int kRow = 18, kSwatch = 26, kPad = 6;
  int text_w = 0;
  for (const LegendEntry& e : entries) {
    int base = 0;
    text_w = std::max(text_w, cv::getTextSize(e.label, kFont, 0.42, 1, &base).width);
  }
  const cv::Rect box(at.x, at.y, kPad * 3 + kSwatch + text_w,
                     kPad * 2 + kRow * static_cast<int>(entries.size()));
  cv::Mat roi = img(box & cv::Rect(0, 0, img.cols, img.rows));
  roi = roi * 0.15 + cv::Scalar(255, 255, 255) * 0.85;
  cv::rectangle(img, box, cv::Scalar(160, 160, 160), 1);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const LegendEntry& e = entries[i];
    const int y = at.y + kPad + kRow * static_cast<int>(i) + kRow / 2;
    const cv::Point a(at.x + kPad, y), b(at.x + kPad + kSwatch, y), c((a.x + b.x) / 2, y);
    switch (e.mark) {
      case Mark::kLine: cv::line(img, a, b, e.colour, 2, cv::LINE_AA); break;
      case Mark::kThickLine: cv::line(img, a, b, e.colour, 4, cv::LINE_AA); break;
      case Mark::kDot: cv::circle(img, c, 6, e.colour, cv::FILLED, cv::LINE_AA); break;
      case Mark::kRing: cv::circle(img, c, 5, e.colour, 1, cv::LINE_AA); break;
      case Mark::kCross:
        cv::drawMarker(img, c, e.colour, cv::MARKER_TILTED_CROSS, 12, 2);
        break;
      case Mark::kStar: cv::drawMarker(img, c, e.colour, cv::MARKER_STAR, 14, 2); break;
      case Mark::kBox:
        cv::rectangle(img, cv::Rect(a.x, y - 6, kSwatch, 12), e.colour, cv::FILLED);
        break;
    }
    cv::putText(img, e.label, cv::Point(b.x + kPad, y + 5), kFont, 0.42, kInk, 1, cv::LINE_AA);
  }
}

void DrawScaleBar(cv::Mat& img, double px_per_m, cv::Point bottom_right) {
  if (!(px_per_m > 0.0)) return;
  const double metres = RoundDown(0.2 * img.cols / px_per_m);
  const int len = static_cast<int>(std::lround(metres * px_per_m));
  const cv::Point b(bottom_right.x, bottom_right.y - 6), a(b.x - len, b.y);
  cv::line(img, a, b, cv::Scalar(255, 255, 255), 6);
  cv::line(img, a, b, kInk, 2);
  cv::line(img, a + cv::Point(0, -6), a + cv::Point(0, 2), kInk, 2);
  cv::line(img, b + cv::Point(0, -6), b + cv::Point(0, 2), kInk, 2);
  DrawLabel(img, a + cv::Point(len / 2 - 14, -10), Number(metres) + " m", kInk, 0.45);
}

void DrawNorthArrow(cv::Mat& img, cv::Point top_right) {
  const cv::Point tip(top_right.x - 14, top_right.y + 4), base(tip.x, tip.y + 30);
  cv::arrowedLine(img, base, tip, cv::Scalar(255, 255, 255), 6, cv::LINE_AA, 0, 0.35);
  cv::arrowedLine(img, base, tip, kInk, 2, cv::LINE_AA, 0, 0.35);
  DrawLabel(img, cv::Point(tip.x - 6, base.y + 16), "N", kInk, 0.5);
}

cv::Mat WithTimeStrip(const cv::Mat& img, const std::vector<TimeSeries>& series,
                      int panel_height_px) {
  double t0 = 1e300, t1 = -1e300;
  for (const TimeSeries& s : series) {
    for (const auto& [t, v] : s.points) {
      t0 = std::min(t0, t);
      t1 = std::max(t1, t);
    }
  }
  if (!(t1 > t0)) return img;
  constexpr int kLeft = 48, kRight = 12, kAxis = 22;
  const int strip_h = panel_height_px * static_cast<int>(series.size()) + kAxis;
  cv::Mat out(img.rows + strip_h, img.cols, img.type(), cv::Scalar(255, 255, 255));
  img.copyTo(out(cv::Rect(0, 0, img.cols, img.rows)));
  const int x0 = kLeft, x1 = std::max(kLeft + 10, img.cols - kRight);
  const auto tx = [&](double t) {
    return x0 + static_cast<int>(std::lround((t - t0) / (t1 - t0) * (x1 - x0)));
  };
  for (std::size_t k = 0; k < series.size(); ++k) {
    const TimeSeries& s = series[k];
    const int top = img.rows + panel_height_px * static_cast<int>(k) + 4;
    const int bottom = top + panel_height_px - 8;
    double vmax = 0.0;
    for (const auto& [t, v] : s.points) vmax = std::max(vmax, v);
    vmax = vmax > 0.0 ? vmax * 1.1 : 1.0;
    const auto vy = [&](double v) {
      return bottom - static_cast<int>(std::lround(std::clamp(v / vmax, 0.0, 1.0) * (bottom - top)));
    };
    cv::rectangle(out, cv::Point(x0, top), cv::Point(x1, bottom), cv::Scalar(200, 200, 200), 1);
    cv::putText(out, Number(vmax / 1.1), cv::Point(4, vy(vmax / 1.1) + 4), kFont, 0.35, kInk, 1,
                cv::LINE_AA);
    cv::putText(out, "0", cv::Point(30, bottom + 4), kFont, 0.35, kInk, 1, cv::LINE_AA);
    for (std::size_t i = 1; i < s.points.size(); ++i) {
      cv::line(out, cv::Point(tx(s.points[i - 1].first), vy(s.points[i - 1].second)),
               cv::Point(tx(s.points[i].first), vy(s.points[i].second)), s.colour, 2, cv::LINE_AA);
    }
    cv::putText(out, s.label, cv::Point(x0 + 6, top + 14), kFont, 0.42, s.colour, 1, cv::LINE_AA);
  }
  // The time axis: ticks at a round step.
  const int axis_y = img.rows + panel_height_px * static_cast<int>(series.size()) + 2;
  const double step = RoundDown((t1 - t0) / 6.0);
  for (double t = std::ceil(t0 / step) * step; t <= t1 + 1e-9; t += step) {
    cv::line(out, cv::Point(tx(t), axis_y - 4), cv::Point(tx(t), axis_y), kInk, 1);
    cv::putText(out, Number(t), cv::Point(tx(t) - 8, axis_y + 13), kFont, 0.35, kInk, 1,
                cv::LINE_AA);
  }
  cv::putText(out, "time s", cv::Point(4, axis_y + 13), kFont, 0.35, kInk, 1, cv::LINE_AA);
  return out;
}

}  // namespace autopilot::mapping::picture
