#include "autopilot/estimation/map_matcher.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace autopilot::estimation {
namespace {

// A variance that says "the map does not tell": the EKF's update then leaves that direction to
// the other sources.
constexpr double kUninformativeVarM2 = 1e4;
constexpr double kUninformativeVarRad2 = 1.0;
// A direction whose landscape spread is wider than this is left to the other sources.
constexpr double kLooseStddevM = 1.0;
// The seen-through check: 1-degree beams; a pose with fewer beams onto a mapped wall is not
// judged by it.
constexpr int kBeams = 360;
constexpr int kMinCheckedBeams = 20;

struct SeenThrough {
  int beams = 0;    // beams with a mapped wall in reach, not hidden by a nearer return alone
  int through = 0;  // of them, no return at the wall (none, or only beyond it)
};

// `points` in base_link; the pose at (col, row) cells of `dist` (the walls' distance field, in
// cells), heading `yaw`.
SeenThrough SeenThroughAt(const MapMatcher::Options& o, const std::vector<Eigen::Vector2d>& points,
                          const cv::Mat& dist, double col, double row, double yaw) {
  const double res = o.resolution_m;
  const auto bin = [](double bearing) {
    const double u = (bearing + M_PI) / (2.0 * M_PI);
    return std::clamp(static_cast<int>(std::floor(u * kBeams)), 0, kBeams - 1);
  };
  // Per beam, the ranges of all the scan's points in range (not only the decimated ones).
  std::vector<std::vector<float>> seen(kBeams);
  for (const Eigen::Vector2d& p : points) {
    seen[static_cast<std::size_t>(bin(std::atan2(p.y(), p.x())))].push_back(
        static_cast<float>(p.norm()));
  }
  SeenThrough out;
  const double reach_m = o.seen_through_reach * o.max_range_m;
  for (int b = 0; b < kBeams; ++b) {
    // The first mapped wall along the beam's centre, within a cell of it.
    const double a = yaw - M_PI + (b + 0.5) * 2.0 * M_PI / kBeams;
    const double dc = std::cos(a) / res, dr = std::sin(a) / res;
    double wall_m = -1.0;
    for (double r = o.min_range_m; r <= reach_m; r += 0.5 * res) {
      const int c = static_cast<int>(std::floor(col + r * dc));
      const int w = static_cast<int>(std::floor(row + r * dr));
      if (c < 0 || c >= dist.cols || w < 0 || w >= dist.rows) break;
      if (dist.at<float>(w, c) <= 1.0F) {
        wall_m = r;
        break;
      }
    }
    if (wall_m < 0.0) continue;
    // The scan on this beam and its neighbours (a wall met at a grazing angle spans beams): a
    // return at the wall confirms it, a nearer one is something in front of it, and only
    // returns from beyond it, or none, say the beam went through where the map has a wall.
    const double tol_m = std::max(o.seen_through_tolerance_m, 0.05 * wall_m);
    bool at = false, nearer = false;
    for (int k = b - 1; k <= b + 1; ++k) {
      for (float r : seen[static_cast<std::size_t>((k + kBeams) % kBeams)]) {
        if (std::abs(r - wall_m) <= tol_m) at = true;
        if (r < wall_m - tol_m) nearer = true;
      }
    }
    if (!at && nearer) continue;
    ++out.beams;
    if (!at) ++out.through;
  }
  return out;
}

}  // namespace

