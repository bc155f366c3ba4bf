// libFuzzer target: any bytes through LcmTypes::Decode with the project's own definitions (a
// logged event from a corrupt or foreign log), then the decoded message through FoxgloveView:
// it must refuse or decode, never read past the buffer or crash.

#include <cstddef>
#include <cstdint>
#include <span>

#include "autopilot/telemetry/foxglove_view.hpp"
#include "autopilot/telemetry/lcm_types.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using autopilot::telemetry::LcmTypes;
  static autopilot::telemetry::FoxgloveView view;
  const autopilot::telemetry::LcmStruct* type = nullptr;
  auto decoded = LcmTypes::Project().Decode(std::span<const std::uint8_t>(data, size), &type);
  if (decoded.ok()) {
    for (const char* channel : {"GNSS_FIX", "POSE_ESTIMATE", "SCAN", "COSTMAP", "ROUTE",
                                "LOCAL_PATH", "SAFETY_STATUS", "MISSION_STATE"}) {
      (void)view.From(channel, *decoded);
    }
  }
  return 0;
}
