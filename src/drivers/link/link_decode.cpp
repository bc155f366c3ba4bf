#include "autopilot/drivers/link_decode.hpp"

#include <istream>
#include <ostream>
#include <sstream>

namespace autopilot::drivers {

const char* FirmwareStateName(std::uint8_t state) {
  switch (state) {
    case link::kDisarmed:
      return "disarmed";
    case link::kArmed:
      return "armed";
    case link::kFailsafe:
      return "failsafe";
    case link::kStopLatched:
      return "stop_latched";
    default:
      return "unknown";
  }
}

namespace {

template <class T, std::size_t N>
void Array(std::ostringstream& o, const char* key, const T (&v)[N]) {
  o << ",\"" << key << "\":[";
  for (std::size_t i = 0; i < N; ++i) o << (i ? "," : "") << static_cast<long>(v[i]);
  o << "]";
}

struct ToJson {
  std::ostringstream& o;
  void operator()(const link::Telemetry& t) const {
    o << "\"type\":\"telemetry\",\"time_us\":" << t.time_us << ",\"state\":\""
      << FirmwareStateName(t.state) << "\",\"faults\":" << static_cast<int>(t.faults)
      << ",\"last_command_seq\":" << t.last_command_seq;
    Array(o, "accel_raw", t.accel_raw);
    Array(o, "gyro_raw", t.gyro_raw);
    Array(o, "mag_raw", t.mag_raw);
    Array(o, "ir_mm", t.ir_mm);
    o << ",\"bump\":" << static_cast<int>(t.bump) << ",\"battery_main_mv\":" << t.battery_main_mv
      << ",\"battery_aux_mv\":" << t.battery_aux_mv << ",\"current_ma\":" << t.current_ma
      << ",\"servo_position_ticks\":" << t.servo_position_ticks
      << ",\"motor_duty_permille\":" << t.motor_duty_permille
      << ",\"loop_time_max_us\":" << t.loop_time_max_us << ",\"rx_bad_frames\":" << t.rx_bad_frames;
  }
  void operator()(const link::Hello& h) const {
    o << "\"type\":\"hello\",\"protocol_version\":" << static_cast<int>(h.protocol_version)
      << ",\"firmware\":\"" << static_cast<int>(h.firmware_major) << "."
      << static_cast<int>(h.firmware_minor) << "." << static_cast<int>(h.firmware_patch)
      << "\",\"reset_cause\":" << static_cast<int>(h.reset_cause);
  }
  void operator()(const link::DriveCommand& c) const {
    o << "\"type\":\"drive_command\",\"speed_mmps\":" << c.speed_mmps
      << ",\"steering_mrad\":" << c.steering_mrad << ",\"flags\":" << static_cast<int>(c.flags);
  }
  void operator()(const link::ClearLatch& c) const {
    o << "\"type\":\"clear_latch\",\"faults\":" << static_cast<int>(c.faults);
  }
  void operator()(const link::SetCalibration& c) const {
    o << "\"type\":\"set_calibration\",\"servo_centre_ticks\":" << c.servo_centre_ticks
      << ",\"servo_left_ticks\":" << c.servo_left_ticks
      << ",\"servo_right_ticks\":" << c.servo_right_ticks
      << ",\"steering_left_mrad\":" << c.steering_left_mrad
      << ",\"steering_right_mrad\":" << c.steering_right_mrad;
  }
  void operator()(const link::SetConfig& c) const {
    o << "\"type\":\"set_config\",\"failsafe_timeout_ms\":" << c.failsafe_timeout_ms
      << ",\"ir_stop_mm\":" << c.ir_stop_mm;
  }
};

}  // namespace

std::string LinkMessageToJson(const LinkMessage& message) {
  std::ostringstream o;
  o << "{\"seq\":" << message.seq << ",";
  std::visit(ToJson{o}, message.payload);
  o << "}";
  return o.str();
}

int DecodeLink(std::istream& in, std::ostream& out) {
  LinkDecoder decoder;
  std::vector<LinkMessage> messages;
  char buf[4096];
  while (in.read(buf, sizeof(buf)) || in.gcount() > 0) {
    const auto n = static_cast<std::size_t>(in.gcount());
    messages.clear();
    decoder.Feed(std::span(reinterpret_cast<const std::uint8_t*>(buf), n), 0, &messages);
    for (const auto& m : messages) out << LinkMessageToJson(m) << "\n";
  }
  const LinkCounters& k = decoder.counters();
  out << "frames=" << k.frames << " bad_crc=" << k.bad_crc << " bad_cobs=" << k.bad_cobs
      << " bad_length=" << k.bad_length << " bad_version=" << k.bad_version
      << " unknown_type=" << k.unknown_type << " oversize=" << k.oversize
      << " seq_gaps=" << k.seq_gaps << " skipped_bytes=" << k.skipped_bytes << "\n";
  return 0;
}

}  // namespace autopilot::drivers