core::Status MapMatcher::Options::Validate() const {
  const auto bad = [](const char* what) { return core::InvalidArgumentError(what); };
  if (!(resolution_m >= 0.01 && resolution_m <= 0.5))
    return bad("resolution_m must be in [0.01, 0.5]");
  if (!(search_radius_m > 0 && search_radius_m <= 30))
    return bad("search_radius_m must be in (0, 30]");
  if (!(prior_sigmas >= 0 && prior_sigmas <= 10)) return bad("prior_sigmas must be in [0, 10]");
  if (!(max_search_radius_m >= search_radius_m && max_search_radius_m <= 30))
    return bad("max_search_radius_m must be in [search_radius_m, 30]");
  if (!(search_step_m >= resolution_m && search_step_m <= 2))
    return bad("search_step_m must be in [resolution_m, 2]");
  if (!(yaw_window_rad >= 0 && yaw_window_rad <= 1)) return bad("yaw_window_rad must be in [0, 1]");
  if (!(yaw_step_rad > 0 && yaw_step_rad <= 0.5)) return bad("yaw_step_rad must be in (0, 0.5]");
  if (!(sigma_m > 0 && sigma_m <= 2)) return bad("sigma_m must be in (0, 2]");
  if (!(inlier_distance_m > 0 && inlier_distance_m <= 2))
    return bad("inlier_distance_m must be in (0, 2]");
  if (min_inliers < 3 || min_inliers > 100000) return bad("min_inliers must be in [3, 100000]");
  if (!(min_inlier_fraction >= 0 && min_inlier_fraction <= 1))
    return bad("min_inlier_fraction must be in [0, 1]");
  if (!(min_range_m >= 0 && max_range_m > min_range_m && max_range_m <= 100))
    return bad("need 0 <= min_range_m < max_range_m <= 100");
  if (max_points < 10 || max_points > 100000) return bad("max_points must be in [10, 100000]");
  if (!(ambiguity_fraction > 0 && ambiguity_fraction < 1))
    return bad("ambiguity_fraction must be in (0, 1)");
  if (!(max_stddev_m > 0 && max_stddev_m <= 100)) return bad("max_stddev_m must be in (0, 100]");
  if (!(side_probe_m > 0 && side_probe_m <= 2)) return bad("side_probe_m must be in (0, 2]");
  if (!(building_margin_m >= 0 && building_margin_m <= 2))
    return bad("building_margin_m must be in [0, 2]");
  if (!(max_seen_through_fraction > 0 && max_seen_through_fraction <= 1))
    return bad("max_seen_through_fraction must be in (0, 1]");
  if (!(seen_through_reach > 0 && seen_through_reach <= 1))
    return bad("seen_through_reach must be in (0, 1]");
  if (!(seen_through_tolerance_m > 0 && seen_through_tolerance_m <= 2))
    return bad("seen_through_tolerance_m must be in (0, 2]");
  return core::Status::Ok();
}

MapMatcher::Options MapMatcher::RoadEdgeOptions() {
  Options o;
  o.sigma_m = 0.2;
  o.inlier_distance_m = 0.25;
  o.min_inliers = 12;
  o.max_range_m = 8.5;
  return o;
}

