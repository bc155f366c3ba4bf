#pragma once
// What local_planner.cpp and local_planner_ompl.cpp share: the obstacle distance field, the
// footprint margin and the OMPL fallback's entry. Private to src/planning.

#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/planning/local_planner.hpp"

namespace autopilot::planning::local_planner_detail {

using mapping::Costmap2d;

inline constexpr double kFar = 1e9;  // distance where there is no obstacle

// Exact Euclidean distance (m) from each cell centre to the nearest obstacle cell centre.
class ObstacleField {
 public:
  ObstacleField(const Costmap2d& grid, std::uint8_t obstacle_cost, bool unknown_is_obstacle)
      : grid_(grid) {
    cv::Mat free(grid.height, grid.width, CV_8U);
    for (int row = 0; row < grid.height; ++row) {
      auto* out = free.ptr<std::uint8_t>(row);
      for (int col = 0; col < grid.width; ++col) {
        const std::uint8_t c = grid.AtCell(col, row);
        const bool obstacle = c == Costmap2d::kUnknown ? unknown_is_obstacle : c >= obstacle_cost;
        any_ = any_ || obstacle;
        out[col] = obstacle ? 0 : 255;
      }
    }
    if (any_) {
      cv::distanceTransform(free, distance_cells_, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    }
  }

  bool Inside(double x_m, double y_m) const {
    int col = 0;
    int row = 0;
    return grid_.CellOf(x_m, y_m, &col, &row);
  }

  // Distance from the cell holding (x, y) to the nearest obstacle; kFar outside or with none.
  double Distance(double x_m, double y_m) const {
    int col = 0;
    int row = 0;
    if (!any_ || !grid_.CellOf(x_m, y_m, &col, &row)) return kFar;
    return static_cast<double>(distance_cells_.at<float>(row, col)) * grid_.resolution_m;
  }

  // Direction of steepest increase of the distance (away from the nearest obstacle).
  Eigen::Vector2d Gradient(double x_m, double y_m) const {
    const double h = grid_.resolution_m;
    return {Distance(x_m + h, y_m) - Distance(x_m - h, y_m),
            Distance(x_m, y_m + h) - Distance(x_m, y_m - h)};
  }

 private:
  const Costmap2d& grid_;
  bool any_ = false;
  cv::Mat distance_cells_;
};

// Smallest clearance of the footprint at a pose: min over circles of distance - (r + cushion);
// negative when it collides. *worst gets the centre of the worst circle.
inline double Margin(const ObstacleField& field, const std::vector<FootprintCircle>& footprint,
                     double cushion_m, double x_m, double y_m, double yaw_rad,
                     Eigen::Vector2d* worst = nullptr) {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  double margin = kFar;
  for (const FootprintCircle& circle : footprint) {
    const double cx = x_m + circle.offset_x_m * c;
    const double cy = y_m + circle.offset_x_m * s;
    const double m = field.Distance(cx, cy) - (circle.radius_m + cushion_m);
    if (m < margin) {
      margin = m;
      if (worst != nullptr) *worst = {cx, cy};
    }
  }
  return margin;
}

// Sets OMPL's process-wide seed and silences its log, once per process.
void InitOmplOnce(std::uint32_t seed);

// RRT* in a Dubins space (forward only) with the car's turning radius from start to goal inside
// the costmap, bounded by the options' iterations and time; NotFound without a path.
core::StatusOr<std::vector<PathPose>> PlanOmpl(const PathPose& start, const PathPose& goal,
                                               const Costmap2d& grid, const ObstacleField& field,
                                               const LocalPlanner::Options& o);

}  // namespace autopilot::planning::local_planner_detail
