// Register models of the MPU9250 (accel, gyro, temperature at 0x68) and of its AK8963
// magnetometer (0x0C, reachable in bypass mode) as I2C slaves, for the HIL harness.
// Units: the test sets physical values (g, deg/s, uT, deg C) in the MPU9250's accel/gyro body
// axes; the models return raw counts at the ranges the firmware configured (accel/gyro big-endian
// from 0x3B; AK8963 little-endian from 0x03, in its own axes: x = body y, y = body x, z = -body z).
// Thread-safety: none; one bus per simulated board, used by one thread.
// Edges: unknown addresses are not acknowledged; registers past the map read 0 and ignore writes;
// the AK8963 only answers while the MPU9250's bypass is on and its I2C master is off.
#ifndef AUTOPILOT_TESTS_HIL_MPU9250_MODEL_H_
#define AUTOPILOT_TESTS_HIL_MPU9250_MODEL_H_

#include <array>
#include <cstdint>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::hil {

// One I2C slave, driven byte by byte by the bus master.
class TwiDevice {
 public:
  virtual ~TwiDevice() = default;
  // START (or repeated START) with this device's address; returns the ACK.
  virtual bool Address(bool read, core::TimeUs now_us) = 0;
  // A byte written by the master; returns the ACK.
  virtual bool Write(std::uint8_t byte, core::TimeUs now_us) = 0;
  // The next byte the master reads.
  virtual std::uint8_t Read(core::TimeUs now_us) = 0;
  virtual void Stop() = 0;
};

struct ImuTruth {
  double accel_g[3] = {0.0, 0.0, 1.0};  // specific force, body axes
  double gyro_dps[3] = {0.0, 0.0, 0.0};
  double mag_ut[3] = {20.0, 0.0, -40.0};  // body axes
  double temperature_c = 25.0;
};

namespace mpu9250 {
constexpr std::uint8_t kSmplrtDiv = 0x19;
constexpr std::uint8_t kConfig = 0x1A;
constexpr std::uint8_t kGyroConfig = 0x1B;
constexpr std::uint8_t kAccelConfig = 0x1C;
constexpr std::uint8_t kAccelConfig2 = 0x1D;
constexpr std::uint8_t kIntPinCfg = 0x37;
constexpr std::uint8_t kIntStatus = 0x3A;
constexpr std::uint8_t kAccelXoutH = 0x3B;
constexpr std::uint8_t kTempOutH = 0x41;
constexpr std::uint8_t kGyroXoutH = 0x43;
constexpr std::uint8_t kUserCtrl = 0x6A;
constexpr std::uint8_t kPwrMgmt1 = 0x6B;
constexpr std::uint8_t kPwrMgmt2 = 0x6C;
constexpr std::uint8_t kWhoAmI = 0x75;
constexpr std::uint8_t kWhoAmIValue = 0x71;
}  // namespace mpu9250

namespace ak8963 {
constexpr std::uint8_t kWia = 0x00;
constexpr std::uint8_t kWiaValue = 0x48;
constexpr std::uint8_t kSt1 = 0x02;
constexpr std::uint8_t kHxl = 0x03;
constexpr std::uint8_t kSt2 = 0x09;
constexpr std::uint8_t kCntl1 = 0x0A;
constexpr std::uint8_t kCntl2 = 0x0B;
constexpr std::uint8_t kAsax = 0x10;
}  // namespace ak8963

struct ImuCounters {
  std::int64_t transactions = 0;  // acknowledged address phases
  std::int64_t bytes_read = 0;
  std::int64_t bytes_written = 0;
  std::int64_t nacked_addresses = 0;
};

class Mpu9250Model : public TwiDevice {
 public:
  Mpu9250Model() { Reset(); }
  bool Address(bool read, core::TimeUs now_us) override;
  bool Write(std::uint8_t byte, core::TimeUs now_us) override;
  std::uint8_t Read(core::TimeUs now_us) override;
  void Stop() override { first_write_ = true; }

  void set_truth(const ImuTruth& truth) { truth_ = truth; }
  const ImuTruth& truth() const { return truth_; }
  std::uint8_t reg(std::uint8_t addr) const { return regs_[addr]; }
  bool bypass_enabled() const;
  double accel_lsb_per_g() const;
  double gyro_lsb_per_dps() const;
  const ImuCounters& counters() const { return counters_; }
  void Reset();  // power-on (or H_RESET) register values

 private:
  void Snapshot();  // latches the data registers, as a burst read sees one sample
  std::array<std::uint8_t, 128> regs_{};
  std::uint8_t pointer_ = 0;
  bool first_write_ = true;
  ImuTruth truth_;
  ImuCounters counters_;
};

struct Ak8963Options {
  std::uint8_t sensitivity_adjust[3] = {128, 128, 128};  // ASA fuse ROM; 128 = factor 1.0
  core::Status Validate() const { return core::Status::Ok(); }
};

class Ak8963Model : public TwiDevice {
 public:
  Ak8963Model(const Mpu9250Model* host, const Ak8963Options& options = {});
  bool Address(bool read, core::TimeUs now_us) override;
  bool Write(std::uint8_t byte, core::TimeUs now_us) override;
  std::uint8_t Read(core::TimeUs now_us) override;
  void Stop() override { first_write_ = true; }

  std::uint8_t mode() const { return regs_[ak8963::kCntl1] & 0x0f; }
  bool output_16bit() const { return (regs_[ak8963::kCntl1] & 0x10) != 0; }
  const ImuCounters& counters() const { return counters_; }
  void Reset();

 private:
  void Update(core::TimeUs now_us);  // new samples at the mode's rate
  void Measure();
  const Mpu9250Model* host_;
  Ak8963Options options_;
  std::array<std::uint8_t, 32> regs_{};
  std::uint8_t pointer_ = 0;
  bool first_write_ = true;
  core::TimeUs next_sample_us_ = -1;
  ImuCounters counters_;
};

}  // namespace autopilot::hil

#endif  // AUTOPILOT_TESTS_HIL_MPU9250_MODEL_H_
