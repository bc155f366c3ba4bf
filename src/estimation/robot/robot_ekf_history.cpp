// RobotEkf::Impl's core: construction, prediction in bounded steps, one correction through MRPT,
// applying one event, and the history of inputs with its out-of-order insertion and replay.

#include <algorithm>
#include <cmath>
#include <exception>
#include <utility>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation {

using namespace ekf_internal;

RobotEkf::Impl::Impl(const Options& o)
    : options(o), enu(o.origin_lat_deg, o.origin_lon_deg, o.origin_alt_m) {
  for (int d = 1; d <= 3; ++d) gate[Z(d)] = ChiSquareQuantile(o.gate_probability, d);
  for (int i = 0; i < kEkfSourceCount; ++i) health[Z(i)].source = static_cast<EkfSource>(i);
}

FilterState RobotEkf::Impl::InitialState(int64_t t_us) const {
  FilterState s;
  s.t_us = t_us;
  Vector8 d;
  d << options.uninitialised_position_stddev_m, options.uninitialised_position_stddev_m,
      options.uninitialised_heading_stddev_rad, options.initial_speed_stddev_mps,
      options.gyro_stddev_radps, options.initial_gyro_bias_stddev_radps, options.gnss_bias_stddev_m,
      options.gnss_bias_stddev_m;
  s.p = d.cwiseAbs2().asDiagonal();
  return s;
}

// ---------------------------------------------------------------------------------------------
// Prediction.

bool RobotEkf::Impl::Run(FilterState& s, const std::function<void()>& step) {
  try {
    filter.Load(s.x, s.p);
    step();
    Vector8 x;
    Matrix8 p;
    filter.Store(x, p);
    if (!x.allFinite() || !p.allFinite()) {
      ++internal_errors;
      return false;
    }
    s.x = x;
    s.p = p;
    return true;
  } catch (const std::exception&) {
    ++internal_errors;
    return false;
  }
}

void RobotEkf::Impl::PredictTo(FilterState& s, int64_t t_us) {
  // A long gap (no input for minutes, or a query far ahead) is bridged in at most
  // kMaxPredictSteps steps, so that the cost stays bounded.
  constexpr int64_t kMaxPredictSteps = 1000;
  const int64_t max_step_us =
      std::max<int64_t>({1, static_cast<int64_t>(std::llround(options.max_predict_step_s * 1e6)),
                         (t_us - s.t_us) / kMaxPredictSteps});
  const int64_t imu_timeout_us = static_cast<int64_t>(std::llround(options.imu_timeout_s * 1e6));
  while (s.t_us < t_us) {
    const int64_t step_us = std::min(max_step_us, t_us - s.t_us);
    const double dt = ToSeconds(step_us);
    Matrix6 q = Matrix6::Zero();
    const double pw = options.position_walk_m_per_sqrt_s;
    q(kX, kX) = q(kY, kY) = pw * pw * dt;
    q(kV, kV) = options.accel_noise_mps2 * options.accel_noise_mps2 * dt;
    q(kB, kB) =
        options.gyro_bias_walk_radps_per_sqrt_s * options.gyro_bias_walk_radps_per_sqrt_s * dt;
    // Gyro white noise as a density: yaw variance grows as sigma^2 * T_imu * dt.
    const double gyro_var =
        options.gyro_stddev_radps * options.gyro_stddev_radps * options.imu_period_s / dt;
    const double gyro = s.gyro_radps;
    // Without a recent gyro sample the yaw rate is a state of its own (constant turn rate).
    const bool with_gyro = s.has_gyro && s.t_us - s.gyro_t_us <= imu_timeout_us;
    if (!with_gyro) {
      q(kR, kR) = options.yaw_accel_noise_radps2 * options.yaw_accel_noise_radps2 * dt;
    }
    Run(s, [&] { filter.Predict(dt, with_gyro, gyro, q, gyro_var); });
    DecayBias(s, dt);
    s.t_us += step_us;
  }
}

// ---------------------------------------------------------------------------------------------
// Updates.

Outcome RobotEkf::Impl::Correct(FilterState& s, Update& u, EkfSource source) {
  EkfSourceHealth& h = health[static_cast<size_t>(Index(source))];
  Run(s, [&] { filter.Correct(u); });
  h.last_nis = u.nis;
  h.last_nis_ratio = u.gate > 0.0 ? u.nis / u.gate : 0.0;
  return u.gated ? Outcome::kGated : Outcome::kAccepted;
}

