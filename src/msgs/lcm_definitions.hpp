#pragma once
// The project's LCM definitions as text, (file name, contents), embedded at build time
// (cmake/AutopilotLcm.cmake); read by telemetry::LcmTypes.

#include <string>
#include <utility>
#include <vector>

namespace autopilot::msgs {

const std::vector<std::pair<std::string, std::string>>& LcmDefinitions();

}  // namespace autopilot::msgs
