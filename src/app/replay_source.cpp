#include "replay_source.hpp"

#include <lcm/lcm-cpp.hpp>
#include <vector>

namespace autopilot::app {

class ReplaySource::Impl {
 public:
  explicit Impl(const std::string& path) : log(path, "r") {}
  lcm::LogFile log;
  const lcm::LogEvent* pending = nullptr;  // read but not yet due
};

ReplaySource::ReplaySource(std::unique_ptr<Impl> impl, core::ChannelRegistry* registry)
    : impl_(std::move(impl)), registry_(registry) {}

ReplaySource::~ReplaySource() = default;

core::StatusOr<std::unique_ptr<ReplaySource>> ReplaySource::Open(const std::string& path,
                                                                 core::ChannelRegistry* registry) {
  auto impl = std::make_unique<Impl>(path);
  if (!impl->log.good()) return core::NotFoundError("cannot open LCM log " + path);
  return std::unique_ptr<ReplaySource>(new ReplaySource(std::move(impl), registry));
}

void ReplaySource::AddDecoder(const std::string& channel, ReplayDecoder decoder) {
  decoders_[channel] = std::move(decoder);
}

void ReplaySource::Step(core::TaskContext& ctx) {
  if (finished_) return;
  if (start_us_ < 0) start_us_ = ctx.now_us;
  while (true) {
    if (impl_->pending == nullptr) {
      // NULL at the end of the log, and at a truncated or corrupt tail (the reader resyncs on
      // the event magic; what it cannot frame is lost, never a crash).
      impl_->pending = impl_->log.readNextEvent();
      if (impl_->pending == nullptr) {
        finished_ = true;
        return;
      }
      if (first_log_us_ < 0) first_log_us_ = impl_->pending->timestamp;
    }
    const lcm::LogEvent& e = *impl_->pending;
    const core::TimeUs due = start_us_ + (e.timestamp - first_log_us_);
    if (due > ctx.now_us) return;
    last_log_us_ = e.timestamp;
    ReplayChannelSummary& s = summary_[e.channel];
    ++s.events;
    s.bytes += e.datalen;
    if (const auto d = decoders_.find(e.channel); d != decoders_.end()) {
      s.decoded = true;
      if (!d->second(e.data, e.datalen)) ++s.undecodable;
      impl_->pending = nullptr;
      continue;
    }
    s.recomputed = registry_->Find(e.channel) != nullptr;
    if (!s.recomputed) {
      const auto* data = static_cast<const std::uint8_t*>(e.data);
      core::TapRecord record;
      record.publish_time_us = due;
      record.raw_channel = e.channel;
      record.raw = std::make_shared<const std::vector<std::uint8_t>>(data, data + e.datalen);
      registry_->tap().Push(std::move(record));
    }
    impl_->pending = nullptr;
  }
}

}  // namespace autopilot::app
