#pragma once
// Test helper: writes events (channel, time us, bytes) as an LCM log.

#include <gtest/gtest.h>

#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <tuple>
#include <vector>

namespace autopilot::telemetry {

template <class Bytes>  // std::string or std::vector<std::uint8_t>
void WriteLcmLog(const std::string& path,
                 const std::vector<std::tuple<std::string, std::int64_t, Bytes>>& events) {
  lcm::LogFile log(path, "w");
  ASSERT_TRUE(log.good()) << path;
  std::int64_t n = 0;
  for (const auto& [channel, t, bytes] : events) {
    Bytes data = bytes;
    lcm::LogEvent e;
    e.eventnum = n++;
    e.timestamp = t;
    e.channel = channel;
    e.datalen = static_cast<int32_t>(data.size());
    e.data = data.data();
    ASSERT_EQ(log.writeEvent(&e), 0);
  }
}

}  // namespace autopilot::telemetry
