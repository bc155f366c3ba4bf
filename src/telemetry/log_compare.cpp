#include "autopilot/telemetry/log_compare.hpp"

#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <set>

namespace autopilot::telemetry {
namespace {

struct Event {
  std::int64_t t_us;  // since the log's first event
  std::vector<std::uint8_t> data;
};
using Channels = std::map<std::string, std::vector<Event>>;

core::StatusOr<Channels> ReadLog(const std::string& path) {
  lcm::LogFile log(path, "r");
  if (!log.good()) return core::NotFoundError("cannot open LCM log " + path);
  Channels out;
  std::int64_t first_us = -1;
  // A truncated or corrupt tail ends the read (the reader resyncs on the event magic).
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    if (first_us < 0) first_us = e->timestamp;
    const auto* d = static_cast<const std::uint8_t*>(e->data);
    out[e->channel].push_back({e->timestamp - first_us, {d, d + e->datalen}});
  }
  return out;
}

std::string Seconds(std::int64_t us) {
  char s[32];
  std::snprintf(s, sizeof(s), "%.6f s", static_cast<double>(us) / 1e6);
  return s;
}

ChannelComparison Compare(const std::string& name, const std::vector<Event>& a,
                          const std::vector<Event>& b) {
  ChannelComparison c;
  c.channel = name;
  c.a_events = static_cast<std::int64_t>(a.size());
  c.b_events = static_cast<std::int64_t>(b.size());
  const std::size_t n = std::min(a.size(), b.size());
  std::size_t i = 0;
  for (; i < n; ++i) {
    const Event& x = a[i];
    const Event& y = b[i];
    if (x.t_us != y.t_us) {
      c.first_difference =
          "event " + std::to_string(i) + " at " + Seconds(x.t_us) + " against " + Seconds(y.t_us);
      break;
    }
    if (x.data != y.data) {
      std::size_t k = 0;
      while (k < x.data.size() && k < y.data.size() && x.data[k] == y.data[k]) ++k;
      c.first_difference = "event " + std::to_string(i) + " at " + Seconds(x.t_us) + ": byte " +
                           std::to_string(k) + " of " + std::to_string(x.data.size()) + " / " +
                           std::to_string(y.data.size()) + " differs";
      break;
    }
  }
  c.equal = static_cast<std::int64_t>(i);
  if (c.first_difference.empty() && a.size() != b.size()) {
    const bool a_longer = a.size() > b.size();
    c.first_difference = "only the " + std::string(a_longer ? "first" : "second") +
                         " log has events from " + std::to_string(n) + " (at " +
                         Seconds((a_longer ? a : b)[n].t_us) + ")";
  }
  return c;
}

}  // namespace

core::StatusOr<std::vector<ChannelComparison>> CompareLogs(
    const std::string& a_path, const std::string& b_path,
    const std::vector<std::string>& channels) {
  auto a = ReadLog(a_path);
  if (!a.ok()) return a.status();
  auto b = ReadLog(b_path);
  if (!b.ok()) return b.status();
  std::vector<std::string> names = channels;
  if (names.empty()) {
    std::set<std::string> all;
    for (const auto& [name, events] : *a) all.insert(name);
    for (const auto& [name, events] : *b) all.insert(name);
    names.assign(all.begin(), all.end());
  }
  static const std::vector<Event> kNone;
  std::vector<ChannelComparison> out;
  for (const std::string& name : names) {
    const auto x = a->find(name);
    const auto y = b->find(name);
    out.push_back(
        Compare(name, x == a->end() ? kNone : x->second, y == b->end() ? kNone : y->second));
  }
  return out;
}

std::string FormatComparison(const std::vector<ChannelComparison>& rows) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof(line), "%-26s %8s %8s  %s\n", "channel", "first", "second",
                "comparison");
  out += line;
  for (const ChannelComparison& c : rows) {
    std::snprintf(line, sizeof(line), "%-26s %8lld %8lld  %s\n", c.channel.c_str(),
                  static_cast<long long>(c.a_events), static_cast<long long>(c.b_events),
                  c.same() ? "equal" : ("differs: " + c.first_difference).c_str());
    out += line;
  }
  return out;
}

}  // namespace autopilot::telemetry
