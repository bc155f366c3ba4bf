#include "autopilot/telemetry/telemetry_task.hpp"

#include <algorithm>

#include "autopilot/telemetry/lcm_encoder.hpp"

namespace autopilot::telemetry {

core::Status TelemetryOptions::Validate() const {
  if (!(stats_period_s >= 0.1 && stats_period_s <= 60.0)) {
    return core::InvalidArgumentError("stats_period_s must be in [0.1, 60]");
  }
  return core::Status::Ok();
}

std::vector<autopilot::channel_stats_t> ChannelRateMeter::Measure(
    const core::ChannelRegistry& registry, core::TimeUs now_us) {
  const auto& channels = registry.channels();
  last_published_.resize(channels.size(), 0);
  const double window_s = last_time_us_ >= 0 ? core::ToSeconds(now_us - last_time_us_) : 0.0;
  std::vector<autopilot::channel_stats_t> out;
  out.reserve(channels.size());
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const core::ChannelBase& c = *channels[i];
    const core::ChannelCounters counters = c.counters();
    autopilot::channel_stats_t s{};
    s.name = c.name();
    s.type = c.spec().type;
    s.kind = core::ChannelKindName(c.kind());
    s.logged = c.spec().logged;
    s.nominal_rate_hz = c.spec().nominal_rate_hz;
    s.rate_hz = window_s > 0
                    ? static_cast<double>(counters.published - last_published_[i]) / window_s
                    : 0.0;
    s.age_us = counters.last_publish_time_us >= 0 ? now_us - counters.last_publish_time_us : -1;
    s.published = counters.published;
    s.dropped = counters.dropped;
    last_published_[i] = counters.published;
    out.push_back(std::move(s));
  }
  last_time_us_ = now_us;
  return out;
}

autopilot::task_stats_t ToLcm(const core::TaskSpec& spec, const core::TaskStatsSnapshot& stats) {
  autopilot::task_stats_t t{};
  t.name = spec.name;
  t.trigger = spec.periodic() ? "periodic" : spec.trigger_channel;
  t.period_us = spec.period_us;
  t.budget_us = spec.budget_us;
  t.priority = spec.priority;
  t.cpu = spec.cpu;
  t.activations = stats.activations;
  t.overruns = stats.overruns;
  t.missed_deadlines = stats.missed_deadlines;
  t.exec_p50_us = stats.exec_us.p50;
  t.exec_p99_us = stats.exec_us.p99;
  t.exec_max_us = stats.exec_us.max;
  t.late_p50_us = stats.lateness_us.p50;
  t.late_p99_us = stats.lateness_us.p99;
  t.late_max_us = stats.lateness_us.max;
  return t;
}

TelemetryTask::TelemetryTask(const TelemetryOptions& options, core::ChannelRegistry* registry,
                             const core::Runner* runner, LcmSink* sink)
    : options_(options),
      registry_(registry),
      runner_(runner),
      sink_(sink),
      stats_channel_(registry->AddLatest<autopilot::runtime_stats_t>(
          core::ChannelSpec{kRuntimeStatsChannel, "autopilot.runtime_stats_t",
                            1.0 / options.stats_period_s, true},
          LcmEncoder<autopilot::runtime_stats_t>())) {}

void TelemetryTask::PublishStats(core::TimeUs now_us) {
  autopilot::runtime_stats_t s{};
  const core::TimeUs start = runner_->start_time_us();
  s.uptime_us = start >= 0 ? now_us - start : 0;
  s.log_tap_dropped = registry_->tap().dropped();
  const auto& specs = runner_->specs();
  for (std::size_t i = 0; i < specs.size(); ++i)
    s.tasks.push_back(ToLcm(specs[i], runner_->Stats(i)));
  s.num_tasks = static_cast<int32_t>(s.tasks.size());
  s.channels = rates_.Measure(*registry_, now_us);
  s.num_channels = static_cast<int32_t>(s.channels.size());
  stats_channel_.Publish(now_us, std::move(s));
}

void TelemetryTask::DrainTap(core::TimeUs now_us) {
  records_.clear();
  registry_->tap().DrainTo(&records_);
  // Publishers on several threads can reach the tap out of order; the log is in time order.
  std::stable_sort(records_.begin(), records_.end(),
                   [](const core::TapRecord& a, const core::TapRecord& b) {
                     return a.publish_time_us < b.publish_time_us;
                   });
  for (const core::TapRecord& r : records_) {
    // A record published just before the previous drain but queued just after it can be older
    // than what is already written: the log's event times stay monotonic (the message's own
    // header keeps the exact publish time).
    const core::TimeUs t = std::max(r.publish_time_us, last_written_us_);
    last_written_us_ = t;
    if (r.channel == nullptr) {
      ++encoded_;
      if (sink_ != nullptr) sink_->Publish(r.raw_channel, t, *r.raw);
      continue;
    }
    if (!r.channel->Encode(r.message.get(), &buffer_)) continue;
    ++encoded_;
    if (sink_ != nullptr) sink_->Publish(r.channel->name(), t, buffer_);
  }
  records_.clear();
  if (sink_ != nullptr) sink_->MaybeFlush(now_us);
}

void TelemetryTask::Step(core::TaskContext& ctx) {
  if (next_stats_us_ < 0) {
    next_stats_us_ = ctx.now_us + core::FromSeconds(options_.stats_period_s);
    rates_.Start(ctx.now_us);
  }
  if (ctx.now_us >= next_stats_us_) {
    PublishStats(ctx.now_us);
    // Stay on the grid of stats periods whatever the telemetry task's own jitter.
    while (next_stats_us_ <= ctx.now_us)
      next_stats_us_ += core::FromSeconds(options_.stats_period_s);
  }
  DrainTap(ctx.now_us);
}

void TelemetryTask::Flush(core::TimeUs now_us) {
  PublishStats(now_us);
  DrainTap(now_us);
}

}  // namespace autopilot::telemetry
