#include "autopilot/telemetry/lcm_sink.hpp"

#include <cstdio>
#include <lcm/lcm-cpp.hpp>

namespace autopilot::telemetry {

core::Status LcmSinkOptions::Validate() const {
  if (!(log_flush_period_s > 0.0 && log_flush_period_s <= 60.0)) {
    return core::InvalidArgumentError("log_flush_period_s must be in (0, 60]");
  }
  return core::Status::Ok();
}

class LcmSink::Impl {
 public:
  std::unique_ptr<lcm::LCM> lcm;
  std::unique_ptr<lcm::LogFile> log;
  std::int64_t next_event = 0;
  core::TimeUs last_flush_us = -1;
  double flush_period_s = 1.0;
};

LcmSink::LcmSink(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

LcmSink::~LcmSink() { Close(); }

core::StatusOr<std::unique_ptr<LcmSink>> LcmSink::Create(const LcmSinkOptions& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->flush_period_s = options.log_flush_period_s;
  if (!options.lcm_url.empty()) {
    impl->lcm = std::make_unique<lcm::LCM>(options.lcm_url);
    if (!impl->lcm->good()) {
      return core::UnavailableError(
          "cannot open LCM provider '" + options.lcm_url +
          "' (for udpm on a host without multicast: ip route add 224.0.0.0/4 dev lo)");
    }
  }
  if (!options.log_path.empty()) {
    impl->log = std::make_unique<lcm::LogFile>(options.log_path, "w");
    if (!impl->log->good())
      return core::UnavailableError("cannot create log file " + options.log_path);
  }
  return std::unique_ptr<LcmSink>(new LcmSink(std::move(impl)));
}

void LcmSink::Publish(const std::string& channel, core::TimeUs time_us,
                      const std::vector<std::uint8_t>& data) {
  const auto size = static_cast<unsigned int>(data.size());
  if (tap_) tap_(channel, time_us, data);
  if (impl_->lcm) {
    if (impl_->lcm->publish(channel, data.data(), size) == 0) {
      ++counters_.published;
    } else {
      ++counters_.publish_errors;
    }
  }
  if (impl_->log) {
    lcm::LogEvent event;
    event.eventnum = impl_->next_event++;
    event.timestamp = time_us;
    event.channel = channel;
    event.datalen = static_cast<int32_t>(size);
    event.data = const_cast<std::uint8_t*>(data.data());  // LCM's API is not const-correct
    if (impl_->log->writeEvent(&event) == 0) {
      ++counters_.logged;
    } else {
      ++counters_.log_errors;
    }
  }
}

void LcmSink::MaybeFlush(core::TimeUs now_us) {
  if (!impl_->log) return;
  if (impl_->last_flush_us >= 0 &&
      core::ToSeconds(now_us - impl_->last_flush_us) < impl_->flush_period_s)
    return;
  std::fflush(impl_->log->getFilePtr());
  impl_->last_flush_us = now_us;
}

void LcmSink::Close() {
  if (impl_ && impl_->log) {
    std::fflush(impl_->log->getFilePtr());
    impl_->log.reset();
  }
}

}  // namespace autopilot::telemetry