core::StatusOr<MapMatcher> MapMatcher::Create(std::vector<std::vector<Eigen::Vector2d>> walls,
                                              const Options& options, std::vector<int> area_depth,
                                              LidarWallMap lidar_map) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  if (!area_depth.empty() && area_depth.size() != walls.size()) {
    return core::InvalidArgumentError("map matcher: one area depth per ring, or none");
  }
  if (lidar_map.width > 0) {
    if (!area_depth.empty()) {
      return core::InvalidArgumentError("map matcher: a lidar map has no sides; not with areas");
    }
    if (lidar_map.height <= 0 || !lidar_map.origin.allFinite() || !(lidar_map.cell_m > 0.0) ||
        lidar_map.cells.size() != static_cast<std::size_t>(lidar_map.width) *
                                      static_cast<std::size_t>(lidar_map.height)) {
      return core::InvalidArgumentError(
          "map matcher: a lidar map needs width x height cells, a finite origin and a cell size");
    }
    for (const std::uint8_t c : lidar_map.cells) {
      if (c > LidarWallMap::kOccupied) {
        return core::InvalidArgumentError("map matcher: a lidar map cell is not unknown, free or "
                                          "occupied");
      }
    }
  }
  // An occupied cell is a wall where it faces free space (a free cell among its 8 neighbours):
  // the lidar saw that face. Where the wall is thicker than the face (occupied behind it, away
  // from the free side) its point is the face cell's back edge: in front of the surface the
  // passing beams clear the cells, behind it nothing clears the endpoints that range noise and
  // pose errors put there, so the grid draws a wall from about its surface backwards. The
  // cells behind a face stay seen, but match nothing.
  std::vector<Eigen::Vector2d> faces;
  if (lidar_map.width > 0) {
    const LidarWallMap& m = lidar_map;
    const auto at = [&](int ix, int iy) -> std::uint8_t {
      if (ix < 0 || iy < 0 || ix >= m.width || iy >= m.height) return LidarWallMap::kUnknown;
      return m.cells[static_cast<std::size_t>(iy) * static_cast<std::size_t>(m.width) +
                     static_cast<std::size_t>(ix)];
    };
    for (int iy = 0; iy < m.height; ++iy) {
      for (int ix = 0; ix < m.width; ++ix) {
        if (at(ix, iy) != LidarWallMap::kOccupied) continue;
        int fx = 0, fy = 0, free_neighbours = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            if (at(ix + dx, iy + dy) != LidarWallMap::kFree) continue;
            fx += dx;
            fy += dy;
            ++free_neighbours;
          }
        }
        if (free_neighbours == 0) continue;
        // Into the wall: away from the free side, one cell a step (diagonal too).
        const int longest = std::max(std::abs(fx), std::abs(fy));
        const auto step = [longest](int f) {
          return longest == 0 ? 0 : -static_cast<int>(std::lround(static_cast<double>(f) / longest));
        };
        const int sx = step(fx), sy = step(fy);
        const bool thick = (sx != 0 || sy != 0) && at(ix + sx, iy + sy) == LidarWallMap::kOccupied;
        const double half_run = thick ? 0.5 : 0.0;
        faces.push_back(m.origin + m.cell_m * Eigen::Vector2d(ix + 0.5 + half_run * sx,
                                                              iy + 0.5 + half_run * sy));
      }
    }
    std::sort(faces.begin(), faces.end(),
              [](const Eigen::Vector2d& l, const Eigen::Vector2d& r) { return l.x() < r.x(); });
  }
  std::vector<Segment> segments;
  for (const auto& ring : walls) {
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Eigen::Vector2d& a = ring[i];
      const Eigen::Vector2d& b = ring[(i + 1) % ring.size()];
      if (!a.allFinite() || !b.allFinite()) {
        return core::InvalidArgumentError("map matcher: a wall vertex is not finite");
      }
      if ((a - b).norm() > 1e-6) segments.push_back({a, b});
    }
  }
  std::vector<std::vector<Eigen::Vector2d>> areas, solids;
  if (!area_depth.empty()) {
    areas = std::move(walls);
  } else if (options.solid_buildings) {
    for (auto& ring : walls) {
      if (ring.size() >= 3) solids.push_back(std::move(ring));  // fewer: a wall, no inside
    }
  }
  return MapMatcher(std::move(segments), std::move(lidar_map), std::move(faces), options,
                    std::move(areas),
                    std::move(area_depth), std::move(solids));
}

double MapMatcher::SearchRadius(double prior_stddev_m) const {
  const Options& o = options_;
  if (!(prior_stddev_m > 0.0)) return o.search_radius_m;  // NaN too
  return std::clamp(o.prior_sigmas * prior_stddev_m, o.search_radius_m, o.max_search_radius_m);
}

