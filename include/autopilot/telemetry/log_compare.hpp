#pragma once
// Two LCM logs compared channel by channel: each channel's events in order, by time (relative
// to each log's first event) and payload bytes. What `autopilot compare` prints: a replay's log
// against the log it replayed, a run before and after a change.
// Thread-safety: none needed (pure function of two files).

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::telemetry {

struct ChannelComparison {
  std::string channel;
  std::int64_t a_events = 0;
  std::int64_t b_events = 0;
  std::int64_t equal = 0;  // leading events equal in time and bytes
  // "" when the channel's events are the same; else the first difference, in words.
  std::string first_difference;
  bool same() const { return first_difference.empty(); }
};

// `channels`: the channels to compare (absent from both logs: same, 0 events); empty = every
// channel either log holds, sorted by name. NotFound when a log cannot be opened.
core::StatusOr<std::vector<ChannelComparison>> CompareLogs(
    const std::string& a_path, const std::string& b_path,
    const std::vector<std::string>& channels = {});

// One line per channel: "POSE_ESTIMATE  2000 2000  equal" or "... differs: <first difference>".
std::string FormatComparison(const std::vector<ChannelComparison>& rows);

}  // namespace autopilot::telemetry
