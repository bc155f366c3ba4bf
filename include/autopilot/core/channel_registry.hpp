#pragma once
// The one registry of every channel in the process: name, payload type, nominal rate, logged or
// not. Tasks look their channels up here at wiring time; telemetry reports every row's traffic
// and encodes the logged ones; staleness checks use the nominal rates.
// Thread-safety: Add* and Find* at start-up (one thread); the channels themselves are
// thread-safe, and channels() may be iterated from any thread once wiring is done.

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "autopilot/core/channel.hpp"

namespace autopilot::core {

class ChannelRegistry {
 public:
  static constexpr std::size_t kDefaultTapCapacity = 8192;

  explicit ChannelRegistry(const Clock& clock, std::size_t tap_capacity = kDefaultTapCapacity)
      : clock_(clock), tap_(tap_capacity) {}

  // A duplicate name, a logged channel without an encoder, or a spec whose type names another
  // LCM type than T is a wiring bug and aborts.
  template <class T>
  LatestChannel<T>& AddLatest(ChannelSpec spec, Encoder<T> encoder = {}) {
    CheckNew(spec, static_cast<bool>(encoder), LcmTypeName<T>());
    auto channel = std::make_unique<LatestChannel<T>>(std::move(spec), ChannelKind::kLatest, clock_,
                                                      &tap_, std::move(encoder));
    auto& ref = *channel;
    channels_.push_back(std::move(channel));
    return ref;
  }

  template <class T>
  FifoChannel<T>& AddFifo(ChannelSpec spec, std::size_t capacity, Encoder<T> encoder = {}) {
    CheckNew(spec, static_cast<bool>(encoder), LcmTypeName<T>());
    auto channel = std::make_unique<FifoChannel<T>>(std::move(spec), clock_, &tap_,
                                                    std::move(encoder), capacity);
    auto& ref = *channel;
    channels_.push_back(std::move(channel));
    return ref;
  }

  // nullptr when absent.
  ChannelBase* Find(std::string_view name) const;
  // The typed channel, or nullptr when absent or of another type or kind.
  template <class T>
  LatestChannel<T>* FindLatest(std::string_view name) const {
    return dynamic_cast<LatestChannel<T>*>(Find(name));
  }
  template <class T>
  FifoChannel<T>* FindFifo(std::string_view name) const {
    return dynamic_cast<FifoChannel<T>*>(Find(name));
  }

  const std::vector<std::unique_ptr<ChannelBase>>& channels() const { return channels_; }
  LogTap& tap() { return tap_; }
  const Clock& clock() const { return clock_; }

 private:
  // The lcm-gen type name of T ("drive_command_t"), or null for a plain C++ payload.
  template <class T>
  static const char* LcmTypeName() {
    if constexpr (requires { T::getTypeName(); }) {
      return T::getTypeName();
    } else {
      return nullptr;
    }
  }
  void CheckNew(const ChannelSpec& spec, bool has_encoder, const char* lcm_type) const;

  const Clock& clock_;
  LogTap tap_;
  std::vector<std::unique_ptr<ChannelBase>> channels_;
};

}  // namespace autopilot::core
