#include "navigation_internal.hpp"

namespace autopilot::planning {

using namespace autopilot::config;

void NavigationGraph::Impl::CostmapStep(core::TaskContext& ctx) {
  const auto e = Estimate(ctx.now_us);
  if (!e) return;
  const mapping::Pose2d base = OdomPose(*e);
  costmap->Follow(base.x_m, base.y_m);
  if (const auto s = scan->Latest(); s && s->header.seq != scan_seq) {
    scan_seq = s->header.seq;
    if (s->header.valid) {
      const mapping::Pose2d at = OdomPoseAt(s->header.sample_time_us, base);
      mapping::LidarScan ls;
      ls.angles_rad = s->payload.angle_rad;
      ls.ranges_m = s->payload.range_m;
      const std::size_t n = std::min(ls.angles_rad.size(), ls.ranges_m.size());
      ls.angles_rad.resize(n);
      ls.ranges_m.resize(n);
      mapping::SensorPose2d sensor;
      sensor.x_m = at.x_m + vehicle.lidar_x_m * std::cos(at.yaw_rad);
      sensor.y_m = at.y_m + vehicle.lidar_x_m * std::sin(at.yaw_rad);
      sensor.yaw_rad = at.yaw_rad;
      (void)costmap->InsertScan(ls, sensor);
    }
  }
  // The depth camera's obstacles (a kerb, a low box: below the lidar's plane) as points that
  // live camera.obstacle_memory_s in the costmap, placed with the odom pose of their frame.
  if (const auto f = depth ? depth->Latest() : nullptr; f && f->header.seq != depth_seq) {
    depth_seq = f->header.seq;
    const perception::DepthObstacleResult r = depth_obstacles->Detect(f->payload.depth_m);
    const auto& base_pts = r.obstacle_points_base;
    const std::vector<Eigen::Vector2d> pts = BaseToOdom(
        OdomPoseAt(f->payload.time_us, base), base_pts.size(),
        [&](std::size_t i) { return std::pair<double, double>(base_pts[i].x(), base_pts[i].y()); });
    costmap->AddObstaclePoints(pts, f->payload.time_us);
    ++depth_frames;
    depth_points += static_cast<std::int64_t>(pts.size());
  }
  // The segmentation's not-road boundary, the same way (its frame's odom pose, the same memory).
  if (const auto b = road_boundary ? road_boundary->Latest() : nullptr;
      b && b->header.seq != road_boundary_seq) {
    road_boundary_seq = b->header.seq;
    const perception::RoadBoundary& rb = b->payload;
    const std::vector<Eigen::Vector2d> pts =
        BaseToOdom(OdomPoseAt(rb.time_us, base), rb.x_m.size(),
                   [&](std::size_t i) { return std::pair<double, double>(rb.x_m[i], rb.y_m[i]); });
    costmap->AddObstaclePoints(pts, b->payload.time_us);
    ++road_boundaries;
    road_boundary_points += static_cast<std::int64_t>(pts.size());
  }
  if (const auto m = mega->Latest(); m && m->header.valid) {
    for (int i = 0; i < 3; ++i) {
      mapping::IrReading r = ir_mounts[static_cast<std::size_t>(i)];
      const double v = m->payload.ir_range_m[i];
      r.range_m = v < 0 ? std::numeric_limits<double>::infinity() : v;
      (void)costmap->InsertIr(r, base);
    }
  }
  auto grid = std::make_shared<const mapping::Costmap2d>(costmap->Project(ctx.now_us));
  autopilot::header_t header{};
  header.sample_time_us = ctx.now_us;
  autopilot::costmap_t msg{};
  mapping::FillCostmapMessage(*grid, header, &msg);
  const bool valid = msg.num_cells > 0;
  costmap_out->Publish(ctx.now_us, std::move(msg), valid);
  std::lock_guard<std::mutex> lock(mu);
  latest_costmap = std::move(grid);
  ++costmap_seq;
}

}  // namespace autopilot::planning
