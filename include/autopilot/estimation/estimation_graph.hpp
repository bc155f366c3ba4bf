#pragma once
// The estimation side of the task graph: the lidar odometry task (SCAN -> LIDAR_ODOMETRY), the
// map matching task (SCAN against the map's walls -> MAP_MATCH) and the EKF task (IMU, GNSS_FIX,
// LIDAR_ODOMETRY, MAP_MATCH, INITIAL_POSE -> POSE_ESTIMATE), thin shells around the cores in
// src/estimation. It registers INITIAL_POSE (the mission node publishes it). Message conversion
// to and from the cores' types happens here and nowhere else.
// With a camera, the visual odometry task (DEPTH_IMAGE -> VISUAL_ODOMETRY) and the segmentation
// task (DEPTH_IMAGE colour -> ENet -> ROAD_MATCH, ROAD_BOUNDARY) join them.
// Thread-safety: built at start-up; each step is called by its own task. The tasks share
// channels, and the filter: the map matchers ask it for the pose at their sample's time, under
// the one lock the EKF task holds while it fuses.

#include <cstdint>
#include <memory>
#include <string>

#include "autopilot/config/app_config.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/pose_estimate_t.hpp"

namespace autopilot::estimation {

class EstimationGraph {
 public:
  // Registers LIDAR_ODOMETRY and POSE_ESTIMATE in `registry`; SCAN, IMU and GNSS_FIX must exist
  // already (the sensor graph's, or the replay's). The ENU origin is the site's.
  // `utc_at_zero_us`: UTC (unix us) at the process clock's zero, to stamp GNSS fixes with their
  // measurement time; 0 = unknown (fixes keep their arrival times).
  static core::StatusOr<std::unique_ptr<EstimationGraph>> Create(const config::AppConfig& config,
                                                                 core::TimeUs utc_at_zero_us,
                                                                 core::ChannelRegistry* registry);
  ~EstimationGraph();

  // The step of a task of the table this graph runs, or an empty function.
  core::TaskStep StepFor(const std::string& task);
  const core::LatestChannel<autopilot::pose_estimate_t>* pose() const;
  // Whether a configured row of the table (map_matching, visual_odometry, segmentation) runs in
  // this run: its option is on (and camera frames exist for the camera rows).
  bool has_task(const std::string& task) const;

 private:
  struct Impl;
  explicit EstimationGraph(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::estimation
