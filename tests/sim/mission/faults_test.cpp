// The proving ground's fault table, its draws, what each fault sets in the simulator, the
// judging by the truth, the campaign's missions under a fault, and the two scripted events the
// simulator plays (a person stepping out, garbage on the GNSS line in a window).

#include "autopilot/sim/faults.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "autopilot/drivers/nmea.hpp"
#include "autopilot/sim/campaign.hpp"
#include "autopilot/sim/simulation.hpp"

namespace autopilot::sim {
namespace {

const std::string kSite = std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml";

TEST(FaultsTest, TableNamesElevenFaultsOnceEach) {
  std::set<std::string> names;
  for (const FaultKindInfo& f : FaultKinds()) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    ASSERT_TRUE(FaultKindNamed(f.name).has_value());
    EXPECT_EQ(*FaultKindNamed(f.name), f.kind);
    EXPECT_EQ(InfoOf(f.kind).name, std::string(f.name));
  }
  EXPECT_EQ(names.size(), 11u);
  EXPECT_FALSE(FaultKindNamed("gnss_outage").has_value());
  EXPECT_EQ(InfoOf(FaultKind::kBatteryLow).expected, Expected::kReturn);
  EXPECT_EQ(InfoOf(FaultKind::kParkedCarOnWay).expected, Expected::kArriveOrNoRoute);
}

TEST(FaultsTest, JudgeGoesByTheTruth) {
  const auto judge = [](Expected e, const char* mission, double error, int collisions = 0,
                        const char* reason = "") {
    return Judge(e, MissionOutcome{mission, reason, error, collisions});
  };
  EXPECT_TRUE(judge(Expected::kArrive, "arrived", 0.4).as_expected);
  const Verdict off = judge(Expected::kArrive, "arrived", 4.2);
  EXPECT_FALSE(off.as_expected);
  EXPECT_EQ(off.cause_class, "off_goal");
  EXPECT_NE(off.cause.find("4.20 m"), std::string::npos) << off.cause;
  EXPECT_EQ(judge(Expected::kArrive, "arrived", 0.2, 1).cause_class, "collision");
  EXPECT_EQ(judge(Expected::kArrive, "returned", 0.2).cause_class, "returned");
  EXPECT_EQ(judge(Expected::kArrive, "failed", -1, 0, "timeout").cause_class, "failed");
  EXPECT_EQ(judge(Expected::kArrive, "failed", -1, 0, "no route to X").cause_class, "no_route");
  EXPECT_TRUE(judge(Expected::kReturn, "returned", 0.6).as_expected);
  EXPECT_EQ(judge(Expected::kReturn, "returned", 1.6).cause_class, "off_goal");
  EXPECT_EQ(judge(Expected::kReturn, "arrived", 0.1).cause_class, "not_returned");
  EXPECT_TRUE(judge(Expected::kArriveOrNoRoute, "failed", -1, 0, "no route to X").as_expected);
  EXPECT_TRUE(judge(Expected::kArriveOrNoRoute, "arrived", 0.9).as_expected);
  EXPECT_FALSE(judge(Expected::kArriveOrNoRoute, "failed", -1, 0, "timeout").as_expected);
  EXPECT_FALSE(judge(Expected::kArriveOrNoRoute, "failed", -1, 1, "no route").as_expected);
}

TEST(FaultsTest, CampaignMissionsAreTheSameUnderEveryFault) {
  auto plain = PlanCampaign(kSite, CampaignOptions{}, 6, 31);
  ASSERT_TRUE(plain.ok()) << plain.status().ToString();
  for (const FaultKindInfo& f : FaultKinds()) {
    auto faulted = PlanCampaign(kSite, CampaignOptions{}, 6, 31, f.kind);
    ASSERT_TRUE(faulted.ok()) << faulted.status().ToString();
    auto again = PlanCampaign(kSite, CampaignOptions{}, 6, 31, f.kind);
    ASSERT_TRUE(again.ok());
    for (std::size_t i = 0; i < plain->size(); ++i) {
      const CampaignMission& a = (*plain)[i];
      const CampaignMission& b = (*faulted)[i];
      EXPECT_EQ(a.start_place, b.start_place);
      EXPECT_EQ(a.goal_place, b.goal_place);
      EXPECT_EQ(a.boxes.size(), b.boxes.size());
      EXPECT_EQ(a.gnss_outage_from_s, b.gnss_outage_from_s);
      EXPECT_EQ(b.fault.kind, f.kind);
      EXPECT_EQ(b.fault.at_s, (*again)[i].fault.at_s) << f.name << ": not a pure function";
      const double drive_s = b.route_length_m / 0.6;
      if (f.kind == FaultKind::kNone || f.kind == FaultKind::kParkedCarOnWay) {
        EXPECT_LT(b.fault.at_s, 0.0);
      } else {
        EXPECT_GE(b.fault.at_s, 8.0 + 0.2 * drive_s - 1e-9) << f.name;
        EXPECT_LE(b.fault.at_s, 8.0 + 0.7 * drive_s + 1e-9) << f.name;
      }
      if (f.kind == FaultKind::kGnssJump) {
        EXPECT_NEAR(std::hypot(b.fault.jump_east_m, b.fault.jump_north_m), 15.0, 1e-9);
      }
      EXPECT_EQ(b.fault.car.has_value(), f.kind == FaultKind::kParkedCarOnWay);
      if (b.fault.car) {
        EXPECT_GE(b.fault.car->length_m, 2.0);  // across a way of at least 1 m
        EXPECT_EQ(b.fault.car->width_m, 1.8);
      }
    }
  }
}

SimulationOptions Campus() {
  SimulationOptions o;
  o.site_path = kSite;
  o.seed = 7;
  o.start_place = "Hale Library";
  o.gnss.time_known_s = 0;
  o.gnss.time_to_first_fix_s = 0;
  return o;
}

TEST(FaultsTest, ApplyFaultSetsTheDevicesFaults) {
  FaultSchedule f;
  f.at_s = 30.0;
  f.for_s = 5.0;
  SimulationOptions o = Campus();
  f.kind = FaultKind::kLinkSilent;
  ApplyFault(f, &o);
  EXPECT_EQ(o.faults.link_silent_from_s, 30.0);
  EXPECT_EQ(o.faults.link_silent_for_s, 5.0);
  f.kind = FaultKind::kBatteryLow;
  ApplyFault(f, &o);
  EXPECT_EQ(o.mega.battery_low_at_s, 30.0);
  f.kind = FaultKind::kEstopResume;
  ApplyFault(f, &o);
  EXPECT_EQ(o.events.estop_at_s, 30.0);
  EXPECT_EQ(o.events.estop_hold_s, 5.0);
  f.kind = FaultKind::kSerialGarbage;
  ApplyFault(f, &o);
  EXPECT_EQ(o.faults.garbage_from_s, 30.0);
  EXPECT_GT(o.faults.gnss_garbage_bytes_per_s, 0.0);
  EXPECT_TRUE(o.Validate().ok());
  SimulationOptions untouched;
  f.kind = FaultKind::kNone;
  ApplyFault(f, &untouched);
  EXPECT_LT(untouched.events.estop_at_s, 0.0);
  EXPECT_LT(untouched.faults.link_silent_from_s, 0.0);
}


// The person appears beside the car's path, 1.5 m ahead of its bumper, crosses and is gone.
TEST(FaultsTest, PersonStepsOutInFrontOfTheCar) {
  SimulationOptions o = Campus();
  o.events.step_out_at_s = 1.0;
  o.events.step_out_side = 1;
  auto sim = Simulation::Create(o);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  DeviceBytes out;
  (*sim)->Step(0, &out);
  const std::size_t seeded = (*sim)->world().pedestrians().size();
  (*sim)->Step(990'000, &out);
  EXPECT_EQ((*sim)->world().pedestrians().size(), seeded);
  (*sim)->Step(1'000'000, &out);
  ASSERT_EQ((*sim)->world().pedestrians().size(), seeded + 1);
  const VehicleState& v = (*sim)->vehicle();
  const Circle p = (*sim)->world().pedestrians().back();
  const double dx = p.centre.x_m - v.x_m;
  const double dy = p.centre.y_m - v.y_m;
  const double ahead = dx * std::cos(v.yaw_rad) + dy * std::sin(v.yaw_rad);
  const double left = -dx * std::sin(v.yaw_rad) + dy * std::cos(v.yaw_rad);
  const VehicleOptions& vo = o.vehicle;
  EXPECT_NEAR(ahead, vo.length_m - vo.rear_overhang_m + 1.5, 0.05);
  EXPECT_NEAR(left, 0.5 * vo.width_m + 0.6 - 0.01, 0.02);  // 10 ms walked
  // In the path (|left| < half the width) a little later, then gone.
  bool crossed = false;
  core::TimeUs t = 1'000'000;
  for (; t < 20'000'000 && (*sim)->world().pedestrians().size() > seeded; t += 10'000) {
    (*sim)->Step(t, &out);
    if ((*sim)->world().pedestrians().size() <= seeded) break;
    const Circle q = (*sim)->world().pedestrians().back();
    const double l = -(q.centre.x_m - v.x_m) * std::sin(v.yaw_rad) +
                     (q.centre.y_m - v.y_m) * std::cos(v.yaw_rad);
    crossed |= std::abs(l) < 0.5 * vo.width_m;
  }
  EXPECT_TRUE(crossed);
  EXPECT_EQ((*sim)->world().pedestrians().size(), seeded);
  EXPECT_NEAR(core::ToSeconds(t) - 1.0, (vo.width_m + 4.6) / 1.0, 0.1);
}

// Garbage on the GNSS line only inside its window; the NMEA parser counts it and keeps the fixes.
TEST(FaultsTest, GnssGarbageOnlyInItsWindow) {
  SimulationOptions o = Campus();
  o.faults.gnss_garbage_bytes_per_s = 2000.0;
  o.faults.garbage_from_s = 2.0;
  o.faults.garbage_for_s = 2.0;
  auto sim = Simulation::Create(o);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  drivers::NmeaParser before;
  drivers::NmeaParser during;
  int fixes_during = 0;
  for (core::TimeUs t = 0; t <= 6'000'000; t += 10'000) {
    DeviceBytes out;
    (*sim)->Step(t, &out);
    const bool in = t >= 2'000'000 && t < 4'000'000;
    for (const BytesAt& c : out.gnss) {
      std::vector<drivers::GnssFix> fixes;
      const std::string_view bytes(reinterpret_cast<const char*>(c.bytes.data()), c.bytes.size());
      (in ? during : before).Feed(bytes, c.time_us, &fixes);
      if (in) fixes_during += static_cast<int>(fixes.size());
    }
  }
  const auto bad = [](const drivers::NmeaCounters& c) {
    return c.bad_checksum + c.truncated + c.skipped_bytes + c.malformed;
  };
  EXPECT_EQ(bad(before.counters()), 0u);
  EXPECT_GT(bad(during.counters()), 0u);
  EXPECT_GT(fixes_during, 0);
}

}  // namespace
}  // namespace autopilot::sim
