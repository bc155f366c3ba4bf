#pragma once
// The robot in Foxglove's well-known schemas, from its LCM channels (decoded to JSON by
// LcmTypes), so Foxglove's and Lichtblick's Map, 3D, Log and Plot panels work with no setup:
//
//   topic        schema                    from
//   /gnss        foxglove.LocationFix      GNSS_FIX (with a fix; covariance from the HDOP)
//   /estimate    foxglove.LocationFix      POSE_ESTIMATE (lat/lon, the EKF's x/y covariance)
//   /tf          foxglove.FrameTransforms  POSE_ESTIMATE: map -> odom -> base_link (REP-105)
//   /scan        foxglove.LaserScan        SCAN (base_link; samples sorted by angle)
//   /costmap     foxglove.Grid             COSTMAP (odom frame, one uint8 cost per cell)
//   /route       foxglove.SceneUpdate      ROUTE (map frame, a line strip)
//   /local_path  foxglove.SceneUpdate      LOCAL_PATH (odom frame)
//   /robot       foxglove.SceneUpdate      POSE_ESTIMATE: the robot's box in base_link
//   /log         foxglove.Log              SAFETY_STATUS and MISSION_STATE, when they change
//
// Frames: map (ENU at the site origin), odom, base_link, as the LCM messages have them.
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
  };
  FoxgloveView() = default;
  explicit FoxgloveView(const Options& options) : options_(options) {}

  // The well-known messages an LCM message on `channel` gives (none for most channels).
  std::vector<FoxgloveMessage> From(const std::string& channel, const Json::Value& lcm);

  // Every (topic, schema) From() can give, for advertising.
  static const std::vector<std::pair<std::string, std::string>>& Topics();
  // The JSON Schema of a well-known schema name; null when it is not one of Topics()'.
  static Json::Value Schema(const std::string& schema);

 private:
  Options options_;
  std::string last_verdict_;
  std::string last_mission_;
};

}  // namespace autopilot::telemetry
