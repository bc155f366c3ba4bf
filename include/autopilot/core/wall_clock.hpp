#pragma once
// The system's wall clock (NTP-synced on the robot) in unix microseconds: what operator
// signatures, VDA 5050 headers and the GNSS's UTC are compared with. Not the process clock
// (core::Clock): never for timing.

#include "autopilot/core/time.hpp"

namespace autopilot::core {

TimeUs UnixNowUs();

}  // namespace autopilot::core
