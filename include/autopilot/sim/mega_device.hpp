#pragma once
// What the simulator needs of "the Mega": host bytes in, one control cycle at a time, the
// firmware's bytes out and the command it gives the motor and the servo. Two implementations:
// MegaModel (the built-in behavioural model) and, with `autopilot sim --firmware ELF`, the real
// firmware running in simavr.
// Thread-safety: one owner.

#include <cstdint>
#include <span>
#include <vector>

#include "autopilot/core/time.hpp"
#include "autopilot/sim/vehicle.hpp"

namespace autopilot::sim {

// What the world gives the Mega's sensors at one instant.
struct MegaSensorInputs {
  double ir_range_m[3] = {-1, -1, -1};  // left, centre, right; < 0 = nothing within 1 m
  bool bump = false;                    // footprint touching something
  double battery_main_v = 25.0;         // used by devices that do not model the battery
};

class MegaDevice {
 public:
  virtual ~MegaDevice() = default;
  // Bytes the host wrote since the last call.
  virtual void ReceiveFromHost(std::span<const std::uint8_t> bytes, core::TimeUs now_us) = 0;
  // Advances to `now_us`: appends what the firmware sent, returns the motor and servo command.
  virtual VehicleCommand Step(core::TimeUs now_us, const VehicleState& truth,
                              const MegaSensorInputs& in, std::vector<std::uint8_t>* to_host) = 0;
  // link::FirmwareState as the device last reported it.
  virtual std::uint8_t state() const = 0;
};

}  // namespace autopilot::sim
