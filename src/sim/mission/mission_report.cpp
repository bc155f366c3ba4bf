#include "autopilot/sim/mission_report.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace autopilot::sim {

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
  if (!trace.routes.empty() && !trace.routes.front().empty())
    cv::circle(img, pv(trace.routes.front().front()), 7, cv::Scalar(0, 120, 0), cv::FILLED);
  if (trace.goal) cv::drawMarker(img, pv(*trace.goal), cv::Scalar(0, 0, 0), cv::MARKER_STAR, 18, 2);
  cv::putText(img, caption.substr(0, 140), cv::Point(5, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  try {
    if (!cv::imwrite(path, img)) return core::InternalError("report: cannot write " + path);
  } catch (const cv::Exception& e) {
    return core::InternalError("report: " + path + ": " + e.what());
  }
  return core::Status::Ok();
}

}  // namespace autopilot::sim
