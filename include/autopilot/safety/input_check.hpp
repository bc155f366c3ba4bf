#pragma once
// The first layer of the safety supervisor: every input the robot needs to drive is checked for
// age against its nominal rate from the channel registry and for its producer's `valid` flag.
// The verdict names each failing input in words ("SCAN silent for 0.80 s", "GNSS_FIX never
// published", "IMU invalid"). Readiness checks, failsafe actions and authenticated commands are
// the supervisor issue's (4); they build on this.
// Thread-safety: pure function.

#include <string>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::safety {

struct InputCheckOptions {
  // An input is stale when older than this many of its nominal periods, [1.5, 100].
  double stale_after_periods = 3.0;
  // Inputs required to drive (channel names); event-driven channels (rate 0) only need to exist
  // and be valid.
  std::vector<std::string> required;
  core::Status Validate() const;
};

struct InputHealth {
  std::string name;
  double nominal_rate_hz = 0.0;
  core::TimeUs last_publish_us = -1;  // -1 = never
  bool last_valid = false;
};

struct Verdict {
  bool allowed = false;
  std::string reason;                // the first failing check; "" when allowed
  std::vector<std::string> failing;  // every failing check
};

Verdict CheckInputs(const InputCheckOptions& options, const std::vector<InputHealth>& inputs,
                    core::TimeUs now_us);

// The health of every `required` channel as the registry sees it; a name the registry lacks is
// an error (a config naming a channel that does not exist).
core::StatusOr<std::vector<InputHealth>> GatherInputs(const core::ChannelRegistry& registry,
                                                      const std::vector<std::string>& required);

}  // namespace autopilot::safety
