#include "doctor.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/timex.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "autopilot/config/app_config.hpp"
#include "autopilot/core/format.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/link.hpp"
#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/serial_port.hpp"
#include "autopilot/drivers/ydlidar_x4.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/sim/site.hpp"
#include "task_table.hpp"

namespace autopilot::app {
namespace {

using Level = DoctorLine::Level;

DoctorLine Ok(const std::string& check, const std::string& detail) {
  return {Level::kOk, check, detail, ""};
}
DoctorLine Warn(const std::string& check, const std::string& detail, const std::string& fix) {
  return {Level::kWarn, check, detail, fix};
}
DoctorLine Fail(const std::string& check, const std::string& detail, const std::string& fix) {
  return {Level::kFail, check, detail, fix};
}


// A serial device opened for a check, or the line that says why it did not open.
struct OpenedPort {
  std::unique_ptr<drivers::SerialPort> port;
  std::optional<DoctorLine> failure;
};

OpenedPort OpenPort(const core::Clock& clock, const std::string& check,
                    const config::SerialDeviceConfig& device, drivers::DtrAtOpen dtr,
                    const std::string& udev_name) {
  OpenedPort out;
  if (!std::filesystem::exists(device.port)) {
    out.failure = Fail(check, device.port + ": no such device",
                       "is it plugged in? packaging/99-autopilot.rules names it " + udev_name +
                           " (docs/robot.md); or set the port in the config");
    return out;
  }
  drivers::SerialPortOptions o;
  o.path = device.port;
  o.baud = device.baud;
  o.dtr = dtr;
  o.reopen_period_s = 60.0;  // one try: the check says what failed
  out.port = std::make_unique<drivers::SerialPort>(o, clock);
  if (core::Status s = out.port->Open(); !s.ok()) {
    out.failure = Fail(check, device.port + ": " + s.message(),
                       s.message().find("EBUSY") != std::string::npos ||
                               s.message().find("busy") != std::string::npos
                           ? "another program has it open: stop the autopilot service first"
                           : "check the device's permissions (group dialout)");
    out.port.reset();
  }
  return out;
}

// Reads for up to `timeout_s`, handing each chunk to `take` until it returns true.
template <class Take>
bool ReadUntil(drivers::ByteSource& source, double timeout_s, Take take) {
  const auto give_up = std::chrono::steady_clock::now() +
                       std::chrono::microseconds(core::FromSeconds(timeout_s));
  std::array<std::uint8_t, 512> buf{};
  while (std::chrono::steady_clock::now() < give_up) {
    const drivers::IoResult r = source.ReadSome(buf, 50'000);
    if (r.status == drivers::IoStatus::kData && take(std::span(buf.data(), r.bytes))) return true;
    if (r.status == drivers::IoStatus::kClosed || r.status == drivers::IoStatus::kError) break;
  }
  return false;
}

DoctorLine CheckLidar(const config::AppConfig& c, const core::Clock& clock, double timeout_s) {
  const std::string what = "lidar";
  OpenedPort p = OpenPort(clock, what, c.lidar, drivers::DtrAtOpen::kAssert, "/dev/autopilot/lidar");
  if (p.failure) return *p.failure;
  const std::string at = c.lidar.port + " at " + std::to_string(c.lidar.baud) + " baud";
  // Stop any scan first (a scanning X4 ignores nothing, but its samples would bury the reply).
  const auto stop = drivers::EncodeX4Command(drivers::X4Command::kStop);
  const auto health = drivers::EncodeX4Command(drivers::X4Command::kHealth);
  p.port->Write(stop, 100'000);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  (void)p.port->Flush(drivers::FlushQueue::kInput);
  p.port->Write(health, 100'000);
  std::vector<std::uint8_t> got;
  std::optional<drivers::X4Health> reply;
  std::size_t seen = 0;
  ReadUntil(*p.port, timeout_s, [&](std::span<const std::uint8_t> bytes) {
    seen += bytes.size();
    got.insert(got.end(), bytes.begin(), bytes.end());
    for (std::size_t i = 0; i + 7 + drivers::kX4HealthBytes <= got.size(); ++i) {
      const auto header = drivers::DecodeX4ReplyHeader(std::span(got).subspan(i, 7));
      if (header && header->type == static_cast<std::uint8_t>(drivers::X4ReplyType::kHealth)) {
        reply = drivers::DecodeX4Health(std::span(got).subspan(i + 7, drivers::kX4HealthBytes));
        if (reply) return true;
      }
    }
    return false;
  });
  if (!reply) {
    return Fail(what,
                at + ": no health reply within " + core::FormatFixed(timeout_s, 1) + " s (" +
                    std::to_string(seen) + " bytes of something else)",
                seen > 0 ? "a wrong baud rate reads as noise: the X4 speaks 128000 (lidar.baud)"
                         : "is it an X4 on a CP2102 adapter, powered (USB 5 V, DTR)? lidar.baud "
                           "must be 128000");
  }
  if (reply->status != drivers::X4Health::kOk) {
    return Fail(what,
                at + ": health " + std::to_string(reply->status) + ", error code " +
                    std::to_string(reply->error_code),
                "the X4 reports a fault: power-cycle it; if it stays, see its manual's codes");
  }
  return Ok(what, at + ": YDLIDAR X4 health ok");
}

DoctorLine CheckMega(const config::AppConfig& c, const core::Clock& clock, double timeout_s) {
  const std::string what = "mega";
  // Opening with DTR pulses the Mega's reset: the firmware says Hello when it has booted.
  OpenedPort p = OpenPort(clock, what, c.link, drivers::DtrAtOpen::kAssert, "/dev/autopilot/mega");
  if (p.failure) return *p.failure;
  const std::string at = c.link.port + " at " + std::to_string(c.link.baud) + " baud";
  drivers::LinkDecoder decoder;
  std::vector<drivers::LinkMessage> messages;
  std::optional<link::Hello> hello;
  int frames = 0;
  std::size_t bytes_seen = 0;
  ReadUntil(*p.port, timeout_s, [&](std::span<const std::uint8_t> bytes) {
    bytes_seen += bytes.size();
    messages.clear();
    decoder.Feed(bytes, clock.NowUs(), &messages);
    for (const auto& m : messages) {
      ++frames;
      if (const auto* h = std::get_if<link::Hello>(&m.payload)) hello = *h;
    }
    return hello.has_value();
  });
  if (!hello) {
    return Fail(what,
                at + ": no Hello within " + core::FormatFixed(timeout_s, 1) + " s (" +
                    std::to_string(frames) + " link frames, " + std::to_string(bytes_seen) +
                    " bytes)",
                bytes_seen > 0 && frames == 0
                    ? "a wrong baud rate reads as noise: the firmware speaks 500000 (link.baud)"
                    : "is the firmware flashed (firmware/README.md)? it says Hello after a reset");
  }
  const safety::SupervisorOptions& s = c.supervisor;
  char version[64];
  std::snprintf(version, sizeof(version), "firmware %d.%d.%d, link protocol %d",
                hello->firmware_major, hello->firmware_minor, hello->firmware_patch,
                hello->protocol_version);
  if (hello->protocol_version != s.expected_protocol_version) {
    return Fail(what, at + ": " + version + ", this host speaks protocol " +
                          std::to_string(s.expected_protocol_version),
                "flash the firmware built with this autopilot (firmware/README.md)");
  }
  const std::array<int, 3> have = {hello->firmware_major, hello->firmware_minor,
                                   hello->firmware_patch};
  const std::array<int, 3> need = {s.min_firmware_major, s.min_firmware_minor,
                                   s.min_firmware_patch};
  if (have < need) {
    return Fail(what,
                at + ": " + version + ", older than " + std::to_string(need[0]) + "." +
                    std::to_string(need[1]) + "." + std::to_string(need[2]) +
                    " (safety.min_firmware_*): the supervisor will not arm",
                "flash the firmware built with this autopilot (firmware/README.md)");
  }
  return Ok(what, at + ": " + version);
}

DoctorLine CheckGnss(const config::AppConfig& c, const core::Clock& clock, double timeout_s) {
  const std::string what = "gnss";
  std::unique_ptr<drivers::ByteSource> source;
  std::string at;
  OpenedPort p;
  if (c.gnss.kind == "serial") {
    p = OpenPort(clock, what, {c.gnss.port, c.gnss.baud}, drivers::DtrAtOpen::kUnchanged,
                 "/dev/autopilot/gnss");
    if (p.failure) return *p.failure;
    at = c.gnss.port + " at " + std::to_string(c.gnss.baud) + " baud";
  } else {
    return Warn(what, "source " + c.gnss.kind + " (" + c.gnss.host + ":" +
                          std::to_string(c.gnss.net_port) + "): not checked",
                "start the phone's NMEA stream and watch GNSS_STATS once running");
  }
  drivers::NmeaParser parser;
  std::vector<drivers::GnssFix> fixes;
  std::optional<drivers::GnssFix> last;
  ReadUntil(*p.port, timeout_s, [&](std::span<const std::uint8_t> bytes) {
    parser.Feed(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                clock.NowUs(), &fixes);
    if (!fixes.empty()) last = fixes.back();
    return fixes.size() >= 2;  // two epochs: the stream is steady
  });
  const drivers::NmeaCounters& n = parser.counters();
  if (!last) {
    return Fail(what,
                at + ": no NMEA epoch within " + core::FormatFixed(timeout_s, 1) + " s (" +
                    std::to_string(n.sentences) + " sentences, " +
                    std::to_string(n.bad_checksum) + " with bad checksums)",
                n.bad_checksum > 0 || n.sentences == 0
                    ? "a wrong baud rate reads as noise: the NEO-M8N is set to gnss.baud (u-center)"
                    : "the receiver sends sentences but no epoch: enable GGA and RMC");
  }
  const int quality = last->quality.value_or(0);
  const std::string sats = std::to_string(last->sats_used.value_or(0)) + " satellites";
  const std::string hdop = last->hdop ? ", HDOP " + core::FormatFixed(*last->hdop, 1) : "";
  if (quality == 0) {
    return Warn(what, at + ": NMEA ok, no fix yet (" + sats + hdop + ")",
                "give it open sky; a cold start takes ~30 s");
  }
  return Ok(what, at + ": NMEA ok, fix quality " + std::to_string(quality) + ", " + sats + hdop);
}

DoctorLine CheckCamera(const config::AppConfig& c) {
  const std::string what = "camera";
  if (!c.camera.frames()) return Ok(what, "not used by this config");
  if (c.camera.source == "folder") return Ok(what, "a recording: " + c.camera.folder);
  if (c.camera.colour() && c.camera.colour_device.empty()) {
    return Fail(what, "the config uses colour frames but camera.colour_device is \"\"",
                "set camera.colour_device (the Astra's UVC node)");
  }
  if (c.camera.colour_device.empty()) return Ok(what, "depth only (OpenNI2): not checked here");
  const int fd = open(c.camera.colour_device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    return Fail(what, c.camera.colour_device + ": " + std::strerror(e),
                e == ENOENT ? "plug the Astra in (USB 3)" : "check the group (video)");
  }
  close(fd);
  return Ok(what, c.camera.colour_device + " opens");
}

DoctorLine CheckCalibration(const config::AppConfig& c) {
  if (c.calibration_path.empty()) {
    return Warn("calibration", "no calibration file (calibration.file)",
                "run `autopilot calibrate ... --out F` and name F in calibration.file");
  }
  return Ok("calibration", c.calibration_path + " read (it parsed with the config)");
}

DoctorLine CheckMap(const config::AppConfig& c, const std::string& start) {
  const std::string what = "map";
  auto site = sim::LoadSite(c.site_path);
  if (!site.ok()) return Fail(what, site.status().message(), "fix site.toml or [site] settings");
  const mapping::GeoOrigin origin{site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m};
  auto map = mapping::LoadRoutingMap(site->map_path, origin, site->route);
  if (!map.ok()) return Fail(what, map.status().message(), "re-export the site's map");
  const std::string where = start.empty() ? c.sim.start_place : start;
  if (where.empty()) {
    return Warn(what, site->map_path + " loads; no start place to check",
                "give --at PLACE (where the robot will stand)");
  }
  auto ll = mapping::ResolveGoal(*(*map)->places, where);
  if (!ll.ok()) {
    return Fail(what, "start '" + where + "': " + ll.status().message(),
                "name a place of this map (`autopilot places`) or give \"lat,lon\"");
  }
  const mapping::OsmMap& m = (*map)->map;
  if (ll->first < m.min_lat_deg || ll->first > m.max_lat_deg || ll->second < m.min_lon_deg ||
      ll->second > m.max_lon_deg) {
    return Fail(what,
                "start '" + where + "' (" + core::FormatFixed(ll->first, 6) + ", " +
                    core::FormatFixed(ll->second, 6) + ") is outside the map " + site->map_path,
                "use the map of the site the robot is on (--site, [site] settings)");
  }
  auto snapped = (*map)->router->Snap(ll->first, ll->second);
  if (!snapped.ok()) {
    return Fail(what, "start '" + where + "': " + snapped.status().message(),
                "the start must be near a routable way of the map");
  }
  return Ok(what, site->map_path + " loads; start '" + where + "' is " +
                      core::FormatFixed(snapped->distance_m, 1) + " m from a routable way");
}

void CheckSecret(const std::string& what, const std::string& path,
                 std::vector<DoctorLine>* out) {
  if (path.empty()) return;
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    out->push_back(Fail(what, path + ": " + std::strerror(errno), "create it (mode 0600)"));
    return;
  }
  const unsigned mode = st.st_mode & 0777U;
  char m[16];
  std::snprintf(m, sizeof(m), "%04o", mode);
  if ((mode & 077U) != 0) {
    out->push_back(Fail(what, path + " is mode " + m + ": others may read the key",
                        "chmod 600 " + path));
    return;
  }
  out->push_back(Ok(what, path + " mode " + m));
}

DoctorLine CheckRealTime(const config::AppConfig& c) {
  const std::string what = "real-time";
  int top = 0;
  std::set<int> cpus;
  for (const TaskRow& row : TaskTable()) {
    const auto o = c.tasks.find(row.spec.name);
    const int prio = o != c.tasks.end() ? o->second.priority : row.spec.priority;
    const int cpu = o != c.tasks.end() ? o->second.cpu : row.spec.cpu;
    top = std::max(top, prio);
    if (cpu >= 0) cpus.insert(cpu);
  }
  std::string detail;
  std::optional<DoctorLine> problem;
  // Try it on a thread of our own: what the runner will ask for.
  std::thread probe([&] {
    sched_param p{};
    p.sched_priority = top;
    const int e = top > 0 ? pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) : 0;
    if (e != 0) {
      rlimit rl{};
      getrlimit(RLIMIT_RTPRIO, &rl);
      problem = Warn(what,
                     "SCHED_FIFO " + std::to_string(top) + " refused (" + std::strerror(e) +
                         ", RLIMIT_RTPRIO " + std::to_string(rl.rlim_cur) +
                         "): the tasks run at normal priority",
                     "run as the service (LimitRTPRIO=90, CAP_SYS_NICE) or give the user "
                     "rtprio in /etc/security/limits.d");
      return;
    }
    const long n = sysconf(_SC_NPROCESSORS_ONLN);
    for (int cpu : cpus) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<std::size_t>(cpu), &set);
      if (cpu >= n || pthread_setaffinity_np(pthread_self(), sizeof(set), &set) != 0) {
        problem = Warn(what,
                       "CPU " + std::to_string(cpu) + " for a task's pin is not available (" +
                           std::to_string(n) + " online)",
                       "change tasks.<name>.cpu, or the service's CPUAffinity");
        return;
      }
    }
    detail = "SCHED_FIFO " + std::to_string(top) + " allowed; CPU pins " +
             std::to_string(cpus.size()) + " of " + std::to_string(n) + " CPUs available";
  });
  probe.join();
  return problem ? *problem : Ok(what, detail);
}

DoctorLine CheckClock() {
  timex tx{};
  const int state = adjtimex(&tx);
  if (state == TIME_ERROR || (tx.status & STA_UNSYNC) != 0) {
    return Warn("clock", "not synchronised (adjtimex): logs and GNSS time will disagree",
                "enable NTP (systemd-timesyncd or chrony), or chrony with the GNSS's time");
  }
  return Ok("clock", "synchronised, estimated error " + std::to_string(tx.esterror) + " us");
}

}  // namespace

