#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/calibration/csv_table.hpp"
#include "autopilot/calibration/steering_calibration.hpp"
#include "autopilot/calibration/tools.hpp"
#include "autopilot/drivers/link.hpp"
#include "autopilot/drivers/serial_port.hpp"

namespace autopilot::calibration {
namespace {

std::string Fmt(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

// Reads from `port` until a Telemetry arrives or `deadline_us` passes; the latest one read.
std::optional<link::Telemetry> ReadTelemetry(drivers::SerialPort& port,
                                             drivers::LinkDecoder& decoder,
                                             const core::Clock& clock, core::TimeUs until_us,
                                             bool keep_reading_until_deadline) {
  std::optional<link::Telemetry> last;
  std::uint8_t buf[256];
  std::vector<drivers::LinkMessage> messages;
  while (clock.NowUs() < until_us) {
    const auto r = port.ReadSome(buf, 20000);
    if (r.status != drivers::IoStatus::kData) continue;
    messages.clear();
    decoder.Feed(std::span<const std::uint8_t>(buf, r.bytes), clock.NowUs(), &messages);
    for (const auto& m : messages) {
      if (const auto* t = std::get_if<link::Telemetry>(&m.payload)) last = *t;
    }
    if (last && !keep_reading_until_deadline) break;
  }
  return last;
}

int WriteToFirmware(const SteeringCorrection& c, const SteeringToolArgs& args, std::ostream& out,
                    std::ostream& err) {
  core::SteadyClock clock;
  drivers::SerialPortOptions options;
  options.path = args.link_port;
  options.baud = args.link_baud;
  drivers::SerialPort port(options, clock);
  const core::Status open = port.Open();
  if (!open.ok()) {
    err << "autopilot: link " << args.link_port << ": " << open.ToString() << "\n";
    return 2;
  }
  drivers::LinkDecoder decoder;
  const auto timeout_us = static_cast<core::DurationUs>(args.link_timeout_s * 1e6);
  const auto before =
      ReadTelemetry(port, decoder, clock, clock.NowUs() + timeout_us, /*keep_reading=*/false);
  if (!before) {
    err << "autopilot: no telemetry from the firmware on " << args.link_port << " within "
        << args.link_timeout_s << " s\n";
    return 2;
  }
  // The firmware takes any seq after 1 s without an accepted host frame: the autopilot must not
  // be driving the link at the same time.
  const auto frame = drivers::EncodeLinkFrame(SteeringCalibrationMessage(c), 1);
  const auto w = port.Write(frame, 200000);
  if (w.status != drivers::IoStatus::kData) {
    err << "autopilot: link write failed: " << drivers::IoStatusName(w.status) << "\n";
    return 2;
  }
  // Two telemetry periods and the EEPROM write (one byte per 5 ms tick) later.
  const auto after = ReadTelemetry(port, decoder, clock, clock.NowUs() + 200000, true);
  if (!after) {
    err << "autopilot: no telemetry after the calibration frame\n";
    return 2;
  }
  const core::Status accepted =
      CheckCalibrationAccepted(before->rx_bad_frames, after->rx_bad_frames);
  if (!accepted.ok()) {
    err << "autopilot: " << accepted.ToString() << "\n";
    return 1;
  }
  out << "firmware on " << args.link_port << " took the calibration (stored in its EEPROM)\n";
  return 0;
}

}  // namespace

link::SetCalibration SteeringCalibrationMessage(const SteeringCorrection& s) {
  link::SetCalibration m{};
  m.servo_centre_ticks = static_cast<std::uint16_t>(s.servo_centre_ticks);
  m.servo_left_ticks = static_cast<std::uint16_t>(s.servo_left_ticks);
  m.servo_right_ticks = static_cast<std::uint16_t>(s.servo_right_ticks);
  m.steering_left_mrad = static_cast<std::int16_t>(s.steering_left_mrad);
  m.steering_right_mrad = static_cast<std::int16_t>(s.steering_right_mrad);
  return m;
}

core::Status CheckCalibrationAccepted(std::uint16_t rx_bad_frames_before,
                                      std::uint16_t rx_bad_frames_after) {
  if (rx_bad_frames_after != rx_bad_frames_before) {
    return core::FailedPreconditionError(
        "the firmware rejected the frame (rx_bad_frames " + std::to_string(rx_bad_frames_before) +
        " -> " + std::to_string(rx_bad_frames_after) +
        "): invalid calibration, stale seq (is the autopilot still running?) or a damaged frame");
  }
  return core::Status::Ok();
}

int RunSteeringCalibration(const SteeringToolArgs& args, std::ostream& out, std::ostream& err) {
  std::ifstream in(args.log_path, std::ios::binary);
  if (!in) {
    err << "autopilot: cannot open " << args.log_path << "\n";
    return 2;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  auto table = ParseCsv(ss.str());
  if (!table.ok()) {
    err << "autopilot: " << args.log_path << ": " << table.status().message() << "\n";
    return 2;
  }
  const char* names[5] = {"time_s", "servo_goal_ticks", "duty_permille", "speed_mps",
                          "yaw_rate_radps"};
  size_t cols[5] = {};
  for (int i = 0; i < 5; ++i) {
    auto c = table->Column(names[i]);
    if (!c.ok()) {
      err << "autopilot: " << args.log_path << ": " << c.status().message() << "\n";
      return 2;
    }
    cols[i] = static_cast<size_t>(*c);
  }
  std::vector<ManoeuvreSample> samples;
  for (const auto& row : table->rows) {
    ManoeuvreSample s;
    s.time_s = row[cols[0]];
    s.servo_goal_ticks = static_cast<int>(std::lround(row[cols[1]]));
    s.duty_permille = row[cols[2]];
    s.speed_mps = row[cols[3]];
    s.yaw_rate_radps = row[cols[4]];
    samples.push_back(s);
  }
  SteeringCalibrator::Options options;
  options.wheelbase_m = args.wheelbase_m;
  auto calibrator = SteeringCalibrator::Create(options);
  if (!calibrator.ok()) {
    err << "autopilot: " << calibrator.status().ToString() << "\n";
    return 2;
  }
  auto fit = calibrator->Fit(samples);
  if (!fit.ok()) {
    err << "autopilot: " << fit.status().ToString() << "\n";
    return 1;
  }
  const SteeringCorrection& c = fit->correction;
  out << "servo: centre " << Fmt(fit->centre_ticks, 1) << " ticks, left "
      << Fmt(fit->ticks_per_rad_left, 1) << " ticks/rad (" << c.servo_left_ticks << " at "
      << c.steering_left_mrad << " mrad), right " << Fmt(fit->ticks_per_rad_right, 1)
      << " ticks/rad (" << c.servo_right_ticks << " at " << c.steering_right_mrad << " mrad), rms "
      << Fmt(fit->steering_rms_rad, 4) << " rad\n"
      << "drive: forward deadband " << Fmt(c.forward_deadband_permille, 1) << " permille, "
      << Fmt(c.forward_mps_per_permille, 6) << " m/s per permille; reverse deadband "
      << Fmt(c.reverse_deadband_permille, 1) << ", " << Fmt(c.reverse_mps_per_permille, 6)
      << "; rms " << Fmt(fit->speed_rms_mps, 3) << " m/s\n";
  const std::string block =
      SteeringBlock(c, "autopilot calibrate steering: " + args.log_path +
                           " (the firmware stores the servo part; the drive fit is host-side)");
  if (args.out_path.empty()) {
    out << block;
  } else {
    std::ofstream f(args.out_path);
    f << block;
    if (!f) {
      err << "autopilot: cannot write " << args.out_path << "\n";
      return 2;
    }
    out << "wrote " << args.out_path << "\n";
  }
  if (!args.link_port.empty()) return WriteToFirmware(c, args, out, err);
  return 0;
}

}  // namespace autopilot::calibration
