#pragma once
// Inputs the local maps share: a 2D lidar revolution and the pose of its sensor.
// Units and frames: metres and radians; beam angles counter-clockwise from the sensor's x axis;
// the sensor pose is in the ENU `map` frame (x east, y north, z up).
// Thread-safety: plain values.

#include <vector>

namespace autopilot::mapping {

// Pose of a range sensor in the map frame: position, heading and the height of its beam plane.
struct SensorPose2d {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double z_m = 0.2;  // height of the scan plane above map z = 0
};

// One lidar revolution: beam i at angles_rad[i] (sensor frame) measured ranges_m[i].
struct LidarScan {
  std::vector<float> angles_rad;
  std::vector<float> ranges_m;
};

}  // namespace autopilot::mapping
