#include "autopilot/mapping/drivable_edges.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace autopilot::mapping {
namespace {

constexpr int kMaxCells = 40000;
constexpr int kShift = 4;  // sub-cell precision of the drawn lines and polygons (1/16 cell)

struct Shape {
  std::vector<Eigen::Vector2d> points;
  double half_width_m = 0.0;  // > 0: a buffered line; 0: a filled polygon
};

}  // namespace

DrivableEdges ExtractDrivableEdges(const OsmMap& map, const GeoOrigin& origin,
                                   const std::map<std::string, double>& way_width_m,
                                   double resolution_m) {
  DrivableEdges out;
  if (!(resolution_m > 0.0)) return out;
  const GeographicLib::LocalCartesian frame(origin.lat_deg, origin.lon_deg, origin.alt_m);
  std::vector<Shape> shapes;
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const OsmWay& way : map.ways) {
    Shape shape;
    const std::string* highway = FindTag(way.tags, "highway");
    if (highway != nullptr) {
      const auto w = way_width_m.find(*highway);
      if (w == way_width_m.end() || !(w->second > 0.0)) continue;
      shape.half_width_m = 0.5 * w->second;
    } else {
      const std::string* amenity = FindTag(way.tags, "amenity");
      const std::string* parking = FindTag(way.tags, "parking");
      const bool closed = way.node_ids.size() >= 4 && way.node_ids.front() == way.node_ids.back();
      if (amenity == nullptr || *amenity != "parking" || !closed ||
          (parking != nullptr && *parking != "surface")) {
        continue;
      }
    }
    for (const std::int64_t id : way.node_ids) {
      const OsmNode* n = map.FindNode(id);
      if (n == nullptr) continue;
      double x = 0.0, y = 0.0, z = 0.0;
      frame.Forward(n->lat_deg, n->lon_deg, origin.alt_m, x, y, z);
      shape.points.emplace_back(x, y);
    }
    if (shape.points.size() < (shape.half_width_m > 0.0 ? 2U : 3U)) {
      ++out.skipped_ways;
      continue;
    }
    for (const Eigen::Vector2d& p : shape.points) {
      lo = lo.cwiseMin(p - Eigen::Vector2d::Constant(shape.half_width_m));
      hi = hi.cwiseMax(p + Eigen::Vector2d::Constant(shape.half_width_m));
    }
    (shape.half_width_m > 0.0 ? out.ways : out.parking_areas)++;
    shapes.push_back(std::move(shape));
  }
  if (shapes.empty()) return out;

  // Two cells of margin keep every outline off the raster's border.
  const Eigen::Vector2d origin_xy = lo - Eigen::Vector2d::Constant(2.0 * resolution_m);
  const double cols_d = std::ceil((hi.x() - origin_xy.x()) / resolution_m) + 2.0;
  const double rows_d = std::ceil((hi.y() - origin_xy.y()) / resolution_m) + 2.0;
  if (cols_d > kMaxCells || rows_d > kMaxCells) {
    out.too_large = true;
    return out;
  }
  cv::Mat surface(static_cast<int>(rows_d), static_cast<int>(cols_d), CV_8U, cv::Scalar(0));
  const double scale = (1 << kShift) / resolution_m;
  // Cell (c, r) covers [c, c + 1) x [r, r + 1) cells from origin_xy; OpenCV's pixel centres
  // are integers, so a point maps to (x - origin) / res - 0.5.
  const auto fixed = [&](const Eigen::Vector2d& p) {
    return cv::Point(
        static_cast<int>(std::lround((p.x() - origin_xy.x()) * scale - 0.5 * (1 << kShift))),
        static_cast<int>(std::lround((p.y() - origin_xy.y()) * scale - 0.5 * (1 << kShift))));
  };
  for (const Shape& s : shapes) {
    if (s.half_width_m > 0.0) {
      // Each capsule exactly: the cells whose centre lies within the half width of the segment
      // (OpenCV's thick lines come out a cell wider on one side than on the other).
      const double r = s.half_width_m;
      for (std::size_t i = 0; i + 1 < s.points.size(); ++i) {
        const Eigen::Vector2d a = (s.points[i] - origin_xy) / resolution_m;
        const Eigen::Vector2d b = (s.points[i + 1] - origin_xy) / resolution_m;
        const Eigen::Vector2d ab = b - a;
        const double rc = r / resolution_m;
        const int c0 = std::max(0, static_cast<int>(std::floor(std::min(a.x(), b.x()) - rc)));
        const int c1 =
            std::min(surface.cols - 1, static_cast<int>(std::ceil(std::max(a.x(), b.x()) + rc)));
        const int r0 = std::max(0, static_cast<int>(std::floor(std::min(a.y(), b.y()) - rc)));
        const int r1 =
            std::min(surface.rows - 1, static_cast<int>(std::ceil(std::max(a.y(), b.y()) + rc)));
        const double len2 = std::max(1e-12, ab.squaredNorm());
        for (int row = r0; row <= r1; ++row) {
          std::uint8_t* line = surface.ptr<std::uint8_t>(row);
          for (int col = c0; col <= c1; ++col) {
            const Eigen::Vector2d q(col + 0.5, row + 0.5);
            const double t = std::clamp((q - a).dot(ab) / len2, 0.0, 1.0);
            if ((a + t * ab - q).squaredNorm() <= rc * rc) line[col] = 255;
          }
        }
      }
    } else {
      std::vector<cv::Point> poly;
      for (const Eigen::Vector2d& p : s.points) poly.push_back(fixed(p));
      cv::fillPoly(surface, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255), cv::LINE_8,
                   kShift);
    }
  }
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;  // next, previous, first child, parent
  cv::findContours(surface, contours, hierarchy, cv::RETR_TREE, cv::CHAIN_APPROX_NONE);
  for (std::size_t k = 0; k < contours.size(); ++k) {
    const auto& contour = contours[k];
    int depth = 0;
    for (int parent = hierarchy[k][3]; parent >= 0;
         parent = hierarchy[static_cast<std::size_t>(parent)][3]) {
      ++depth;
    }
    std::vector<cv::Point> simple;
    cv::approxPolyDP(contour, simple, 0.5, true);
    if (simple.size() < 3) continue;
    // The contour runs through the outermost surface cells' centres; the edge is half a cell
    // farther out, on the side where the surface ends (outer outlines and holes alike).
    const auto drivable = [&](double c, double r) {
      const int ci = static_cast<int>(std::lround(c)), ri = static_cast<int>(std::lround(r));
      return ci >= 0 && ri >= 0 && ci < surface.cols && ri < surface.rows &&
             surface.at<std::uint8_t>(ri, ci) != 0;
    };
    std::vector<Eigen::Vector2d> ring;
    ring.reserve(simple.size());
    for (std::size_t i = 0; i < simple.size(); ++i) {
      const cv::Point& prev = simple[(i + simple.size() - 1) % simple.size()];
      const cv::Point& next = simple[(i + 1) % simple.size()];
      Eigen::Vector2d n(-(next.y - prev.y), next.x - prev.x);
      const Eigen::Vector2d p(simple[i].x, simple[i].y);
      if (n.norm() > 0.0) {
        n.normalize();
        if (drivable(p.x() + 1.5 * n.x(), p.y() + 1.5 * n.y())) n = -n;
      }
      const Eigen::Vector2d q = p + 0.5 * n;
      ring.emplace_back(origin_xy.x() + (q.x() + 0.5) * resolution_m,
                        origin_xy.y() + (q.y() + 0.5) * resolution_m);
    }
    out.rings.push_back(std::move(ring));
    out.depth.push_back(depth);
  }
  return out;
}

}  // namespace autopilot::mapping
