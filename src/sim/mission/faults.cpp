#include "autopilot/sim/faults.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/sim/simulation.hpp"
#include "uniform.hpp"

namespace autopilot::sim {
namespace {

// The drive the fault is timed against: start-up (fix, arming) and the route at a typical speed.
constexpr double kStartUpS = 8.0;
constexpr double kTypicalSpeedMps = 0.6;

constexpr std::array<FaultKindInfo, 11> kFaults = {{
    {FaultKind::kNone, "none", "no fault beyond the campaign's own (boxes, a 4 s GNSS outage)",
     Expected::kArrive, false},
    {FaultKind::kGnssOutage, "gnss_outage_30s", "no GNSS epoch for 30 s", Expected::kArrive, true,
     30.0},
    {FaultKind::kGnssJump, "gnss_jump_15m", "the reported position 15 m off for 20 s",
     Expected::kArrive, true, 20.0},
    {FaultKind::kLidarSilent, "lidar_silent_3s", "no lidar bytes for 3 s", Expected::kArrive, true,
     3.0},
    {FaultKind::kLinkBlip, "link_silent_0.5s", "no Mega telemetry for 0.5 s", Expected::kArrive,
     true, 0.5},
    {FaultKind::kLinkSilent, "link_silent_5s", "no Mega telemetry for 5 s", Expected::kArrive, true,
     5.0},
    {FaultKind::kSerialGarbage, "serial_garbage",
     "random bytes on the lidar (1 kB/s), GNSS (100 B/s) and link (20 B/s) lines for 10 s",
     Expected::kArrive, true, 10.0},
    {FaultKind::kBatteryLow, "battery_low", "the main pack reads 21.3 V from then on",
     Expected::kReturn, true, 0.0},
    {FaultKind::kEstopResume, "estop_resume",
     "the operator's e-stop; released, and a signed resume, 5 s later", Expected::kArrive, true,
     5.0},
    {FaultKind::kPedestrianStepOut, "pedestrian_step_out",
     "a person steps out across the path 1.5 m in front of the car", Expected::kArrive, true, 0.0},
    {FaultKind::kParkedCarOnWay, "parked_car_on_way",
     "a car parked across the route's way, 30-70 % along it", Expected::kArriveOrNoRoute, false},
}};


// The half width of the drivable way nearest p (its buffered segment).
double HalfWidthAt(const World& world, Point2 p) {
  double best = std::numeric_limits<double>::infinity();
  double half = 2.0;
  for (const DrivableSegment& s : world.drivable_segments()) {
    const double vx = s.b.x_m - s.a.x_m;
    const double vy = s.b.y_m - s.a.y_m;
    const double l2 = vx * vx + vy * vy;
    const double t =
        l2 > 0 ? std::clamp(((p.x_m - s.a.x_m) * vx + (p.y_m - s.a.y_m) * vy) / l2, 0.0, 1.0)
               : 0.0;
    const double d = std::hypot(p.x_m - (s.a.x_m + t * vx), p.y_m - (s.a.y_m + t * vy));
    if (d < best) {
      best = d;
      half = s.half_width_m;
    }
  }
  return half;
}

}  // namespace

const char* ExpectedName(Expected expected) {
  switch (expected) {
    case Expected::kArrive:
      return "arrive";
    case Expected::kReturn:
      return "return";
    case Expected::kArriveOrNoRoute:
      return "arrive or no route";
  }
  return "?";
}

std::span<const FaultKindInfo> FaultKinds() { return kFaults; }

const FaultKindInfo& InfoOf(FaultKind kind) {
  for (const FaultKindInfo& f : kFaults)
    if (f.kind == kind) return f;
  return kFaults.front();
}

std::optional<FaultKind> FaultKindNamed(std::string_view name) {
  for (const FaultKindInfo& f : kFaults)
    if (name == f.name) return f.kind;
  return std::nullopt;
}

FaultSchedule DrawFault(FaultKind kind, double route_m,
                        const std::vector<Eigen::Vector2d>& route_xy, const World& world,
                        std::uint64_t stream) {
  std::mt19937_64 rng(stream * 0xD1B54A32D192ED03ULL + static_cast<std::uint64_t>(kind) + 17);
  FaultSchedule f;
  f.kind = kind;
  const double drive_s = std::max(route_m, 1.0) / kTypicalSpeedMps;
  const double at = kStartUpS + UniformIn(&rng, 0.2, 0.7) * drive_s;
  const FaultKindInfo& info = InfoOf(kind);
  if (info.timed) {
    f.at_s = at;
    f.for_s = info.for_s;
  }
  // What a fault needs beyond its time, drawn after it.
  if (kind == FaultKind::kGnssJump) {
    const double a = UniformIn(&rng, -M_PI, M_PI);
    f.jump_east_m = 15.0 * std::cos(a);
    f.jump_north_m = 15.0 * std::sin(a);
  } else if (kind == FaultKind::kPedestrianStepOut) {
    f.side = (rng() & 1) != 0 ? 1 : -1;
  } else if (kind == FaultKind::kParkedCarOnWay) {
    const double len = mapping::PolylineLength(route_xy);
    if (len <= 0) return f;
    Eigen::Vector2d c;
    Eigen::Vector2d dir;
    mapping::PointAtArc(route_xy, UniformIn(&rng, 0.3, 0.7) * len, &c, &dir);
    PlacedBox car;
    car.x_m = c.x();
    car.y_m = c.y();
    // Across the way: its length spans the buffered width and half a metre beyond each side.
    car.yaw_rad = std::atan2(dir.x(), -dir.y());
    car.length_m = std::min(2.0 * HalfWidthAt(world, {c.x(), c.y()}) + 1.0, 20.0);
    car.width_m = 1.8;
    car.height_m = 1.5;
    f.car = car;
  }
  return f;
}

void ApplyFault(const FaultSchedule& fault, SimulationOptions* sim) {
  DeviceFaultOptions& d = sim->faults;
  GnssFaultOptions& g = sim->gnss.faults;
  switch (fault.kind) {
    case FaultKind::kNone:
    case FaultKind::kParkedCarOnWay:
      break;
    case FaultKind::kGnssOutage:
      g.silent_from_s = fault.at_s;
      g.silent_for_s = fault.for_s;
      break;
    case FaultKind::kGnssJump:
      g.jump_at_s = fault.at_s;
      g.jump_for_s = fault.for_s;
      g.jump_east_m = fault.jump_east_m;
      g.jump_north_m = fault.jump_north_m;
      break;
    case FaultKind::kLidarSilent:
      d.lidar_silent_from_s = fault.at_s;
      d.lidar_silent_for_s = fault.for_s;
      break;
    case FaultKind::kLinkBlip:
    case FaultKind::kLinkSilent:
      d.link_silent_from_s = fault.at_s;
      d.link_silent_for_s = fault.for_s;
      break;
    case FaultKind::kSerialGarbage:
      d.garbage_from_s = fault.at_s;
      d.garbage_for_s = fault.for_s;
      // A byte between two 100 Hz link frames spoils the next one (COBS, CRC): 20 B/s loses
      // ~18 % of them, and three in a row (the supervisor's staleness) about once a second.
      d.lidar_garbage_bytes_per_s = 1000.0;
      d.gnss_garbage_bytes_per_s = 100.0;
      d.link_garbage_bytes_per_s = 20.0;
      break;
    case FaultKind::kBatteryLow:
      sim->mega.battery_low_at_s = fault.at_s;
      break;
    case FaultKind::kEstopResume:
      sim->events.estop_at_s = fault.at_s;
      sim->events.estop_hold_s = fault.for_s;
      break;
    case FaultKind::kPedestrianStepOut:
      sim->events.step_out_at_s = fault.at_s;
      sim->events.step_out_side = fault.side;
      break;
  }
}

Verdict Judge(Expected expected, const MissionOutcome& o, double tolerance_m) {
  Verdict v;
  const auto fail = [&](std::string cls, std::string cause) {
    v.as_expected = false;
    v.cause_class = std::move(cls);
    v.cause = std::move(cause);
    return v;
  };
  if (o.collisions > 0) return fail("collision", std::to_string(o.collisions) + " collision(s)");
  const bool off = !(o.goal_error_m >= 0 && o.goal_error_m <= tolerance_m);
  char err[64];
  std::snprintf(err, sizeof(err), "%.2f m", o.goal_error_m);
  if (o.mission == "arrived") {
    if (expected == Expected::kReturn) return fail("not_returned", "arrived instead of returning");
    if (off) return fail("off_goal", std::string("arrived ") + err + " from the goal");
  } else if (o.mission == "returned") {
    if (expected != Expected::kReturn) return fail("returned", "returned: " + o.reason);
    if (off) return fail("off_goal", std::string("returned ") + err + " from the start");
  } else {
    const bool no_route = o.reason.find("no route") != std::string::npos;
    if (!(expected == Expected::kArriveOrNoRoute && no_route))
      return fail(no_route ? "no_route" : "failed", "failed: " + o.reason);
  }
  v.as_expected = true;
  return v;
}

}  // namespace autopilot::sim
