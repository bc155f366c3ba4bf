// The route picture (OpenCV): buildings, ways by type, the route and its two ends.

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "autopilot/mapping/map_picture.hpp"
#include "autopilot/mapping/route_tool.hpp"

namespace autopilot::mapping {
namespace {

// BGR colours per highway type of the default profile; others grey.
cv::Scalar ColourOf(const std::string& highway) {
  if (highway == "footway" || highway == "pedestrian") return {60, 140, 230};
  if (highway == "path" || highway == "track") return {40, 110, 150};
  if (highway == "cycleway") return {200, 120, 40};
  if (highway == "service" || highway == "living_street") return {150, 150, 150};
  if (highway == "residential" || highway == "unclassified") return {90, 90, 90};
  if (highway == "steps") return {170, 70, 170};
  return {185, 185, 185};
}

}  // namespace

core::Status DrawRoutePng(const OsmMap& map, const Router& router, const Route* route,
                          const std::string& path, int max_side_px, const std::string& from,
                          const std::string& to) {
  if (max_side_px < 64 || max_side_px > 20000) {
    return core::InvalidArgumentError("png: max_side_px must be in [64, 20000]");
  }
  std::vector<cv::Point2d> xy(map.nodes.size());
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  for (std::size_t i = 0; i < map.nodes.size(); ++i) {
    router.ToXy(map.nodes[i].lat_deg, map.nodes[i].lon_deg, &xy[i].x, &xy[i].y);
  }
  // Frame the routable graph (and the route), not outlying untagged nodes.
  for (const GraphNode& n : router.graph().nodes()) {
    min_x = std::min(min_x, n.x_m);
    max_x = std::max(max_x, n.x_m);
    min_y = std::min(min_y, n.y_m);
    max_y = std::max(max_y, n.y_m);
  }
  if (route != nullptr) {
    for (const RouteWaypoint& w : route->waypoints) {
      min_x = std::min(min_x, w.x_m);
      max_x = std::max(max_x, w.x_m);
      min_y = std::min(min_y, w.y_m);
      max_y = std::max(max_y, w.y_m);
    }
  }
  const double margin_m = 20.0;
  min_x -= margin_m;
  min_y -= margin_m;
  max_x += margin_m;
  max_y += margin_m;
  const double scale = max_side_px / std::max(max_x - min_x, max_y - min_y);
  const int w = std::max(1, static_cast<int>(std::ceil((max_x - min_x) * scale)));
  const int h = std::max(1, static_cast<int>(std::ceil((max_y - min_y) * scale)));
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(245, 245, 245));
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround((x - min_x) * scale)),
                     static_cast<int>(std::lround((max_y - y) * scale)));
  };
  auto way_points = [&](const OsmWay& way) {
    std::vector<cv::Point> pts;
    for (std::int64_t id : way.node_ids) {
      const std::int64_t i = map.NodeIndex(id);
      if (i >= 0)
        pts.push_back(px(xy[static_cast<std::size_t>(i)].x, xy[static_cast<std::size_t>(i)].y));
    }
    return pts;
  };
  for (const OsmWay& way : map.ways) {
    if (FindTag(way.tags, "building") == nullptr) continue;
    const std::vector<cv::Point> pts = way_points(way);
    if (pts.size() < 3) continue;
    cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(205, 200, 195));
    cv::polylines(img, pts, true, cv::Scalar(150, 145, 140), 1, cv::LINE_AA);
  }
  for (const OsmWay& way : map.ways) {
    const std::string* highway = FindTag(way.tags, "highway");
    if (highway == nullptr) continue;
    const std::vector<cv::Point> pts = way_points(way);
    if (pts.size() >= 2) cv::polylines(img, pts, false, cv::Scalar(215, 215, 215), 1, cv::LINE_AA);
  }
  const RouteGraph& g = router.graph();
  const int way_px = std::max(1, static_cast<int>(std::lround(1.5 * scale)));
  for (std::size_t i = 0; i < g.edges().size(); ++i) {
    const GraphEdge& e = g.edges()[i];
    const GraphNode& a = g.nodes()[static_cast<std::size_t>(e.from)];
    const GraphNode& b = g.nodes()[static_cast<std::size_t>(e.to)];
    const cv::Scalar colour =
        router.IsBlocked(static_cast<std::int32_t>(i))
            ? cv::Scalar(0, 0, 0)
            : ColourOf(g.profile().highways[static_cast<std::size_t>(e.rule)].highway);
    cv::line(img, px(a.x_m, a.y_m), px(b.x_m, b.y_m), colour, way_px, cv::LINE_AA);
  }
  if (route != nullptr && !route->waypoints.empty()) {
    std::vector<cv::Point> pts;
    pts.reserve(route->waypoints.size());
    for (const RouteWaypoint& wp : route->waypoints) pts.push_back(px(wp.x_m, wp.y_m));
    cv::polylines(img, pts, false, cv::Scalar(30, 30, 220), std::max(2, way_px + 2), cv::LINE_AA);
    const int r = std::max(5, way_px * 3);
    cv::circle(img, pts.front(), r, cv::Scalar(40, 170, 40), cv::FILLED, cv::LINE_AA);
    cv::circle(img, pts.back(), r, cv::Scalar(200, 60, 20), cv::FILLED, cv::LINE_AA);
    picture::DrawLabel(img, pts.front() + cv::Point(r + 2, -r), from, cv::Scalar(40, 120, 40), 0.55);
    picture::DrawLabel(img, pts.back() + cv::Point(r + 2, -r), to, cv::Scalar(160, 40, 10), 0.55);
  }
  using picture::Mark;
  picture::DrawLegend(img,
                      {{"building", cv::Scalar(205, 200, 195), Mark::kBox},
                       {"footway / pedestrian", ColourOf("footway"), Mark::kThickLine},
                       {"path / track", ColourOf("path"), Mark::kThickLine},
                       {"cycleway", ColourOf("cycleway"), Mark::kThickLine},
                       {"service / living street", ColourOf("service"), Mark::kThickLine},
                       {"residential / unclassified", ColourOf("residential"), Mark::kThickLine},
                       {"steps", ColourOf("steps"), Mark::kThickLine},
                       {"other routable way", ColourOf(""), Mark::kThickLine},
                       {"blocked", cv::Scalar(0, 0, 0), Mark::kThickLine},
                       {"route", cv::Scalar(30, 30, 220), Mark::kThickLine},
                       {"start", cv::Scalar(40, 170, 40), Mark::kDot},
                       {"goal", cv::Scalar(200, 60, 20), Mark::kDot}},
                      cv::Point(8, 8));
  picture::DrawScaleBar(img, scale, cv::Point(img.cols - 12, img.rows - 8));
  picture::DrawNorthArrow(img, cv::Point(img.cols - 8, 8));
  try {
    if (!cv::imwrite(path, img)) return core::InvalidArgumentError("png: cannot write " + path);
  } catch (const cv::Exception& e) {
    return core::InvalidArgumentError("png: cannot write " + path + ": " + e.what());
  }
  return core::Status::Ok();
}

}  // namespace autopilot::mapping