MapMatch MapMatcher::Match(const std::vector<Eigen::Vector2d>& scan, const Pose2d& prior,
                           const std::vector<Eigen::Vector2d>* outward,
                           double prior_stddev_m) const {
  const Options& o = options_;
  const double radius = SearchRadius(prior_stddev_m);
  const bool sided = outward != nullptr && outward->size() == scan.size() && !areas_.empty();
  MapMatch out;
  char why[160];
  if (!std::isfinite(prior.x_m) || !std::isfinite(prior.y_m) || !std::isfinite(prior.yaw_rad)) {
    out.reason = "the prior pose is not finite";
    return out;
  }
  // The points, evenly decimated.
  std::vector<Eigen::Vector2d> all, all_out;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector2d& p = scan[i];
    const double r = p.norm();
    if (!p.allFinite() || r < o.min_range_m || r > o.max_range_m) continue;
    if (sided && !(*outward)[i].allFinite()) continue;
    all.push_back(p);
    if (sided) all_out.push_back((*outward)[i]);
  }
  std::vector<Eigen::Vector2d> pts, outs;
  const std::size_t keep =
      std::min<std::size_t>(all.size(), static_cast<std::size_t>(o.max_points));
  for (std::size_t i = 0; i < keep; ++i) {
    pts.push_back(all[i * all.size() / keep]);
    if (sided) outs.push_back(all_out[i * all.size() / keep]);
  }
  out.points = static_cast<int>(pts.size());
  if (out.points < o.min_inliers) {
    std::snprintf(why, sizeof(why), "only %d scan points within %.1f-%.1f m", out.points,
                  o.min_range_m, o.max_range_m);
    out.reason = why;
    return out;
  }

  // The walls near the prior, as a likelihood field.
  const double res = o.resolution_m;
  const double half = radius + o.max_range_m + 1.0;
  const double x0 = prior.x_m - half;
  const double y0 = prior.y_m - half;
  const int n = static_cast<int>(std::ceil(2.0 * half / res));
  cv::Mat walls(n, n, CV_8U, cv::Scalar(255));
  bool any = false;
  const auto px = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::floor((p.x() - x0) / res)),
                     static_cast<int>(std::floor((p.y() - y0) / res)));
  };
  for (const Segment& s : segments_) {
    if (std::max(s.a.x(), s.b.x()) < x0 || std::min(s.a.x(), s.b.x()) > x0 + 2 * half ||
        std::max(s.a.y(), s.b.y()) < y0 || std::min(s.a.y(), s.b.y()) > y0 + 2 * half) {
      continue;
    }
    cv::line(walls, px(s.a), px(s.b), cv::Scalar(0), 1, cv::LINE_8);
    any = true;
  }
  // The lidar map over the outlines: what it saw replaces them; `seen` marks it for the solids.
  cv::Mat seen;
  if (lidar_.width > 0) {
    seen = cv::Mat(n, n, CV_8U, cv::Scalar(0));
    const LidarWallMap& m = lidar_;
    // Cell indices clamped as doubles first: a prior far off the map stays an int.
    const auto cell_of = [&](double v, double from, int cells) {
      const double i = std::floor((v - from) / m.cell_m);
      return static_cast<int>(std::clamp(i, -1.0, static_cast<double>(cells)));
    };
    const int ix0 = std::max(0, cell_of(x0, m.origin.x(), m.width));
    const int ix1 = std::min(m.width - 1, cell_of(x0 + 2 * half, m.origin.x(), m.width));
    const int iy0 = std::max(0, cell_of(y0, m.origin.y(), m.height));
    const int iy1 = std::min(m.height - 1, cell_of(y0 + 2 * half, m.origin.y(), m.height));
    const auto pixel = [&](double v, double from) {
      return static_cast<int>(std::clamp(std::floor((v - from) / res), -1.0, static_cast<double>(n)));
    };
    const auto cell_at = [&](int ix, int iy) {
      return m.cells[static_cast<std::size_t>(iy) * static_cast<std::size_t>(m.width) +
                     static_cast<std::size_t>(ix)];
    };
    // First every seen cell erases what the outlines drew there; then the wall points go in (in
    // that order: a map finer than the window's pixels would have a later free cell erase a
    // wall drawn in a pixel they share).
    for (int iy = iy0; iy <= iy1; ++iy) {
      const double cy0 = m.origin.y() + iy * m.cell_m;
      const int r0 = std::max(0, pixel(cy0, y0));
      const int r1 = std::min(n, std::max(r0 + 1, pixel(cy0 + m.cell_m, y0)));
      if (r0 >= n) continue;
      for (int ix = ix0; ix <= ix1; ++ix) {
        if (cell_at(ix, iy) == LidarWallMap::kUnknown) continue;
        const double cx0 = m.origin.x() + ix * m.cell_m;
        const int c0 = std::max(0, pixel(cx0, x0));
        const int c1 = std::min(n, std::max(c0 + 1, pixel(cx0 + m.cell_m, x0)));
        if (c0 >= n) continue;
        const cv::Rect cell(c0, r0, c1 - c0, r1 - r0);
        walls(cell).setTo(cv::Scalar(255));
        seen(cell).setTo(cv::Scalar(255));
      }
    }
    const auto first = std::lower_bound(
        faces_.begin(), faces_.end(), x0,
        [](const Eigen::Vector2d& p, double x) { return p.x() < x; });
    for (auto it = first; it != faces_.end() && it->x() < x0 + n * res; ++it) {
      const int c = pixel(it->x(), x0), r = pixel(it->y(), y0);
      if (c >= 0 && c < n && r >= 0 && r < n) walls.at<std::uint8_t>(r, c) = 0;
    }
    any = cv::countNonZero(walls == 0) > 0;  // the outlines' walls it erased count no more
  }
  if (!any) {
    std::snprintf(why, sizeof(why), "no mapped wall within %.0f m", half);
    out.reason = why;
    return out;
  }
  cv::Mat dist;
  cv::distanceTransform(walls, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Mat like(n, n, CV_32F);
  const double k = -0.5 * res * res / (o.sigma_m * o.sigma_m);
  for (int r = 0; r < n; ++r) {
    const float* d = dist.ptr<float>(r);
    float* l = like.ptr<float>(r);
    for (int c = 0; c < n; ++c) {
      // Below e^-104 the float is 0 (half the least subnormal): no exp, which is slow there.
      const double e = k * d[c] * d[c];
      l[c] = e < -104.0 ? 0.0F : static_cast<float>(std::exp(e));
    }
  }

  // With sides: the areas of the window (255 inside), filled outlines first, holes over them.
  cv::Mat inside;
  if (sided) {
    inside = cv::Mat(n, n, CV_8U, cv::Scalar(0));
    int max_depth = 0;
    for (int d : area_depth_) max_depth = std::max(max_depth, d);
    for (int depth = 0; depth <= max_depth; ++depth) {
      for (std::size_t ring = 0; ring < areas_.size(); ++ring) {
        if (area_depth_[ring] != depth) continue;
        std::vector<cv::Point> poly;
        for (const Eigen::Vector2d& p : areas_[ring]) poly.push_back(px(p));
        cv::fillPoly(inside, std::vector<std::vector<cv::Point>>{poly},
                     cv::Scalar(depth % 2 == 0 ? 255 : 0));
      }
    }
  }

  // Solid buildings (255 inside): the ones in the window, filled.
  const bool solid = !sided && !solids_.empty();
  cv::Mat building;
  if (solid) {
    building = cv::Mat(n, n, CV_8U, cv::Scalar(0));
    for (const auto& ring : solids_) {
      Eigen::Vector2d lo = ring.front(), hi = ring.front();
      for (const Eigen::Vector2d& p : ring) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      if (hi.x() < x0 || lo.x() > x0 + 2 * half || hi.y() < y0 || lo.y() > y0 + 2 * half) continue;
      std::vector<cv::Point> poly;
      for (const Eigen::Vector2d& p : ring) poly.push_back(px(p));
      cv::fillPoly(building, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255));
    }
    if (!seen.empty()) building.setTo(cv::Scalar(0), seen);  // the lidar saw it: no outline
  }

  // Score of a pose: the points rotated by yaw, at (x, y) in cells from the prior's cell; with
  // sides, a point counts only with its inner probe inside an area and its outer one outside;
  // with solid buildings, a pose more than building_margin_m inside one scores nothing.
  const double cx = (prior.x_m - x0) / res;
  const double cy = (prior.y_m - y0) / res;
  std::vector<int> pc(pts.size()), pr(pts.size());
  std::vector<int> ic(sided ? pts.size() : 0), ir(ic.size()), oc(ic.size()), orr(ic.size());
  const auto rotate = [&](double yaw) {
    const double c = std::cos(yaw), s = std::sin(yaw);
    const auto cell = [&](const Eigen::Vector2d& q, int* col, int* row) {
      *col = static_cast<int>(std::floor(cx + (c * q.x() - s * q.y()) / res));
      *row = static_cast<int>(std::floor(cy + (s * q.x() + c * q.y()) / res));
    };
    for (std::size_t i = 0; i < pts.size(); ++i) {
      cell(pts[i], &pc[i], &pr[i]);
      if (!sided) continue;
      cell(pts[i] - o.side_probe_m * outs[i], &ic[i], &ir[i]);
      cell(pts[i] + o.side_probe_m * outs[i], &oc[i], &orr[i]);
    }
  };
  const auto in_area = [&](int c, int r) {
    return c >= 0 && c < n && r >= 0 && r < n && inside.at<std::uint8_t>(r, c) != 0;
  };
  const int pose_c = static_cast<int>(std::floor(cx)), pose_r = static_cast<int>(std::floor(cy));
  const float margin_cells = static_cast<float>(o.building_margin_m / res);
  const auto in_building = [&](int dc, int dr) {
    const int c = pose_c + dc, r = pose_r + dr;
    return c >= 0 && c < n && r >= 0 && r < n && building.at<std::uint8_t>(r, c) != 0 &&
           dist.at<float>(r, c) > margin_cells;
  };
  const auto score = [&](int dc, int dr) {
    if (solid && in_building(dc, dr)) return 0.0;
    double sum = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const int c = pc[i] + dc, r = pr[i] + dr;
      if (c < 0 || c >= n || r < 0 || r >= n) continue;
      if (sided && (!in_area(ic[i] + dc, ir[i] + dr) || in_area(oc[i] + dc, orr[i] + dr))) continue;
      sum += like.at<float>(r, c);
    }
    return sum / static_cast<double>(pts.size());
  };

  struct Cand {
    int dc, dr;
    double yaw, score;
  };
  const int step = std::max(1, static_cast<int>(std::lround(o.search_step_m / res)));
  const int reach = static_cast<int>(std::floor(radius / res / step)) * step;
  const int yaw_steps = static_cast<int>(std::floor(o.yaw_window_rad / o.yaw_step_rad + 1e-9));
  // The coarse grid, grid x grid candidates a step apart. Point by point over it: each
  // candidate's sum takes the points in the same order as score() does, so the two agree to the
  // bit. A point's cells for one candidate row are a step apart in a row of the field: the field
  // split by column phase (column c in phase c % step, at c / step) makes them contiguous.
  const int grid = 2 * reach / step + 1;
  std::vector<cv::Mat> like_phase, inside_phase;
  if (!o.reference_search) {
    const int w = (n + step - 1) / step;
    const auto split = [&]<typename T>(const cv::Mat& full, int type, std::vector<cv::Mat>* phases,
                                       T /*element*/) {
      for (int ph = 0; ph < step; ++ph) {
        cv::Mat part(n, w, type, cv::Scalar(0));
        for (int r = 0; r < n; ++r) {
          const T* from = full.ptr<T>(r);
          T* to = part.ptr<T>(r);
          for (int c = ph, j = 0; c < n; c += step, ++j) to[j] = from[c];
        }
        phases->push_back(std::move(part));
      }
    };
    split(like, CV_32F, &like_phase, 0.0F);
    if (sided) split(inside, CV_8U, &inside_phase, std::uint8_t{0});
  }
  std::vector<double> sums(static_cast<std::size_t>(grid) * static_cast<std::size_t>(grid));
  // Each candidate row's sums for one point; false when a cell falls outside the field (the
  // window is sized so that none does; then the reference scores this yaw).
  const auto add_point = [&](std::size_t i) {
    const auto fits = [&](int c, int r) {
      return c - reach >= 0 && c + reach < n && r - reach >= 0 && r + reach < n;
    };
    if (!fits(pc[i], pr[i]) || (sided && (!fits(ic[i], ir[i]) || !fits(oc[i], orr[i]))))
      return false;
    const auto at = [&](int c) { return std::pair<int, int>{c % step, c / step}; };
    const auto [lp, lk] = at(pc[i] - reach);
    for (int a = 0; a < grid; ++a) {
      const int dr = -reach + a * step;
      const float* l = like_phase[static_cast<std::size_t>(lp)].ptr<float>(pr[i] + dr) + lk;
      double* sum = sums.data() + static_cast<std::size_t>(a) * static_cast<std::size_t>(grid);
      if (!sided) {
        for (int b = 0; b < grid; ++b) sum[b] += l[b];
        continue;
      }
      const auto [ip, ik] = at(ic[i] - reach);
      const auto [op, ok] = at(oc[i] - reach);
      const std::uint8_t* in =
          inside_phase[static_cast<std::size_t>(ip)].ptr<std::uint8_t>(ir[i] + dr) + ik;
      const std::uint8_t* out_ =
          inside_phase[static_cast<std::size_t>(op)].ptr<std::uint8_t>(orr[i] + dr) + ok;
      // x 1 or x 0 (+ 0 leaves a sum as it was): the same sums as skipping, without a branch.
      for (int b = 0; b < grid; ++b) {
        sum[b] += static_cast<double>(l[b]) * static_cast<double>((in[b] != 0) & (out_[b] == 0));
      }
    }
    return true;
  };
  const auto coarse_scores = [&]() {
    std::fill(sums.begin(), sums.end(), 0.0);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (!add_point(i)) return false;
    }
    for (int a = 0; a < grid; ++a) {
      for (int b = 0; b < grid; ++b) {
        const int dr = -reach + a * step, dc = -reach + b * step;
        double& v = sums[static_cast<std::size_t>(a * grid + b)];
        v = solid && in_building(dc, dr) ? 0.0 : v / static_cast<double>(pts.size());
      }
    }
    return true;
  };

  std::vector<Cand> cands;
  Cand best{0, 0, prior.yaw_rad, -1.0};
  for (int iy = -yaw_steps; iy <= yaw_steps; ++iy) {
    const double yaw = prior.yaw_rad + iy * o.yaw_step_rad;
    rotate(yaw);
    const bool fast = !o.reference_search && coarse_scores();
    for (int a = 0, dr = -reach; dr <= reach; dr += step, ++a) {
      for (int b = 0, dc = -reach; dc <= reach; dc += step, ++b) {
        const double v = fast ? sums[static_cast<std::size_t>(a * grid + b)] : score(dc, dr);
        const Cand c{dc, dr, yaw, v};
        cands.push_back(c);
        if (c.score > best.score) best = c;
      }
    }
  }
  // The landscape's spread around the best (metres, radians).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int m = 0;
  for (const Cand& c : cands) {
    if (c.score < o.ambiguity_fraction * best.score) continue;
    mean += Eigen::Vector3d(c.dc * res, c.dr * res, c.yaw);
    ++m;
  }
  mean /= m;
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (const Cand& c : cands) {
    if (c.score < o.ambiguity_fraction * best.score) continue;
    const Eigen::Vector3d d = Eigen::Vector3d(c.dc * res, c.dr * res, c.yaw) - mean;
    spread += d * d.transpose();
  }
  spread /= m;

  // Refine around the best: every cell within one coarse step, a third of the yaw step.
  Cand fine = best;
  for (int iy = -3; iy <= 3; ++iy) {
    const double yaw = best.yaw + iy * o.yaw_step_rad / 3.0;
    rotate(yaw);
    for (int dr = best.dr - step; dr <= best.dr + step; ++dr) {
      for (int dc = best.dc - step; dc <= best.dc + step; ++dc) {
        const double s = score(dc, dr);
        if (s > fine.score) fine = {dc, dr, yaw, s};
      }
    }
  }
  out.score = fine.score;
  rotate(fine.yaw);
  const float inlier_cells = static_cast<float>(o.inlier_distance_m / res);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const int c = pc[i] + fine.dc, r = pr[i] + fine.dr;
    if (c < 0 || c >= n || r < 0 || r >= n || dist.at<float>(r, c) > inlier_cells) continue;
    if (sided && (!in_area(ic[i] + fine.dc, ir[i] + fine.dr) ||
                  in_area(oc[i] + fine.dc, orr[i] + fine.dr))) {
      continue;
    }
    ++out.inliers;
  }

  // Covariance: the spread, each loose direction left to the other sources, and a floor of half a
  // coarse step (the refined pose is better than that, the walls' drawing is not).
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(spread.topLeftCorner<2, 2>());
  const double floor_m2 = 0.25 * o.search_step_m * o.search_step_m;
  Eigen::Vector2d var = eig.eigenvalues();
  const double tight_m = std::sqrt(std::max(0.0, var.minCoeff()));
  for (int i = 0; i < 2; ++i) {
    var(i) = var(i) > kLooseStddevM * kLooseStddevM ? kUninformativeVarM2 : var(i) + floor_m2;
  }
  out.covariance.setZero();
  out.covariance.topLeftCorner<2, 2>() =
      eig.eigenvectors() * var.asDiagonal() * eig.eigenvectors().transpose();
  const double yaw_floor = 0.25 * o.yaw_step_rad * o.yaw_step_rad;
  const double yaw_loose = o.yaw_window_rad / 2.0;
  const bool yaw_pinned = !(spread(2, 2) > yaw_loose * yaw_loose);
  out.covariance(2, 2) = yaw_pinned ? spread(2, 2) + yaw_floor : kUninformativeVarRad2;

  // The pose: the prior moved along the pinned directions only. Along a loose one the best score
  // is an arbitrary pick among equals (a lone wall's whole length), so the prior stays there.
  const Eigen::Vector2d shift(fine.dc * res, fine.dr * res);
  Eigen::Vector2d kept = Eigen::Vector2d::Zero();
  bool at_edge = false;
  for (int i = 0; i < 2; ++i) {
    if (var(i) >= kUninformativeVarM2) continue;
    const Eigen::Vector2d dir = eig.eigenvectors().col(i);
    const double along = shift.dot(dir);
    kept += along * dir;
    // The best against the window's edge in a pinned direction: the true optimum may lie beyond
    // (a parallel facade, a row of cars); not a match.
    if (std::abs(along) > radius - o.search_step_m) at_edge = true;
  }
  out.pose = {prior.x_m + kept.x(), prior.y_m + kept.y(), yaw_pinned ? fine.yaw : prior.yaw_rad};
  out.offset_m = kept.norm();

  if (out.inliers < o.min_inliers ||
      out.inliers < o.min_inlier_fraction * static_cast<double>(out.points)) {
    std::snprintf(why, sizeof(why), "only %d of %d points on a mapped wall", out.inliers,
                  out.points);
    out.reason = why;
    return out;
  }
  if (areas_.empty()) {  // walls seen by a lidar all round (not a camera's road edges)
    const SeenThrough st = SeenThroughAt(o, all, dist, cx + fine.dc, cy + fine.dr, fine.yaw);
    if (st.beams >= kMinCheckedBeams &&
        st.through > o.max_seen_through_fraction * static_cast<double>(st.beams)) {
      std::snprintf(why, sizeof(why),
                    "the map's walls at the best pose are not there: %d of %d beams saw through",
                    st.through, st.beams);
      out.reason = why;
      return out;
    }
  }
  if (at_edge) {
    std::snprintf(why, sizeof(why), "best at the search window's edge (%.1f m off the prior)",
                  shift.norm());
    out.reason = why;
    return out;
  }
  if (tight_m > o.max_stddev_m || tight_m > kLooseStddevM) {
    std::snprintf(why, sizeof(why), "ambiguous: the walls pin no direction (spread %.1f m)",
                  tight_m);
    out.reason = why;
    return out;
  }
  out.valid = true;
  return out;
}

}  // namespace autopilot::estimation
