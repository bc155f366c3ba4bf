#pragma once
// The robot in Foxglove's well-known schemas, from its LCM channels (decoded to JSON by
// LcmTypes), so Foxglove's and Lichtblick's Map, 3D, Log and Plot panels work with no setup:
//
//   topic        schema                    from
//   /gnss        foxglove.LocationFix      GNSS_FIX (with a fix; covariance from the HDOP)
//   /estimate    foxglove.LocationFix      POSE_ESTIMATE (lat/lon, the EKF's x/y covariance)
//   /tf          foxglove.FrameTransforms  POSE_ESTIMATE: map -> odom -> base_link (REP-105),
//                                          base_link -> laser, gnss, camera -> camera_optical
//   /scan        foxglove.LaserScan        SCAN (laser; samples sorted by angle)
//   /costmap     foxglove.Grid             COSTMAP (odom frame, one uint8 cost per cell)
//   /route       foxglove.SceneUpdate      ROUTE (map frame, a line strip)
//   /local_path  foxglove.SceneUpdate      LOCAL_PATH (odom frame)
//   /robot       foxglove.SceneUpdate      POSE_ESTIMATE: the robot's box in base_link
//   /log         foxglove.Log              SAFETY_STATUS and MISSION_STATE, when they change
//
// Frames: map (ENU at the site origin), odom, base_link, as the LCM messages have them; the
// sensors' frames from [vehicle]'s mounts (camera_optical: z forward, x right, y down, where
// the camera's images are). Camera images are not LCM messages: CompressedImage() builds them
// for a server that has frames (FoxgloveServerHooks::images).
// Timestamps are the message's sample time on the log's clock (ns). Thread safety: none; one
// view per stream (it remembers the last verdict and mission state for /log).

#include <json/value.h>

#include <cstdint>
#include <string>
#include <vector>

namespace autopilot::telemetry {

struct FoxgloveMessage {
  std::string topic;
  std::string schema;  // "foxglove.LocationFix", ...
  Json::Value message;
};

class FoxgloveView {
 public:
  struct Options {
    // The robot's box on /robot (base_link at the rear axle centre: the box from
    // -rear_overhang_m to length_m - rear_overhang_m), m; config/robot.toml's footprint.
    double length_m = 0.45;
    double width_m = 0.34;
    double height_m = 0.25;
    double rear_overhang_m = 0.095;
    // Sensor mounts in base_link, m and rad ([vehicle]).
    double lidar_x_m = 0.12;
    double camera_x_m = 0.2;
    double camera_z_m = 0.3;
    double camera_pitch_rad = 0.244;  // looking down
    double gnss_x_m = 0.0;
    double gnss_y_m = 0.0;
    double gnss_z_m = 0.35;
  };
  FoxgloveView() = default;
  explicit FoxgloveView(const Options& options) : options_(options) {}

  // The well-known messages an LCM message on `channel` gives (none for most channels).
  std::vector<FoxgloveMessage> From(const std::string& channel, const Json::Value& lcm);

  // A foxglove.CompressedImage of an encoded frame ("jpeg" or "png"), stamped `t_us`.
  static Json::Value CompressedImage(std::int64_t t_us, const std::string& frame_id,
                                     const std::string& format,
                                     const std::vector<std::uint8_t>& bytes);

  // Every (topic, schema) From() can give, for advertising.
  static const std::vector<std::pair<std::string, std::string>>& Topics();
  // The JSON Schema of a well-known schema name (Topics()' and foxglove.CompressedImage);
  // null for any other.
  static Json::Value Schema(const std::string& schema);

 private:
  Options options_;
  std::string last_verdict_;
  std::string last_mission_;
};

}  // namespace autopilot::telemetry
