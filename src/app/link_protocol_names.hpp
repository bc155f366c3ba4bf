#pragma once
// Readable names of the firmware's fault bits, for reasons and logs.

#include <cstdint>
#include <string>

#include "firmware/link_protocol.h"

namespace autopilot::app {

inline std::string FaultNames(std::uint8_t faults) {
  static const char* const kNames[8] = {"bump",         "ir_left", "ir_centre", "ir_right",
                                        "link_timeout", "imu",     "servo",     "watchdog_reset"};
  std::string out;
  for (int i = 0; i < 8; ++i) {
    if (faults & (1u << i)) out += (out.empty() ? "" : ",") + std::string(kNames[i]);
  }
  return out.empty() ? "none" : out;
}

}  // namespace autopilot::app
