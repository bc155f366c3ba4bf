#pragma once
// `autopilot doctor`: the pre-flight check a person runs on the robot before it moves. Each
// check is one line, ok / warn / fail, with what it saw and what to do:
//
//   config       the config parses (strictly; every error names the key and the line)
//   lidar        the port opens at its baud and the X4 answers a health request (status 0)
//   mega         the port opens and the firmware's Hello comes (DTR resets the board) with the
//                link protocol this host speaks and a firmware no older than safety.min_*
//   gnss         NMEA sentences with valid checksums arrive (serial at its baud, or the TCP
//                source connects); the fix state and satellites in use
//   camera       the colour device exists and opens (when the config uses the camera)
//   calibration  the calibration file is present and parses (when one is configured)
//   map          the site's map loads and the start place lies on its routable graph
//   key files    the operator key and the web token are mode 0600 (no group or other access)
//   real-time    SCHED_FIFO at the task table's highest priority is allowed, and its CPU pins
//   clock        the system clock is synchronised (adjtimex: NTP / chrony / GNSS time)
//
// The device checks talk to the devices: stop the autopilot service first (the ports are
// opened exclusively). Exit code by the worst line: 0 all ok, 1 a warning, 2 a failure.
// Thread-safety: none; one run at a time.

#include <string>
#include <vector>

namespace autopilot::app {

struct DoctorLine {
  enum class Level { kOk, kWarn, kFail };
  Level level = Level::kOk;
  std::string check;   // "lidar"
  std::string detail;  // what it saw
  std::string fix;     // what to do ("" when ok)
};

struct DoctorOptions {
  std::string config_path;
  std::string start;              // the start place or "lat,lon"; "" = sim.start_place
  double device_timeout_s = 3.0;  // per device: how long to wait for its answer
};

std::vector<DoctorLine> RunDoctor(const DoctorOptions& options);
// "ok    lidar        /dev/...: ..." then, for a warning or a failure, "      -> fix".
std::string FormatDoctorLine(const DoctorLine& line);
int DoctorExitCode(const std::vector<DoctorLine>& lines);

}  // namespace autopilot::app
