#include "autopilot/telemetry/replay_source.hpp"

#include <lcm/lcm-cpp.hpp>

namespace autopilot::telemetry {

class ReplaySource::Impl {
 public:
  explicit Impl(const std::string& path) : log(path, "r") {}
  lcm::LogFile log;
  const lcm::LogEvent* pending = nullptr;  // read but not yet due
};

std::optional<autopilot::run_info_t> ReadRunInfo(const std::string& path) {
  lcm::LogFile log(path, "r");
  if (!log.good()) return std::nullopt;
  // RUN_INFO is published at start-up, among the log's first events.
  for (int i = 0; i < 1000; ++i) {
    const lcm::LogEvent* e = log.readNextEvent();
    if (e == nullptr) break;
    if (e->channel != "RUN_INFO") continue;
    autopilot::run_info_t info;
    if (info.decode(e->data, 0, e->datalen) < 0) return std::nullopt;
    return info;
  }
  return std::nullopt;
}

ReplaySource::ReplaySource(std::unique_ptr<Impl> impl, core::ChannelRegistry* registry)
    : impl_(std::move(impl)), registry_(registry) {}

ReplaySource::~ReplaySource() = default;

core::StatusOr<std::unique_ptr<ReplaySource>> ReplaySource::Open(const std::string& path,
                                                                 core::ChannelRegistry* registry) {
  auto impl = std::make_unique<Impl>(path);
  if (!impl->log.good()) return core::NotFoundError("cannot open LCM log " + path);
  return std::unique_ptr<ReplaySource>(new ReplaySource(std::move(impl), registry));
}

void ReplaySource::AddInput(const std::string& channel, ReplayDecoder decoder) {
  inputs_[channel].decoder = std::move(decoder);
}

void ReplaySource::Advance(core::TimeUs now_us) {
  if (start_us_ < 0) start_us_ = now_us;
  while (!at_end_) {
    if (impl_->pending == nullptr) {
      // NULL at the end of the log, and at a truncated or corrupt tail (the reader resyncs on
      // the event magic; what it cannot frame is lost, never a crash).
      impl_->pending = impl_->log.readNextEvent();
      if (impl_->pending == nullptr) {
        at_end_ = true;
        return;
      }
      if (first_log_us_ < 0) first_log_us_ = impl_->pending->timestamp;
    }
    const lcm::LogEvent& e = *impl_->pending;
    const core::TimeUs due = start_us_ + (e.timestamp - first_log_us_);
    if (due > now_us) return;
    last_log_us_ = e.timestamp;
    last_due_us_ = due;
    ReplayChannelSummary& s = summary_[e.channel];
    ++s.events;
    s.bytes += e.datalen;
    const auto* data = static_cast<const std::uint8_t*>(e.data);
    if (const auto in = inputs_.find(e.channel); in != inputs_.end()) {
      s.decoded = true;
      in->second.queue.push_back({due, std::vector<std::uint8_t>(data, data + e.datalen)});
      ++queued_;
    } else {
      s.recomputed = registry_->Find(e.channel) != nullptr;
      if (!s.recomputed) {
        core::TapRecord record;
        record.publish_time_us = due;
        record.raw_channel = e.channel;
        record.raw = std::make_shared<const std::vector<std::uint8_t>>(data, data + e.datalen);
        registry_->tap().Push(std::move(record));
      }
    }
    impl_->pending = nullptr;
  }
}

void ReplaySource::Deliver(const std::vector<std::string>& channels, core::TimeUs now_us) {
  for (const std::string& channel : channels) {
    const auto in = inputs_.find(channel);
    if (in == inputs_.end()) continue;
    std::deque<Queued>& queue = in->second.queue;
    while (!queue.empty() && queue.front().due_us <= now_us) {
      const Queued& q = queue.front();
      if (!in->second.decoder(q.data.data(), static_cast<int>(q.data.size())))
        ++summary_[channel].undecodable;
      queue.pop_front();
      --queued_;
    }
  }
}

bool ReplaySource::finished(core::TimeUs now_us) const {
  return at_end_ && queued_ == 0 && now_us > last_due_us_;
}

}  // namespace autopilot::telemetry
