#pragma once
// YDLIDAR X4 serial protocol: command and reply encoding, a packet parser fed raw byte chunks, and
// a scan assembler that turns packets into timestamped revolutions
// (shared/specs/ydlidar-x4-protocol.md).
//
// Units and frames. On the wire the X4 reports angles in degrees, increasing clockwise seen from
// above, and distances in quarter millimetres. X4Sample keeps the device's corrected clockwise
// degrees; X4Scan converts to the robot: angle_rad = wrap(mount_yaw_rad - device_angle_deg * pi /
// 180) in [-pi, pi), counter-clockwise from base_link x (REP 103), where mount_yaw_rad is the
// direction of the X4's 0 deg in base_link (0 when the X4's 0 deg points forward; verify the sign
// on the robot). Ranges in metres, 0 = no return. Times in microseconds on the caller's clock.
//
// Timing model (the parser reads no clock; the caller stamps each chunk):
// - a chunk's receive time is the arrival of its last byte; its earlier bytes arrived back to back
//   at bits_per_byte / baud_rate per byte (10 bits at 128000 baud: 78.125 us a byte);
// - the device measures samples at sample_rate_hz and hands a packet to its UART
//   measurement_to_send_us after its last sample; so the last sample of a packet was measured
//   measurement_to_send_us before the packet's first bit left, sample i earlier by (LSN-1-i)
//   sample periods;
// - a packet that follows other bytes back to back may have waited for the line (a one-sample
//   zero packet takes 0.94 ms to send but is measured in 0.2 ms): after a good packet its samples
//   continue that packet's sample clock (whichever time is earlier); after anything else the
//   parser holds it until the next packet: if that one left after a pause on the line, it
//   anchors the held packet's clock (its first sample follows the held packet's last by one
//   period); else the held packet comes out with time_is_upper_bound. So a packet can come out
//   one packet late; Flush() releases it;
// - sample times never go back (they are clamped to increase by at least 1 us).
//
// Thread-safety: plain values; one owner feeds a parser or an assembler. Free functions are pure.
// Edges: bad input never stops the parser: a failed check code, a clear check bit, LSN = 0 or above
// max_samples_per_packet, an unknown reply header or bytes between packets are counted and skipped
// one byte at a time, so the next good packet (even inside the damaged one) is found; memory is
// bounded by one packet plus at most kX4MaxFeedSliceBytes of input. The assembler flags scans
// that did not start at a zero packet, lost packets (angle gaps), ran past a full turn without a
// zero packet, overflowed max_samples_per_scan, or saw a time gap.

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::drivers {

// ---- Link and commands ----
inline constexpr int kX4BaudRate = 128000;
inline constexpr int kX4BitsPerByte = 10;  // 8N1: start + 8 data + stop
inline constexpr double kX4SampleRateHz = 5000.0;
inline constexpr std::uint8_t kX4CommandSync = 0xA5;

enum class X4Command : std::uint8_t {
  kStartScan = 0x60,
  kStop = 0x65,
  kDeviceInfo = 0x90,
  kHealth = 0x91,  // X4/G4/F4 manuals; the SDK names 0x92 (kHealthSdk)
  kHealthSdk = 0x92,
  kRestart = 0x80,
};
// `A5 cmd`.
std::array<std::uint8_t, 2> EncodeX4Command(X4Command command);

// ---- Reply header: A5 5A, 4 bytes LE (bits 0-29 length, bits 30-31 mode), type ----
inline constexpr std::size_t kX4ReplyHeaderBytes = 7;
enum class X4ReplyType : std::uint8_t { kScan = 0x81, kDeviceInfo = 0x04, kHealth = 0x06 };
struct X4ReplyHeader {
  std::uint32_t length_bytes = 0;  // lower 30 bits; the scan reply's 5 is ignored
  std::uint8_t mode = 0;           // 0 single reply, 1 continuous
  std::uint8_t type = 0;           // X4ReplyType code
  bool operator==(const X4ReplyHeader&) const = default;
};
X4ReplyHeader X4ScanReplyHeader();        // A5 5A 05 00 00 40 81
X4ReplyHeader X4DeviceInfoReplyHeader();  // A5 5A 14 00 00 00 04
X4ReplyHeader X4HealthReplyHeader();      // A5 5A 03 00 00 00 06
std::array<std::uint8_t, kX4ReplyHeaderBytes> EncodeX4ReplyHeader(const X4ReplyHeader& header);
// Nullopt when fewer than 7 bytes or no A5 5A.
std::optional<X4ReplyHeader> DecodeX4ReplyHeader(std::span<const std::uint8_t> bytes);
// The payload the parser waits for after a known header; nullopt for an unknown header (one the
// X4 does not send: treated as garbage). The continuous scan reply has no payload (0).
std::optional<std::size_t> X4KnownReplyPayloadBytes(const X4ReplyHeader& header);

// ---- Reply payloads ----
inline constexpr std::size_t kX4DeviceInfoBytes = 20;
struct X4DeviceInfo {
  std::uint8_t model = 6;  // SDK model code; X4 = 6
  std::uint8_t firmware_major = 0;
  std::uint8_t firmware_minor = 0;
  std::uint8_t hardware = 0;
  std::array<std::uint8_t, 16> serial{};  // one value per byte, printed as hex digits by the SDK
  // Each byte as upper-case hex without padding, as the vendor SDK prints it ("2018...").
  std::string SerialString() const;
  bool operator==(const X4DeviceInfo&) const = default;
};
// model, firmware (2 bytes, first = major), hardware, serial[16].
std::array<std::uint8_t, kX4DeviceInfoBytes> EncodeX4DeviceInfo(const X4DeviceInfo& info);
std::optional<X4DeviceInfo> DecodeX4DeviceInfo(std::span<const std::uint8_t> payload);

inline constexpr std::size_t kX4HealthBytes = 3;
struct X4Health {
  static constexpr std::uint8_t kOk = 0;
  static constexpr std::uint8_t kWarning = 1;
  static constexpr std::uint8_t kError = 2;
  std::uint8_t status = kOk;  // other values are kept as sent
  std::uint16_t error_code = 0;
  bool operator==(const X4Health&) const = default;
};
std::array<std::uint8_t, kX4HealthBytes> EncodeX4Health(const X4Health& health);
std::optional<X4Health> DecodeX4Health(std::span<const std::uint8_t> payload);

// ---- Scan packets: PH(2) CT(1) LSN(1) FSA(2) LSA(2) CS(2) S1..S_LSN(2 each), LE ----
inline constexpr std::uint16_t kX4PacketHeader = 0x55AA;  // on the wire AA 55
inline constexpr std::size_t kX4PacketHeaderBytes = 10;
inline constexpr std::size_t kX4MaxPacketBytes = kX4PacketHeaderBytes + 2 * 255;
inline constexpr std::size_t kX4MaxFeedSliceBytes = 4096;

// XOR of the packet's little-endian 16-bit words except CS (bytes 8-9). `packet` holds the
// whole packet (10 + 2 LSN bytes, from the AA); a trailing odd byte is ignored.
std::uint16_t X4CheckCode(std::span<const std::uint8_t> packet);
// FSA/LSA: bit 0 is a check bit (1), angle_deg = (v >> 1) / 64.
double X4DecodeAngleDeg(std::uint16_t encoded);
// Inverse: round(angle_deg * 64) clamped to [0, 32767], shifted, check bit set.
std::uint16_t X4EncodeAngle(double angle_deg);
// S / 4 (0 = no return).
double X4DistanceMm(std::uint16_t sample);
// round(distance_mm * 4) clamped to [0, 65535].
std::uint16_t X4EncodeDistance(double distance_mm);
// atan(21.8 (155.3 - d) / (155.3 d)) in degrees, 0 for d = 0 (or any d <= 0).
double X4AngleCorrectionDeg(double distance_mm);
// Wraps into [0, 360).
double WrapX4Degrees(double angle_deg);

struct X4Sample {
  double raw_angle_deg = 0.0;     // interpolated FSA..LSA, before correction, [0, 360)
  double device_angle_deg = 0.0;  // corrected, clockwise, [0, 360)
  double range_m = 0.0;           // 0 = no return
  core::TimeUs time_us = 0;       // measurement time (see the timing model)
};

struct X4Packet {
  bool start_of_revolution = false;  // CT bit 0 (the zero packet)
  std::uint8_t ct = 0;
  double device_frequency_hz = 0.0;     // (CT >> 1) / 10 on a zero packet when non-zero, else 0
  core::TimeUs first_byte_time_us = 0;  // arrival of the AA byte
  std::vector<X4Sample> samples;        // LSN samples, in measurement order
  // The line was busy before this packet and nothing anchored its sample clock: the times are
  // an upper bound (the packet may have waited for the line).
  bool time_is_upper_bound = false;
};

struct X4Reply {
  X4ReplyHeader header;
  std::vector<std::uint8_t> payload;  // X4KnownReplyPayloadBytes(header) bytes
  core::TimeUs time_us = 0;           // arrival of the reply's last byte
};

struct X4ParserOptions {
  int baud_rate = kX4BaudRate;              // bits/s, [1200, 4'000'000]
  int bits_per_byte = kX4BitsPerByte;       // [8, 13]
  double sample_rate_hz = kX4SampleRateHz;  // device sample clock, (0, 100'000]
  // From a packet's last sample to its first bit on the line, us, [0, 100'000]. Not in the spec;
  // 0 until measured on the robot.
  core::DurationUs measurement_to_send_us = 0;
  // A header claiming more samples is taken for garbage, [1, 255]. X4 packets carry <= 40 at
  // 5-12 Hz; the bound also limits how long a false header holds the bytes behind it.
  int max_samples_per_packet = 128;
  core::Status Validate() const;
};

struct X4ParserCounters {
  std::uint64_t bytes = 0;          // fed
  std::uint64_t packets = 0;        // good scan packets (zero packets included)
  std::uint64_t zero_packets = 0;   // good packets with CT bit 0 set
  std::uint64_t samples = 0;        // in good packets
  std::uint64_t replies = 0;        // known reply headers (+ payloads)
  std::uint64_t bad_checksum = 0;   // AA 55 headers whose CS did not match
  std::uint64_t bad_packets = 0;    // AA 55 headers with LSN 0 / too large or a clear check bit
  std::uint64_t resyncs = 0;        // runs of skipped bytes (each loss of sync counts once)
  std::uint64_t skipped_bytes = 0;  // bytes that were not part of a good packet or reply
};

class X4PacketParser {
 public:
  // `options` must be valid (Validate()); invalid ones abort.
  explicit X4PacketParser(const X4ParserOptions& options = {});

  // Feeds `bytes`, whose last byte arrived at `rx_time_us`. Appends every packet and reply that
  // completes to `packets` / `replies` (either may be null: then they are only counted).
  void Feed(std::span<const std::uint8_t> bytes, core::TimeUs rx_time_us,
            std::vector<X4Packet>* packets, std::vector<X4Reply>* replies = nullptr);
  // Releases the packet held for its timing (see the timing model), if any.
  void Flush(std::vector<X4Packet>* packets);
  // Forgets buffered bytes, a held packet and the sample clock (after a reconnect); counters stay.
  void Reset();

  const X4ParserCounters& counters() const { return counters_; }
  const X4ParserOptions& options() const { return options_; }
  std::size_t buffered_bytes() const { return buf_.size() - head_; }

 private:
  struct Segment {
    std::uint64_t end_offset;  // stream offset one past the segment's last byte
    double last_byte_time_us;
  };
  struct Held {
    X4Packet packet;
    double last_sample_us;
  };
  void Process(std::vector<X4Packet>* packets, std::vector<X4Reply>* replies);
  void Skip();
  void Consume(std::size_t n);
  double ByteTimeUs(std::uint64_t offset) const;
  void DecodePacket(std::size_t n_samples, std::vector<X4Packet>* packets);
  void Release(X4Packet packet, double last_sample_us, bool upper_bound,
               std::vector<X4Packet>* packets);

  X4ParserOptions options_;
  double byte_time_us_;
  double sample_period_us_;
  X4ParserCounters counters_;
  std::vector<std::uint8_t> buf_;
  std::size_t head_ = 0;
  std::uint64_t buf_offset_ = 0;  // stream offset of buf_[0]
  std::deque<Segment> segments_;
  std::uint64_t popped_end_offset_ = 0;  // segments before this offset are dropped
  double popped_last_byte_time_us_ = 0.0;
  std::uint64_t stream_begin_offset_ = 0;  // since construction or Reset
  bool in_sync_ = true;  // false while skipping bytes (a resync counts at the first skip)
  // The previous good packet, for the sample clock across back-to-back packets.
  bool have_prev_packet_ = false;
  std::uint64_t prev_packet_end_offset_ = 0;
  double prev_last_sample_us_ = 0.0;
  bool prev_upper_bound_ = false;
  std::optional<Held> held_;  // a packet whose times wait for the next packet
  bool have_sample_time_ = false;
  core::TimeUs last_sample_time_us_ = 0;
};

// ---- Scans ----
struct X4ScanSample {
  double angle_rad = 0.0;  // base_link, counter-clockwise from x, [-pi, pi)
  double range_m = 0.0;    // 0 = no return
  core::TimeUs time_us = 0;
};

struct X4Scan {
  std::uint64_t sequence = 0;      // 0, 1, ... in emission order
  core::TimeUs start_time_us = 0;  // first sample
  core::TimeUs end_time_us = 0;    // last sample
  // 1 / (time between this scan's zero packet and the next one's), 0 when either is missing.
  double scan_frequency_hz = 0.0;
  double device_frequency_hz = 0.0;  // reported in the zero packet's CT, 0 when not reported
  // Started at a zero packet, ended by the next one, no gap, no overflow: a whole revolution.
  bool complete = false;
  bool started_at_zero = false;  // false: joined mid-revolution (start-up, lost zero packet)
  bool ended_at_zero = false;    // false: full turn without a zero packet, overflow, gap, Flush
  int gaps = 0;                  // angle jumps above max_gap_deg (lost packets)
  std::vector<X4ScanSample> samples;  // measurement order: clockwise, angle_rad decreasing
};

struct X4ScanAssemblerOptions {
  // Direction of the X4's 0 deg in base_link, counter-clockwise, rad, [-2 pi, 2 pi].
  double mount_yaw_rad = 0.0;
  // A jump between consecutive raw angles above this means lost samples, deg, (0, 90]. The X4
  // steps 0.36-0.86 deg at 5-12 Hz.
  double max_gap_deg = 2.0;
  // A longer revolution is emitted and a new one started, [16, 100'000]. 5 kHz at 5 Hz gives 1000.
  std::size_t max_samples_per_scan = 4000;
  // Samples further apart in time end the scan (motor stopped, link lost), us, [1000, 10 s].
  core::DurationUs max_time_gap_us = 100'000;
  // Whether scans that did not start at a zero packet are emitted (flagged) or dropped.
  bool emit_partial_scans = true;
  core::Status Validate() const;
};

struct X4ScanAssemblerCounters {
  std::uint64_t scans = 0;            // emitted
  std::uint64_t complete_scans = 0;   // emitted with complete = true
  std::uint64_t dropped_partial = 0;  // not emitted (emit_partial_scans = false)
  std::uint64_t gaps = 0;
  std::uint64_t missing_zero = 0;  // full turns without a zero packet
  std::uint64_t overflows = 0;
  std::uint64_t time_gaps = 0;
};

class X4ScanAssembler {
 public:
  // `options` must be valid (Validate()); invalid ones abort.
  explicit X4ScanAssembler(const X4ScanAssemblerOptions& options = {});

  // Adds a packet; appends each scan it completes to `scans`.
  void AddPacket(const X4Packet& packet, std::vector<X4Scan>* scans);
  // Ends the revolution in progress (stop, timeout) and appends it flagged incomplete, if it has
  // samples. The next packet starts a new scan.
  void Flush(std::vector<X4Scan>* scans);

  // Of the last scan that had one; 0 until then.
  double last_scan_frequency_hz() const { return last_scan_frequency_hz_; }
  const X4ScanAssemblerCounters& counters() const { return counters_; }

 private:
  void Begin(bool at_zero, const X4Packet& packet, core::TimeUs zero_time_us);
  void Close(bool at_zero, core::TimeUs next_zero_time_us, std::vector<X4Scan>* scans);
  double RobotAngleRad(double device_angle_deg) const;

  X4ScanAssemblerOptions options_;
  X4ScanAssemblerCounters counters_;
  bool active_ = false;
  X4Scan current_;
  core::TimeUs zero_time_us_ = 0;  // first sample of the current scan's zero packet
  double swept_deg_ = 0.0;
  double prev_raw_deg_ = 0.0;
  core::TimeUs prev_time_us_ = 0;
  std::uint64_t next_sequence_ = 0;
  double last_scan_frequency_hz_ = 0.0;
};

}  // namespace autopilot::drivers