// Applies one event to `s` (which ends at the event's time).
void RobotEkf::Impl::Apply(FilterState& s, Event& ev) {
  PredictTo(s, ev.t_us);
  ev.results = {};
  if (const auto* imu = std::get_if<ImuSample>(&ev.payload)) {
    s.gyro_radps = imu->gyro_z_radps;
    s.has_gyro = true;
    s.gyro_t_us = imu->t_us;
    ev.results[0] = {EkfSource::kImu, Outcome::kAccepted};
    if (imu->has_mag) ev.results[1] = {EkfSource::kMagnetometer, ApplyMag(s, *imu)};
  } else if (const auto* g = std::get_if<GnssSample>(&ev.payload)) {
    ApplyGnss(s, *g, ev.results);
  } else if (const auto* rel = std::get_if<RelativeInput>(&ev.payload)) {
    ev.results[0] = {rel->source, ApplyRelative(s, *rel)};
  } else if (const auto* mp = std::get_if<MapPoseSample>(&ev.payload)) {
    ev.results[0] = {EkfSource::kMapMatch, ApplyMapPose(s, *mp)};
  } else if (const auto* pp = std::get_if<PosePriorSample>(&ev.payload)) {
    ev.results[0] = {EkfSource::kPosePrior, ApplyPosePrior(s, *pp)};
  } else if (const auto* sp = std::get_if<SpeedSample>(&ev.payload)) {
    Update u;
    u.model = Model::kSpeed;
    u.dim = 1;
    u.z(0) = sp->speed_mps;
    u.r.setIdentity();
    u.r(0, 0) = sp->variance_m2ps2;
    u.gate = gate[1];
    ev.results[0] = {EkfSource::kSpeed, Correct(s, u, EkfSource::kSpeed)};
  }
}

// ---------------------------------------------------------------------------------------------
// The history: late inputs are inserted at their time and what follows is re-applied.

// Re-applies events from index i to the end.
void RobotEkf::Impl::Replay(size_t i) {
  FilterState s = i == 0 ? base : events[i - 1].post;
  for (size_t k = i; k < events.size(); ++k) {
    Event& ev = events[k];
    Tally(ev, -1);  // A new event has no results yet: no-op.
    Apply(s, ev);
    Tally(ev, +1);
    ev.post = s;
    if (k != i) ++repropagations;
  }
}

void RobotEkf::Impl::Prune() {
  const int64_t horizon_us = static_cast<int64_t>(std::llround(options.max_delay_s * 1e6));
  while (!events.empty() && (events.front().t_us < now_us - horizon_us ||
                             events.size() > static_cast<size_t>(options.max_history_inputs))) {
    base = events.front().post;
    events.pop_front();
  }
}

// Arrival of any input: the clock checks, the history and the re-propagation.
bool RobotEkf::Impl::Add(int64_t t_us, Payload payload, EkfSource source, bool is_imu) {
  EkfSourceHealth& h = health[static_cast<size_t>(Index(source))];
  ++h.counters.received;
  if (!started) {
    started = true;
    base = InitialState(t_us);
    now_us = t_us;
  }
  if (is_imu && !have_imu) {
    have_imu = true;
    now_us = std::max(now_us, t_us);
  }
  const bool reference = have_imu || have_clock;
  const int64_t horizon_us = static_cast<int64_t>(std::llround(options.max_delay_s * 1e6));
  const int64_t future_us = static_cast<int64_t>(std::llround(options.max_future_s * 1e6));
  // The shell's clock (AdvanceTo) and the IMU are the reference; another source ahead of
  // them by more than max_future_s has a wrong clock.
  if (!is_imu && reference && t_us > now_us + future_us) {
    ++h.counters.rejected_clock;
    return false;
  }
  if (!is_imu || have_clock) {
    const double lag_s = ToSeconds(now_us - t_us);
    h.lag_mean_s += options.lag_filter_gain * (lag_s - h.lag_mean_s);
    h.lagging = h.lag_mean_s > options.lag_warn_s;
  }
  if (t_us < now_us - horizon_us || t_us < base.t_us) {
    ++h.counters.too_old;
    return false;
  }
  if (is_imu || !reference) now_us = std::max(now_us, t_us);

  Event ev;
  ev.t_us = t_us;
  ev.seq = next_seq++;
  ev.payload = std::move(payload);
  // Insert after every event of the same or an earlier time: ties keep arrival order.
  auto it = std::upper_bound(events.begin(), events.end(), t_us,
                             [](int64_t t, const Event& e) { return t < e.t_us; });
  const bool late = it != events.end();
  if (late) ++h.counters.out_of_order;
  const size_t index = static_cast<size_t>(it - events.begin());
  events.insert(it, std::move(ev));
  Replay(index);
  const Event& done = events[index];
  const bool ok = done.results[0].outcome == Outcome::kAccepted ||
                  done.results[0].outcome == Outcome::kJumpReaccepted;
  Prune();
  return ok;
}

EkfEstimate RobotEkf::Impl::ToEstimate(const FilterState& s) const {
  EkfEstimate e;
  e.valid = started;
  e.t_us = s.t_us;
  e.x_m = s.x(kX);
  e.y_m = s.x(kY);
  e.yaw_rad = s.x(kYaw);
  e.speed_mps = s.x(kV);
  e.yaw_rate_radps = s.x(kR);
  e.gyro_bias_radps = s.x(kB);
  e.covariance = s.p.topLeftCorner<6, 6>();
  e.gnss_bias_m = s.x.segment<2>(kGe);
  e.gnss_bias_covariance = s.p.block<2, 2>(kGe, kGe);
  e.position_initialised = s.position_initialised;
  e.heading_initialised = s.heading_initialised;
  return e;
}

}  // namespace autopilot::estimation
