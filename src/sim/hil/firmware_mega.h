#pragma once
// The real Mega firmware in the simulator: the ELF runs in simavr (SimavrHarness) with the MX-28
// and MPU9250 models, fed from the simulated world (IR ranges through the SHARP curve, the bump
// switch, the battery, the vehicle's motion for the IMU), and its motor pins and servo goal
// become the vehicle's command. `autopilot sim --firmware ELF` uses it instead of MegaModel.
// Thread-safety: one owner. Simulated time only: the harness never sleeps.

#include <memory>
#include <string>

#include "autopilot/core/status.hpp"
#include "autopilot/drivers/link.hpp"
#include "autopilot/sim/mega_device.hpp"
#include "simavr_harness.h"

namespace autopilot::sim {

class FirmwareMega final : public MegaDevice {
 public:
  // Fails with the reason when the ELF cannot be loaded.
  static core::StatusOr<std::unique_ptr<FirmwareMega>> Create(const std::string& elf_path,
                                                              double max_speed_mps,
                                                              double steering_rad_per_tick);

  void ReceiveFromHost(std::span<const std::uint8_t> bytes, core::TimeUs now_us) override;
  VehicleCommand Step(core::TimeUs now_us, const VehicleState& truth, const MegaSensorInputs& in,
                      std::vector<std::uint8_t>* to_host) override;
  std::uint8_t state() const override { return state_; }

 private:
  FirmwareMega(std::unique_ptr<hil::SimavrHarness> harness, double max_speed_mps,
               double steering_rad_per_tick)
      : harness_(std::move(harness)),
        max_speed_mps_(max_speed_mps),
        rad_per_tick_(steering_rad_per_tick) {}

  std::unique_ptr<hil::SimavrHarness> harness_;
  const double max_speed_mps_;
  const double rad_per_tick_;
  drivers::LinkDecoder watch_;  // reads the firmware's telemetry for state()
  std::vector<drivers::LinkMessage> messages_;
  std::uint8_t state_ = link::kDisarmed;
};

}  // namespace autopilot::sim
