#include "autopilot/sim/mission_report.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "autopilot/mapping/map_picture.hpp"

namespace autopilot::sim {

namespace picture = mapping::picture;

core::Status WriteMissionReport(const std::string& path, const mapping::RouteGraph& graph,
                                const World* world, const MissionTrace& trace,
                                const std::string& caption, int max_side_px) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e18);
  Eigen::Vector2d hi = -lo;
  const auto grow = [&](const std::vector<Eigen::Vector2d>& pts) {
    for (const auto& p : pts) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  };
  for (const auto& r : trace.routes) grow(r);
  grow(trace.estimate);
  grow(trace.truth);
  if (!(lo.x() <= hi.x())) return core::InvalidArgumentError("report: nothing to draw");
  constexpr double kMarginM = 15.0;
  lo -= Eigen::Vector2d::Constant(kMarginM);
  hi += Eigen::Vector2d::Constant(kMarginM);
  const double span = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  const double px_per_m = std::min(20.0, max_side_px / span);
  const int w = static_cast<int>(std::ceil((hi.x() - lo.x()) * px_per_m));
  const int h = static_cast<int>(std::ceil((hi.y() - lo.y()) * px_per_m)) + 30;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(245, 245, 245));
  const auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround((x - lo.x()) * px_per_m)),
                     static_cast<int>(std::lround((hi.y() - y) * px_per_m)) + 30);
  };
  const auto pv = [&](const Eigen::Vector2d& p) { return px(p.x(), p.y()); };
  const auto thick = [&](double m) {
    return std::max(1, static_cast<int>(std::lround(m * px_per_m)));
  };
  if (world != nullptr) {
    for (const sim::DrivableSegment& s : world->drivable_segments())
      cv::line(img, px(s.a.x_m, s.a.y_m), px(s.b.x_m, s.b.y_m), cv::Scalar(215, 215, 215),
               thick(2 * s.half_width_m));
    for (const sim::Solid& s : world->solids()) {
      std::vector<cv::Point> ring;
      for (const sim::Point2& p : s.ring) ring.push_back(px(p.x_m, p.y_m));
      const cv::Scalar colour = s.kind == sim::HitKind::kBuilding    ? cv::Scalar(120, 120, 120)
                                : s.kind == sim::HitKind::kParkedCar ? cv::Scalar(40, 40, 200)
                                                                     : cv::Scalar(60, 120, 160);
      cv::fillPoly(img, std::vector<std::vector<cv::Point>>{ring}, colour);
    }
    for (const sim::Circle& c : world->bins())
      cv::circle(img, px(c.centre.x_m, c.centre.y_m), thick(c.radius_m), cv::Scalar(0, 140, 255),
                 cv::FILLED);
  }
  for (const mapping::GraphEdge& e : graph.edges()) {
    const auto& a = graph.nodes()[static_cast<std::size_t>(e.from)];
    const auto& b = graph.nodes()[static_cast<std::size_t>(e.to)];
    cv::line(img, px(a.x_m, a.y_m), px(b.x_m, b.y_m), cv::Scalar(170, 170, 170), 1, cv::LINE_AA);
  }
  const auto polyline = [&](const std::vector<Eigen::Vector2d>& pts, const cv::Scalar& c, int t) {
    for (std::size_t i = 1; i < pts.size(); ++i)
      cv::line(img, pv(pts[i - 1]), pv(pts[i]), c, t, cv::LINE_AA);
  };
  for (std::size_t i = 0; i < trace.routes.size(); ++i)
    polyline(trace.routes[i], i == 0 ? cv::Scalar(200, 120, 0) : cv::Scalar(230, 180, 90), 3);
  polyline(trace.truth, cv::Scalar(0, 160, 0), 2);
  polyline(trace.estimate, cv::Scalar(0, 200, 230), 1);
  for (const auto& p : trace.avoided) cv::circle(img, pv(p), 5, cv::Scalar(200, 0, 200), 1);
  for (const auto& p : trace.blocked)
    cv::drawMarker(img, pv(p), cv::Scalar(0, 0, 255), cv::MARKER_TILTED_CROSS, 14, 2);
  if (!trace.routes.empty() && !trace.routes.front().empty()) {
    const cv::Point s = pv(trace.routes.front().front());
    cv::circle(img, s, 7, cv::Scalar(0, 120, 0), cv::FILLED);
    picture::DrawLabel(img, s + cv::Point(10, -8),
                       trace.start_name.empty() ? "start" : trace.start_name,
                       cv::Scalar(0, 100, 0));
  }
  if (trace.goal) {
    const cv::Point g = pv(*trace.goal);
    cv::drawMarker(img, g, cv::Scalar(0, 0, 0), cv::MARKER_STAR, 18, 2);
    picture::DrawLabel(img, g + cv::Point(12, 16),
                       trace.goal_name.empty() ? "goal" : trace.goal_name, cv::Scalar(0, 0, 0));
  }
  cv::putText(img, caption.substr(0, 140), cv::Point(5, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  using picture::Mark;
  std::vector<picture::LegendEntry> legend;
  if (world != nullptr) {
    legend.push_back({"drivable surface", cv::Scalar(215, 215, 215), Mark::kBox});
    legend.push_back({"building", cv::Scalar(120, 120, 120), Mark::kBox});
    legend.push_back({"parked car", cv::Scalar(40, 40, 200), Mark::kBox});
    legend.push_back({"other obstacle", cv::Scalar(60, 120, 160), Mark::kBox});
    legend.push_back({"bin", cv::Scalar(0, 140, 255), Mark::kDot});
  }
  legend.push_back({"routable way", cv::Scalar(170, 170, 170), Mark::kLine});
  legend.push_back({"route", cv::Scalar(200, 120, 0), Mark::kThickLine});
  if (trace.routes.size() > 1) legend.push_back({"re-route", cv::Scalar(230, 180, 90), Mark::kThickLine});
  if (!trace.truth.empty()) legend.push_back({"driven (truth)", cv::Scalar(0, 160, 0), Mark::kLine});
  legend.push_back({"driven (estimate)", cv::Scalar(0, 200, 230), Mark::kLine});
  if (!trace.avoided.empty()) legend.push_back({"avoided an obstacle", cv::Scalar(200, 0, 200), Mark::kRing});
  if (!trace.blocked.empty()) legend.push_back({"way blocked", cv::Scalar(0, 0, 255), Mark::kCross});
  legend.push_back({"start", cv::Scalar(0, 120, 0), Mark::kDot});
  legend.push_back({"goal", cv::Scalar(0, 0, 0), Mark::kStar});
  picture::DrawLegend(img, legend, cv::Point(6, 34));
  picture::DrawScaleBar(img, px_per_m, cv::Point(img.cols - 12, img.rows - 8));
  picture::DrawNorthArrow(img, cv::Point(img.cols - 8, 34));
  std::vector<picture::TimeSeries> strip;
  picture::TimeSeries speed{"speed m/s", cv::Scalar(200, 120, 0), {}};
  picture::TimeSeries clearance{"clearance to the nearest obstacle m (5: 5 or more)", cv::Scalar(0, 120, 200), {}};
  for (const MissionTrace::Sample& s : trace.timeline) {
    speed.points.emplace_back(s.t_s, s.speed_mps);
    if (s.clearance_m >= 0.0) clearance.points.emplace_back(s.t_s, std::min(s.clearance_m, 5.0));
  }
  if (speed.points.size() > 1) strip.push_back(speed);
  if (clearance.points.size() > 1) strip.push_back(clearance);
  if (!strip.empty()) img = picture::WithTimeStrip(img, strip);
  try {
    if (!cv::imwrite(path, img)) return core::InternalError("report: cannot write " + path);
  } catch (const cv::Exception& e) {
    return core::InternalError("report: " + path + ": " + e.what());
  }
  return core::Status::Ok();
}

}  // namespace autopilot::sim
