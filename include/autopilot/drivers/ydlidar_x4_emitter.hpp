#pragma once
// X4Emitter: the simulator's YDLIDAR X4. It answers the host's commands and, while scanning,
// turns true ranges into exactly the bytes the X4 sends (reply header, zero packet, point-cloud
// packets with FSA/LSA, quarter-mm distances, XOR check code), with the sensor's range limits and
// noise, paced as a 128000-baud 8N1 line.
//
// Device model (the inverse of X4PacketParser's timing model):
// - the head turns clockwise at scan_frequency_hz and samples at sample_rate_hz; sample j is
//   measured at t0 + j / sample_rate_hz with raw angle zero_angle_deg + phase, the phase growing
//   360 * f / sample_rate_hz per sample; the sample at which the phase wraps starts a revolution
//   and travels alone in a zero packet (CT bit 0, LSN 1); the others go in point-cloud packets of
//   up to max_samples_per_packet that never straddle a revolution;
// - a sample's beam leaves along the corrected angle: raw + X4AngleCorrectionDeg(d), d being the
//   range seen along that beam (solved by a few fixed-point steps); with no return, along raw;
// - range model, applied before quantisation to 0.25 mm: true range outside
//   [min_range_m, max_range_m] or not finite -> no return (0); else d + N(0, sigma(d)),
//   sigma(d) = max(range_sigma_floor_m, range_sigma_fraction * d); a return is also lost with
//   dropout_probability. The spec gives the range (0.12-10 m) but no noise figure: the defaults
//   are assumptions (about 1 % of range at 2 sigma, 2 mm floor) until measured on the robot;
// - a packet is handed to the UART measurement_to_send_us after its last sample and sent as soon as
//   the line is free; bytes leave back to back at bits_per_byte / baud_rate each.
//
// Output chunks carry the arrival time of their last byte at the host (rounded to 1 us), as a
// serial read would deliver them: one chunk per packet or reply, or pieces of at most
// max_chunk_bytes. Angles in the range function and the truth are robot angles: base_link,
// counter-clockwise from x, rad; robot = mount_yaw_rad - device_deg (the X4 turns clockwise).
// Deterministic for a given seed (std::mt19937_64).
// Thread-safety: a plain value; one owner drives it.
// Edges: commands other than stop while scanning are ignored (the manual forbids them), as are
// unknown bytes; Advance while idle or with an until_us in the past does nothing; a range function
// returning NaN, infinity or <= 0 means no return.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <random>
#include <span>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/ydlidar_x4.hpp"

namespace autopilot::drivers {

struct X4EmitterOptions {
  double scan_frequency_hz = 7.0;               // motor speed, (0, 15]; the X4 runs 5-12 Hz
  double sample_rate_hz = kX4SampleRateHz;      // (0, 100'000]
  int baud_rate = kX4BaudRate;                  // bits/s, [1200, 4'000'000]
  int bits_per_byte = kX4BitsPerByte;           // [8, 13]
  core::DurationUs measurement_to_send_us = 0;  // last sample -> packet handed to UART, [0, 1e5]
  core::DurationUs reply_delay_us = 1000;       // command received -> reply starts, [0, 1e6]
  int max_samples_per_packet = 40;              // [1, 255]; the spec's example carries 40
  double zero_angle_deg = 0.0;                  // raw angle at which a revolution starts, [0, 360)
  double start_phase_deg = 0.0;  // phase of the first sample after start, [0, 360); 0 = zero packet
  double mount_yaw_rad = 0.0;    // the X4's 0 deg in base_link, CCW, [-2 pi, 2 pi]
  double min_range_m = 0.12;     // (0, max_range_m)
  double max_range_m = 10.0;     // (min_range_m, 16]
  double range_sigma_floor_m = 0.002;   // [0, 1]
  double range_sigma_fraction = 0.005;  // of the range, [0, 0.2]
  double dropout_probability = 0.0;     // a return reported as none, [0, 1]
  // Put the frequency in the zero packet's CT ((CT >> 1) / 10 Hz), as newer firmware does.
  bool report_frequency_in_ct = false;
  std::size_t max_chunk_bytes = 0;  // 0: one chunk per packet or reply; else pieces, [0, 65536]
  std::uint64_t seed = 1;
  X4DeviceInfo device_info{6, 1, 5, 1, {2, 0, 1, 8, 0, 5, 1, 4, 0, 0, 0, 0, 0, 0, 0, 1}};
  X4Health health{};
  // Also checks that the line can carry the samples (else the queue grows without bound).
  core::Status Validate() const;
};

// Bytes that reach the host, with the arrival time of the last one.
struct X4Chunk {
  core::TimeUs time_us = 0;
  std::vector<std::uint8_t> bytes;
};

// What the emitter measured for one sample: the simulator's ground truth.
struct X4TruthSample {
  core::TimeUs time_us = 0;       // measurement time
  double angle_rad = 0.0;         // beam direction in base_link, CCW, [-pi, pi)
  double device_angle_deg = 0.0;  // the same, as the X4's corrected clockwise degrees, [0, 360)
  double true_range_m = 0.0;      // what the range function returned along the beam
  double measured_range_m = 0.0;  // what was encoded (after noise and quantisation), 0 = none
  bool start_of_revolution = false;
};

// True range along a robot angle (rad, base_link, CCW), m; NaN, inf or <= 0: nothing there.
using X4RangeFunction = std::function<double(double angle_rad)>;

class X4Emitter {
 public:
  // `options` must be valid (Validate()); invalid ones abort.
  explicit X4Emitter(const X4EmitterOptions& options = {});