std::vector<DoctorLine> RunDoctor(const DoctorOptions& options) {
  std::vector<DoctorLine> out;
  auto config = config::LoadAppConfig(options.config_path, TaskSpecs());
  if (!config.ok()) {
    out.push_back(Fail("config", config.status().message(), "fix the line it names"));
    return out;
  }
  out.push_back(Ok("config", options.config_path + " parses"));
  const config::AppConfig& c = *config;
  core::SteadyClock clock;
  out.push_back(CheckLidar(c, clock, options.device_timeout_s));
  out.push_back(CheckMega(c, clock, options.device_timeout_s));
  out.push_back(CheckGnss(c, clock, options.device_timeout_s));
  out.push_back(CheckCamera(c));
  out.push_back(CheckCalibration(c));
  out.push_back(CheckMap(c, options.start));
  CheckSecret("operator key", c.operator_key_file, &out);
  CheckSecret("web token", c.web.token_file, &out);
  out.push_back(CheckRealTime(c));
  out.push_back(CheckClock());
  return out;
}

std::string FormatDoctorLine(const DoctorLine& line) {
  const char* level = line.level == Level::kOk     ? "ok  "
                      : line.level == Level::kWarn ? "warn"
                                                   : "FAIL";
  char head[64];
  std::snprintf(head, sizeof(head), "%s  %-13s", level, line.check.c_str());
  std::string s = head + line.detail;
  if (!line.fix.empty()) s += "\n      -> " + line.fix;
  return s;
}

int DoctorExitCode(const std::vector<DoctorLine>& lines) {
  int code = 0;
  for (const DoctorLine& l : lines) {
    code = std::max(code, l.level == Level::kFail ? 2 : l.level == Level::kWarn ? 1 : 0);
  }
  return code;
}

}  // namespace autopilot::app
