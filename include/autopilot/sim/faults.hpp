#pragma once
// The proving ground's faults: what each one does to a delivery, when, and the outcome the
// delivery must end in. FaultKinds() is the whole table; `autopilot sim --faults` prints it,
// `autopilot sim --campaign N --fault KIND` injects one into each mission and judges the mission
// against it (Judge), by the truth.
// Units: metres, seconds of simulated time from the start of the run.
// Determinism: DrawFault is a pure function of its arguments (the same on every standard
// library); a mission's fault comes from its own stream, so the missions of a campaign are the
// same whatever fault is injected into them.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "autopilot/sim/world.hpp"

namespace autopilot::sim {

struct SimulationOptions;

enum class FaultKind : std::uint8_t {
  kNone = 0,
  kGnssOutage,         // no GNSS epoch for 30 s
  kGnssJump,           // the reported position 15 m off for 20 s
  kLidarSilent,        // no lidar bytes for 3 s
  kLinkBlip,           // the Mega's telemetry stops for 0.5 s
  kLinkSilent,         // ... for 5 s
  kSerialGarbage,      // random bytes mixed into the lidar, GNSS and link streams for 10 s
  kBatteryLow,         // the main pack reads below safety.battery_low_v from then on
  kEstopResume,        // the operator's e-stop, released and a signed resume 5 s later
  kPedestrianStepOut,  // a person steps into the way 1.5 m in front of the car
  kParkedCarOnWay,     // a car parked across the route's way, from the start
};

// What the delivery must end in, judged by the truth (never by the robot's own verdict).
enum class Expected : std::uint8_t {
  kArrive,           // mission=arrived within the tolerance of the goal, no collision
  kReturn,           // mission=returned within the tolerance of the start, no collision
  kArriveOrNoRoute,  // arrived as kArrive, or failed with "no route" (honest), no collision
};
const char* ExpectedName(Expected expected);  // "arrive", "return", "arrive or no route"

struct FaultKindInfo {
  FaultKind kind = FaultKind::kNone;
  const char* name = "";     // "gnss_outage_30s": the --fault argument
  const char* injects = "";  // what it does, for the table
  Expected expected = Expected::kArrive;
  bool timed = true;   // starts at a drawn time of the drive (else: none, or from the start)
  double for_s = 0.0;  // how long it lasts once started (0: a step, or for the rest of the run)
};

std::span<const FaultKindInfo> FaultKinds();
const FaultKindInfo& InfoOf(FaultKind kind);
std::optional<FaultKind> FaultKindNamed(std::string_view name);

// One mission's fault.
struct FaultSchedule {
  FaultKind kind = FaultKind::kNone;
  double at_s = -1.0;  // when it starts; < 0: never (kNone, kParkedCarOnWay)
  double for_s = 0.0;  // how long it lasts (0: a step, or for the rest of the run)
  double jump_east_m = 0.0;  // kGnssJump
  double jump_north_m = 0.0;
  int side = 1;                    // kPedestrianStepOut: from the car's left (+1) or right (-1)
  std::optional<PlacedBox> car;    // kParkedCarOnWay: the car, across the way
};

// The time of a mission's fault: somewhere in the middle of the drive, expected to take
// route_m / 0.6 m/s after ~8 s of start-up. `route_xy` (map frame) and `world` place the parked
// car for kParkedCarOnWay (30-70 % along the route, across its way); `stream` is the mission's
// own seed.
FaultSchedule DrawFault(FaultKind kind, double route_m,
                        const std::vector<Eigen::Vector2d>& route_xy, const World& world,
                        std::uint64_t stream);

// Writes the device faults and the scripted events of `fault` into the simulator's options (the
// parked car goes with the campaign's boxes: PlacedBox).
void ApplyFault(const FaultSchedule& fault, SimulationOptions* sim);

// A delivery's end, as scored by the simulator.
struct MissionOutcome {
  std::string mission;   // "arrived", "returned", "failed"
  std::string reason;    // why it failed or returned
  double goal_error_m = -1.0;  // truth distance to the goal (the start after a return); < 0: none
  int collisions = 0;
};

struct Verdict {
  bool as_expected = false;
  std::string cause;  // "" when as expected; else "collision", "off goal 4.2 m", "failed: ..."
  std::string cause_class;  // "" / "collision" / "off_goal" / "returned" / "not_returned" /
                            // "failed" / "no_route"
};

Verdict Judge(Expected expected, const MissionOutcome& outcome, double tolerance_m = 1.0);

}  // namespace autopilot::sim
