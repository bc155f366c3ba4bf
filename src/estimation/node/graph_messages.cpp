#include "graph_messages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace autopilot::estimation {

estimation::LidarScan ScanPoints(const autopilot::scan_t& in, core::TimeUs start_us) {
  estimation::LidarScan points;
  const std::size_t n =
      std::min({in.angle_rad.size(), in.range_m.size(), in.time_offset_us.size()});
  points.t_us = n > 0 ? start_us + in.time_offset_us[n - 1] : start_us;
  points.points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double r = in.range_m[i];
    if (!(r > 0.0) || !std::isfinite(r)) continue;
    points.points.push_back({r * std::cos(in.angle_rad[i]), r * std::sin(in.angle_rad[i]),
                             start_us + in.time_offset_us[i]});
  }
  return points;
}

autopilot::map_match_t MatchMessage(const estimation::MapMatch& m,
                                    const estimation::EkfEstimate& prior) {
  autopilot::map_match_t out{};
  out.x_m = m.pose.x_m;
  out.y_m = m.pose.y_m;
  out.yaw_rad = m.pose.yaw_rad;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.covariance[3 * r + c] = static_cast<float>(m.covariance(r, c));
  }
  out.score = static_cast<float>(m.score);
  out.num_points = m.points;
  out.inliers = m.inliers;
  out.offset_m = static_cast<float>(m.offset_m);
  out.prior_x_m = prior.x_m;
  out.prior_y_m = prior.y_m;
  out.quality = m.valid ? "ok" : m.reason;
  return out;
}

std::string Unreadable(const perception::RoadSegmentation& seg) {
  if (seg.usable) return "";
  char why[128];
  std::snprintf(why, sizeof(why), "frame not readable: ground texture %.2f, %.0f %% clipped",
                static_cast<double>(seg.texture), 100.0 * static_cast<double>(seg.clipped_fraction));
  return why;
}

autopilot::road_segmentation_t SegmentationMessage(const perception::RoadSegmentation& seg) {
  autopilot::road_segmentation_t out{};
  out.width = seg.width;
  out.height = seg.height;
  const double pixels = static_cast<double>(seg.width) * static_cast<double>(seg.height);
  out.road_fraction = pixels > 0.0 ? static_cast<float>(seg.road_pixel_count / pixels) : 0.0F;
  out.mean_road_confidence = seg.mean_road_confidence;
  out.certainty = seg.certainty;
  out.texture = seg.texture;
  out.clipped_fraction = seg.clipped_fraction;
  out.quality = seg.usable ? "ok" : Unreadable(seg);
  return out;
}

double RoadAhead(const std::vector<std::uint8_t>& mask, int width, int height) {
  int road = 0, all = 0;
  for (int v = height - height / 8; v < height; ++v) {
    for (int u = width / 4; u < width - width / 4; ++u) {
      road += mask[static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
                   static_cast<std::size_t>(u)] != 0;
      ++all;
    }
  }
  return all > 0 ? static_cast<double>(road) / all : 0.0;
}

}  // namespace autopilot::estimation
