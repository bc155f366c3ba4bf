#include "autopilot/core/channel.hpp"

namespace autopilot::core {

const char* ChannelKindName(ChannelKind kind) {
  return kind == ChannelKind::kLatest ? "latest" : "fifo";
}

void LogTap::Push(TapRecord record) {
  std::lock_guard lock(mutex_);
  if (queue_.size() >= capacity_) {
    queue_.pop_front();
    ++dropped_;
  }
  queue_.push_back(std::move(record));
}

std::size_t LogTap::DrainTo(std::vector<TapRecord>* out) {
  std::deque<TapRecord> taken;
  {
    std::lock_guard lock(mutex_);
    taken.swap(queue_);
  }
  for (auto& r : taken) out->push_back(std::move(r));
  return taken.size();
}

std::int64_t LogTap::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

ChannelCounters ChannelBase::counters() const {
  std::lock_guard lock(counters_mutex_);
  return counters_;
}

Header ChannelBase::Stamp(TimeUs sample_time_us, bool valid) {
  Header h;
  h.sample_time_us = sample_time_us;
  h.valid = valid;
  std::lock_guard lock(counters_mutex_);
  // Sequence and publish time are taken together so that both are monotonic per channel.
  h.publish_time_us = clock_.NowUs();
  h.seq = counters_.published++;
  counters_.last_publish_time_us = h.publish_time_us;
  counters_.last_valid = valid;
  return h;
}

void ChannelBase::AfterPublish(std::shared_ptr<const void> message, TimeUs publish_time_us,
                               bool dropped_one) {
  if (dropped_one) {
    std::lock_guard lock(counters_mutex_);
    ++counters_.dropped;
  }
  if (tap_ != nullptr) {
    TapRecord record;
    record.channel = this;
    record.publish_time_us = publish_time_us;
    record.message = std::move(message);
    tap_->Push(std::move(record));
  }
  for (ChannelListener* listener : listeners_) listener->OnPublish();
}

}  // namespace autopilot::core
