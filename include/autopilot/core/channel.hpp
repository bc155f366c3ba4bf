#pragma once
// Typed in-process channels of immutable messages between the tasks of one process.
//
// A publisher hands a payload and its sample time; the channel stamps the header (publish time
// from the process clock, per-channel sequence number) and shares the message as a
// shared_ptr<const Message<T>>: readers never copy the payload and never see it change.
// Two kinds: LatestChannel keeps only the newest message; FifoChannel keeps a bounded queue for
// one consumer and, when full, drops the oldest message and counts the drop.
// Thread-safety: Publish, Latest, Pop and the counters may be called from any thread (locks are
// priority-inheriting). Listeners are added before the runner starts; on the virtual clock a
// trigger channel may be published only from the runner's thread (the runner checks).

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/core/pi_mutex.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::core {

struct Header {
  TimeUs sample_time_us = 0;   // when the data was measured
  TimeUs publish_time_us = 0;  // when it entered the channel
  std::int64_t seq = 0;        // 0, 1, 2, ... per channel
  bool valid = false;          // false: the payload must not be used
};

template <class T>
struct Message {
  Header header;
  T payload;
};

template <class T>
using MessagePtr = std::shared_ptr<const Message<T>>;

// A payload that carries its own copy of the header (the LCM types of src/msgs do): the channel
// fills it at publish, so in-process readers and the log see the same header.
template <class T>
concept HasHeaderField = requires(T t) {
  t.header.sample_time_us;
  t.header.publish_time_us;
  t.header.seq;
  t.header.valid;
};

enum class ChannelKind { kLatest, kFifo };
const char* ChannelKindName(ChannelKind kind);

// One row of the channel registry.
struct ChannelSpec {
  std::string name;              // UPPER_SNAKE, unique in the process
  std::string type;              // payload type name, e.g. "autopilot.drive_command_t"
  double nominal_rate_hz = 0.0;  // expected publish rate; 0 = event-driven (no staleness check)
  bool logged = false;           // encoded to LCM and the log by telemetry
};

struct ChannelCounters {
  std::int64_t published = 0;
  std::int64_t dropped = 0;          // FIFO only
  TimeUs last_publish_time_us = -1;  // -1 = never published
  bool last_valid = false;           // the newest message's header.valid
};

// Called after each publish; the runner uses it to wake trigger-driven tasks.
class ChannelListener {
 public:
  virtual ~ChannelListener() = default;
  virtual void OnPublish() = 0;
};

// A type-erased record of one publish to a logged channel, for telemetry to encode; or an
// already encoded event (replay forwards logged bytes) when `channel` is null.
struct TapRecord {
  const class ChannelBase* channel = nullptr;
  TimeUs publish_time_us = 0;
  std::shared_ptr<const void> message;  // a Message<T> of the channel's type
  std::string raw_channel;              // channel == nullptr: the event's channel name
  std::shared_ptr<const std::vector<std::uint8_t>> raw;  // channel == nullptr: its bytes
};

// The bounded queue every logged channel copies its messages into, in publish order.
// Thread-safety: any thread.
class LogTap {
 public:
  explicit LogTap(std::size_t capacity) : capacity_(capacity) {}
  void Push(TapRecord record);
  // Moves every queued record to `out` (appended); returns how many. Holds the lock O(1).
  std::size_t DrainTo(std::vector<TapRecord>* out);
  std::int64_t dropped() const;

 private:
  const std::size_t capacity_;
  mutable PiMutex mutex_;
  std::deque<TapRecord> queue_;
  std::int64_t dropped_ = 0;
};

class ChannelBase {
 public:
  ChannelBase(ChannelSpec spec, ChannelKind kind, const Clock& clock, LogTap* tap)
      : spec_(std::move(spec)), kind_(kind), clock_(clock), tap_(spec_.logged ? tap : nullptr) {}
  virtual ~ChannelBase() = default;
  ChannelBase(const ChannelBase&) = delete;
  ChannelBase& operator=(const ChannelBase&) = delete;

  const ChannelSpec& spec() const { return spec_; }
  const std::string& name() const { return spec_.name; }
  ChannelKind kind() const { return kind_; }
  ChannelCounters counters() const;
  void AddListener(ChannelListener* listener) { listeners_.push_back(listener); }

  // Serializes one message of this channel (a TapRecord's payload). Only logged channels have
  // an encoder; returns false otherwise.
  virtual bool Encode(const void* message, std::vector<std::uint8_t>* out) const = 0;

 protected:
  // Stamps a header and counts the publish. Called under the channel's own lock, so that the
  // order of sequence numbers is the order in which messages are stored.
  Header Stamp(TimeUs sample_time_us, bool valid);
  void AfterPublish(std::shared_ptr<const void> message, TimeUs publish_time_us, bool dropped_one);

 private:
  const ChannelSpec spec_;
  const ChannelKind kind_;
  const Clock& clock_;
  LogTap* const tap_;
  std::vector<ChannelListener*> listeners_;
  mutable PiMutex counters_mutex_;
  ChannelCounters counters_;
};

// Serializes a message for the log; given at registration for logged channels.
template <class T>
using Encoder = std::function<void(const Message<T>&, std::vector<std::uint8_t>*)>;

template <class T>
class TypedChannel : public ChannelBase {
 public:
  TypedChannel(ChannelSpec spec, ChannelKind kind, const Clock& clock, LogTap* tap,
               Encoder<T> encoder)
      : ChannelBase(std::move(spec), kind, clock, tap), encoder_(std::move(encoder)) {}

  bool Encode(const void* message, std::vector<std::uint8_t>* out) const override {
    if (!encoder_) return false;
    encoder_(*static_cast<const Message<T>*>(message), out);
    return true;
  }

 protected:
  // The message is allocated before the lock is taken; only the header is written under it.
  std::shared_ptr<Message<T>> Allocate(TimeUs sample_time_us, T payload, bool valid) {
    auto m = std::make_shared<Message<T>>();
    m->header.sample_time_us = sample_time_us;
    m->header.valid = valid;
    m->payload = std::move(payload);
    return m;
  }
  void StampInPlace(Message<T>* m) {
    m->header = Stamp(m->header.sample_time_us, m->header.valid);
    if constexpr (HasHeaderField<T>) {
      m->payload.header.sample_time_us = m->header.sample_time_us;
      m->payload.header.publish_time_us = m->header.publish_time_us;
      m->payload.header.seq = m->header.seq;
      m->payload.header.valid = m->header.valid;
    }
  }

 private:
  const Encoder<T> encoder_;
};

template <class T>
class LatestChannel final : public TypedChannel<T> {
 public:
  using TypedChannel<T>::TypedChannel;

  MessagePtr<T> Publish(TimeUs sample_time_us, T payload, bool valid = true) {
    std::shared_ptr<Message<T>> m = this->Allocate(sample_time_us, std::move(payload), valid);
    MessagePtr<T> message;
    {
      std::lock_guard lock(mutex_);
      this->StampInPlace(m.get());
      message = std::move(m);
      latest_ = message;
    }
    this->AfterPublish(message, message->header.publish_time_us, false);
    return message;
  }

  // The newest message, or nullptr before the first publish.
  MessagePtr<T> Latest() const {
    std::lock_guard lock(mutex_);
    return latest_;
  }

 private:
  mutable PiMutex mutex_;
  MessagePtr<T> latest_;
};

template <class T>
class FifoChannel final : public TypedChannel<T> {
 public:
  FifoChannel(ChannelSpec spec, const Clock& clock, LogTap* tap, Encoder<T> encoder,
              std::size_t capacity)
      : TypedChannel<T>(std::move(spec), ChannelKind::kFifo, clock, tap, std::move(encoder)),
        capacity_(capacity < 1 ? 1 : capacity) {}

  // Queues the message; when the queue is full the oldest one is dropped and counted.
  MessagePtr<T> Publish(TimeUs sample_time_us, T payload, bool valid = true) {
    std::shared_ptr<Message<T>> m = this->Allocate(sample_time_us, std::move(payload), valid);
    MessagePtr<T> message;
    bool dropped = false;
    {
      std::lock_guard lock(mutex_);
      this->StampInPlace(m.get());
      message = std::move(m);
      if (queue_.size() >= capacity_) {
        queue_.pop_front();
        dropped = true;
      }
      queue_.push_back(message);
    }
    this->AfterPublish(message, message->header.publish_time_us, dropped);
    return message;
  }

  // The oldest queued message, or nullptr when empty.
  MessagePtr<T> Pop() {
    std::lock_guard lock(mutex_);
    if (queue_.empty()) return nullptr;
    MessagePtr<T> front = std::move(queue_.front());
    queue_.pop_front();
    return front;
  }

  std::size_t size() const {
    std::lock_guard lock(mutex_);
    return queue_.size();
  }
  std::size_t capacity() const { return capacity_; }

 private:
  const std::size_t capacity_;
  mutable PiMutex mutex_;
  std::deque<MessagePtr<T>> queue_;
};

}  // namespace autopilot::core
