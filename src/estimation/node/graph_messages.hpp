#pragma once
// What the estimation graph's steps read and write, as plain functions: a scan as lidar points,
// a map match and a segmented frame as their LCM messages, the road just ahead of the car.

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/time.hpp"
#include "autopilot/estimation/lidar_odometry.hpp"
#include "autopilot/estimation/map_matcher.hpp"
#include "autopilot/estimation/robot_ekf.hpp"
#include "autopilot/map_match_t.hpp"
#include "autopilot/perception/road_segmenter.hpp"
#include "autopilot/road_segmentation_t.hpp"
#include "autopilot/scan_t.hpp"

namespace autopilot::estimation {

// A scan's returns as lidar-frame points with their own times (no return, or a non-finite
// one, dropped); the revolution's time is its last sample's.
estimation::LidarScan ScanPoints(const autopilot::scan_t& in, core::TimeUs start_us);

autopilot::map_match_t MatchMessage(const estimation::MapMatch& m,
                                    const estimation::EkfEstimate& prior);

// Why a segmented frame cannot be read; "" when it can.
std::string Unreadable(const perception::RoadSegmentation& seg);

autopilot::road_segmentation_t SegmentationMessage(const perception::RoadSegmentation& seg);

// The road fraction of the ground just ahead of the car: the bottom eighth of the frame, its
// middle half.
double RoadAhead(const std::vector<std::uint8_t>& mask, int width, int height);

}  // namespace autopilot::estimation
