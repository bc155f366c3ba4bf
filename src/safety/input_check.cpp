#include "autopilot/safety/input_check.hpp"

#include <cstdio>

namespace autopilot::safety {

core::Status InputCheckOptions::Validate() const {
  if (!(stale_after_periods >= 1.5 && stale_after_periods <= 100)) {
    return core::InvalidArgumentError("stale_after_periods must be in [1.5, 100]");
  }
  return core::Status::Ok();
}

Verdict CheckInputs(const InputCheckOptions& options, const std::vector<InputHealth>& inputs,
                    core::TimeUs now_us) {
  Verdict v;
  char line[160];
  for (const InputHealth& in : inputs) {
    if (in.last_publish_us < 0) {
      v.failing.push_back(in.name + " never published");
      continue;
    }
    const double age_s = core::ToSeconds(now_us - in.last_publish_us);
    if (in.nominal_rate_hz > 0 && age_s > options.stale_after_periods / in.nominal_rate_hz) {
      std::snprintf(line, sizeof(line), "%s silent for %.2f s (nominal %.1f Hz)", in.name.c_str(),
                    age_s, in.nominal_rate_hz);
      v.failing.push_back(line);
      continue;
    }
    if (!in.last_valid) v.failing.push_back(in.name + " invalid");
  }
  v.allowed = v.failing.empty();
  if (!v.allowed) v.reason = v.failing.front();
  return v;
}

core::StatusOr<std::vector<InputHealth>> GatherInputs(const core::ChannelRegistry& registry,
                                                      const std::vector<std::string>& required) {
  std::vector<InputHealth> out;
  for (const std::string& name : required) {
    const core::ChannelBase* c = registry.Find(name);
    if (c == nullptr)
      return core::NotFoundError("required input channel '" + name + "' is not registered");
    const core::ChannelCounters k = c->counters();
    out.push_back({name, c->spec().nominal_rate_hz, k.last_publish_time_us, k.last_valid});
  }
  return out;
}

}  // namespace autopilot::safety