  // Bytes from the host, the last of them received at `time_us`. Start scan (reply header, then
  // samples from the end of the header), stop, device info, health (0x91 or the SDK's 0x92),
  // restart (stops). Appends the reply chunks to `out`.
  void OnHostBytes(std::span<const std::uint8_t> bytes, core::TimeUs time_us,
                   std::vector<X4Chunk>* out);

  // Measures every sample due before `until_us` with `range_at` and appends the chunks of the
  // packets completed so far (their times may lie a packet's send time after `until_us`), in time
  // order. `truth` (optional) receives one entry per measured sample, in order.
  void Advance(core::TimeUs until_us, const X4RangeFunction& range_at, std::vector<X4Chunk>* out,
               std::vector<X4TruthSample>* truth = nullptr);

  // Motor speed change (PWM); applies from the next sample. Ignored unless in (0, 15] and the line
  // can carry it.
  void set_scan_frequency_hz(double hz);
  bool scanning() const { return scanning_; }
  // Measurement time of the next sample (while scanning).
  core::TimeUs next_sample_time_us() const;
  std::uint64_t ignored_commands() const { return ignored_commands_; }
  const X4EmitterOptions& options() const { return options_; }

 private:
  struct PendingSample {
    double raw_angle_deg;
    std::uint16_t distance;
  };
  void HandleCommand(std::uint8_t command, core::TimeUs time_us, std::vector<X4Chunk>* out);
  void Send(const std::vector<std::uint8_t>& bytes, double ready_us, std::vector<X4Chunk>* out);
  void StartScan(double start_us);
  void EmitPacket(bool zero, double ready_us, std::vector<X4Chunk>* out);
  double MeasureRange(double raw_deg, const X4RangeFunction& range_at, X4TruthSample* truth);

  X4EmitterOptions options_;
  double byte_time_us_;
  double sample_period_us_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  bool command_sync_ = false;  // an A5 came; the next byte is the command
  std::uint64_t ignored_commands_ = 0;
  double line_free_us_ = 0.0;  // when the UART finishes what it was given
  bool scanning_ = false;
  double t0_us_ = 0.0;  // measurement time of sample 0 of this scan session
  std::uint64_t next_index_ = 0;
  double phase_deg_ = 0.0;  // of the next sample, [0, 360)
  bool next_starts_revolution_ = false;
  double step_deg_ = 0.0;
  double last_distance_mm_ = 1000.0;  // warm start of the beam-angle fixed point
  std::vector<PendingSample> pending_;
};

}  // namespace autopilot::drivers
