#include "autopilot/estimation/estimation_graph.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/config/channels.hpp"
#include "autopilot/core/pi_mutex.hpp"
#include "autopilot/estimation/lidar_odometry.hpp"
#include "autopilot/estimation/map_matcher.hpp"
#include "autopilot/estimation/motor_speed.hpp"
#include "autopilot/estimation/odom_frame.hpp"
#include "autopilot/estimation/robot_ekf.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/imu_t.hpp"
#include "autopilot/initial_pose_t.hpp"
#include "autopilot/lidar_odometry_t.hpp"
#include "autopilot/map_match_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/perception/camera_frames.hpp"
#include "autopilot/perception/road_edges.hpp"
#include "autopilot/perception/road_segmenter.hpp"
#include "autopilot/perception/visual_odometry.hpp"
#include "autopilot/road_segmentation_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"
#include "graph_messages.hpp"
#include "site_matchers.hpp"

namespace autopilot::estimation {

using namespace autopilot::config;
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// Receiver UTC -> process clock. A fix is stamped with the time it was measured: its UTC minus
// the process clock's UTC offset (the host's clock is NTP-synced on the robot; the simulator's is
// exact). A receiver that lags then shows as late fixes the EKF fuses at their time, or drops past
// its horizon. Without UTC, or with a host clock far off the receiver's (an unsynced host: more
// than `max_offset_us` apart), the arrival time is all there is, and the fix is counted.
class GnssClock {
 public:
  GnssClock(core::TimeUs utc_at_zero_us, core::TimeUs max_offset_us)
      : utc_at_zero_us_(utc_at_zero_us), max_offset_us_(max_offset_us) {}
  core::TimeUs SampleTime(core::TimeUs arrival_us, core::TimeUs utc_us) {
    if (utc_us <= 0 || utc_at_zero_us_ <= 0) return arrival_us;
    const core::TimeUs measured_us = utc_us - utc_at_zero_us_;
    if (std::abs(arrival_us - measured_us) > max_offset_us_) {
      ++unsynced_;
      return arrival_us;
    }
    return measured_us;
  }
  std::int64_t unsynced() const { return unsynced_; }

 private:
  core::TimeUs utc_at_zero_us_;
  core::TimeUs max_offset_us_;
  std::int64_t unsynced_ = 0;
};

}  // namespace

struct EstimationGraph::Impl {
  EstimationConfig config;
  VehicleConfig vehicle;
  // The filter is the EKF task's; the map matchers (other tasks) take this lock to ask it for
  // the pose at their sample's time.
  core::PiMutex ekf_mutex;
  std::unique_ptr<estimation::RobotEkf> ekf;
  estimation::OdomFrame odom;
  GeographicLib::LocalCartesian enu;
  GnssClock gnss_clock{0, 0};

  const core::LatestChannel<autopilot::imu_t>* imu = nullptr;
  const core::LatestChannel<autopilot::gnss_fix_t>* gnss = nullptr;
  const core::LatestChannel<autopilot::scan_t>* scan = nullptr;
  const core::LatestChannel<autopilot::mega_state_t>* mega = nullptr;
  core::LatestChannel<autopilot::lidar_odometry_t>* odometry = nullptr;
  core::LatestChannel<autopilot::pose_estimate_t>* pose = nullptr;
  // Lidar odometry, and its results waiting out the sim's delay fault.
  std::unique_ptr<estimation::LidarOdometry> lidar;
  std::deque<autopilot::lidar_odometry_t> delayed;
  std::int64_t scan_seq = -1;
  std::int64_t match_scan_seq = -1;  // the map matching task's
  std::int64_t imu_seq = -1;
  std::int64_t mega_seq = -1;
  // Zero-velocity updates: the motor has had no duty since this time (-1: it is driving).
  core::TimeUs motor_idle_since_us = -1;
  core::TimeUs last_zero_speed_us = -1;
  // Speed from the motor's duty with its learned gain (estimation.motor_speed_stddev_mps > 0).
  std::optional<estimation::MotorSpeed> motor_speed;
  std::int64_t gnss_seq = -1;
  std::int64_t odometry_seq = -1;
  // Map matching (none without building walls in the site map or with the interval 0).
  std::optional<estimation::MapMatcher> matcher;
  core::LatestChannel<autopilot::map_match_t>* map_match = nullptr;
  core::TimeUs last_match_us = -1;
  std::int64_t map_match_seq = -1;
  // Where the robot is told it stands (the mission's start place, the operator's pose).
  core::LatestChannel<autopilot::initial_pose_t>* initial_pose = nullptr;
  std::int64_t initial_pose_seq = -1;
  // RGB-D visual odometry (camera.visual_odometry with camera frames).
  const core::LatestChannel<perception::DepthFrame>* camera = nullptr;
  std::unique_ptr<perception::RgbdOdometry> vo;
  core::LatestChannel<autopilot::lidar_odometry_t>* vo_out = nullptr;
  std::int64_t camera_seq = -1;
  core::TimeUs vo_previous_us = -1;
  std::int64_t vo_seq = -1;
  void VisualOdometryStep(core::TaskContext& ctx);
  // Segmentation (camera.road_edges, road_obstacles): ENet on the colour frames; the road's
  // edges on the ground against the map's drivable-surface outline (road_matcher), the not-road
  // boundary for the costmap (road_boundary).
  std::unique_ptr<perception::RoadSegmenter> segmenter;
  std::optional<estimation::MapMatcher> road_matcher;
  perception::PinholeCamera camera_model;
  const core::LatestChannel<perception::DepthFrame>* road_camera = nullptr;
  core::LatestChannel<autopilot::map_match_t>* road_match = nullptr;
  core::LatestChannel<perception::RoadBoundary>* road_boundary = nullptr;
  core::LatestChannel<perception::RoadMask>* road_mask = nullptr;  // for the viewers
  core::LatestChannel<autopilot::road_segmentation_t>* road_segmentation = nullptr;
  perception::RoadBoundaryOptions boundary_options;
  std::int64_t road_camera_seq = -1;
  core::TimeUs last_road_us = -1;
  std::int64_t road_match_seq = -1;
  double segmentation_interval_s = 0.5;
  void SegmentationStep(core::TaskContext& ctx);
  // A map match's EKF prior at time t (the pose there), under the lock; nullopt when the filter
  // has no position and heading yet.
  std::optional<estimation::EkfEstimate> PriorAt(core::TimeUs t_us);
  void FuseMapMatch(const core::LatestChannel<autopilot::map_match_t>* channel, std::int64_t* seq);

  void EkfStep(core::TaskContext& ctx);
  void LidarOdometryStep(core::TaskContext& ctx);
  void MapMatchingStep(core::TaskContext& ctx);
  void FuseImu(const autopilot::imu_t& m, core::TimeUs t_us);
  void FuseGnss(const autopilot::gnss_fix_t& m, core::TimeUs t_us);
  void FuseOdometry(const autopilot::lidar_odometry_t& m,
                    estimation::EkfSource source = estimation::EkfSource::kRelativePose);
  void MatchToMap(const estimation::LidarScan& revolution, core::TimeUs now_us);
  void PublishPose(core::TimeUs now_us);
};

void EstimationGraph::Impl::FuseImu(const autopilot::imu_t& m, core::TimeUs t_us) {
  estimation::ImuSample s;
  s.t_us = t_us;
  s.gyro_z_radps = m.gyro_radps[2];
  s.accel_x_mps2 = m.accel_mps2[0];
  s.accel_y_mps2 = m.accel_mps2[1];
  s.accel_z_mps2 = m.accel_mps2[2];
  s.has_mag = config.use_magnetometer;
  double d[3];
  for (int i = 0; i < 3; ++i) d[i] = m.mag_ut[i] - config.mag_hard_iron_ut[i];
  const double* a = config.mag_soft_iron;
  s.mag_x_ut = a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
  s.mag_y_ut = a[3] * d[0] + a[4] * d[1] + a[5] * d[2];
  s.mag_z_ut = a[6] * d[0] + a[7] * d[1] + a[8] * d[2];
  ekf->AddImu(s);
}

void EstimationGraph::Impl::FuseGnss(const autopilot::gnss_fix_t& m, core::TimeUs t_us) {
  estimation::GnssSample s;
  s.t_us = t_us;
  s.lat_deg = m.lat_deg;
  s.lon_deg = m.lon_deg;
  s.alt_m = m.alt_msl_m;  // geoid separation unknown here; it moves ENU up/down, not across
  s.fix_quality = m.has_fix ? m.quality : 0;
  s.satellites = m.sats_used;
  s.hdop = m.hdop < 0 ? 99.0 : m.hdop;
  s.has_rmc = !m.rmc_status.empty();
  s.rmc_valid = m.rmc_status == "A";
  s.rmc_mode = m.rmc_mode.empty() ? '\0' : m.rmc_mode[0];  // '\0': not reported
  s.has_velocity = m.has_velocity && m.course_deg >= 0.0f;
  s.speed_mps = m.speed_mps;
  s.course_rad = m.course_deg * kDegToRad;
  ekf->AddGnss(s);
  if (motor_speed && s.has_velocity && s.fix_quality > 0 && s.rmc_valid)
    motor_speed->OnGroundSpeed(t_us, s.speed_mps);
}

void EstimationGraph::Impl::FuseOdometry(const autopilot::lidar_odometry_t& m,
                                         estimation::EkfSource source) {
  estimation::RelativePoseSample s;
  s.t0_us = m.from_time_us;
  s.t1_us = m.header.sample_time_us;
  s.dx_m = m.dx_m;
  s.dy_m = m.dy_m;
  s.dyaw_rad = m.dyaw_rad;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.covariance(r, c) = m.covariance[3 * r + c];
  }
  ekf->AddRelativePose(s, source);
}

// Triggered by each IMU sample: the newest GNSS epoch and lidar odometry are fused first (at
// their own sample times: the filter re-propagates when they are older than the IMU), then the
// IMU, then the estimate at the IMU's time is published.
void EstimationGraph::Impl::EkfStep(core::TaskContext& ctx) {
  std::lock_guard<core::PiMutex> lock(ekf_mutex);
  if (const auto p = initial_pose->Latest(); p && p->header.seq != initial_pose_seq) {
    initial_pose_seq = p->header.seq;
    if (p->header.valid) {
      const autopilot::initial_pose_t& m = p->payload;
      ekf->AddPosePrior({p->header.sample_time_us, m.x_m, m.y_m, m.position_stddev_m,
                         m.has_yaw != 0, m.yaw_rad, m.yaw_stddev_rad});
    }
  }
  if (const auto g = gnss->Latest(); g && g->header.seq != gnss_seq) {
    gnss_seq = g->header.seq;
    FuseGnss(g->payload, gnss_clock.SampleTime(g->header.sample_time_us, g->payload.utc_time_us));
  }
  if (const auto o = odometry->Latest(); o && o->header.seq != odometry_seq) {
    odometry_seq = o->header.seq;
    if (o->header.valid) {
      FuseOdometry(o->payload);
      if (motor_speed)
        motor_speed->OnOdometry(o->payload.from_time_us, o->payload.header.sample_time_us,
                                o->payload.dx_m, o->payload.covariance[0]);
    }
  }
  if (const auto v = vo_out ? vo_out->Latest() : nullptr; v && v->header.seq != vo_seq) {
    vo_seq = v->header.seq;
    if (v->header.valid) FuseOdometry(v->payload, estimation::EkfSource::kVisualOdometry);
  }
  FuseMapMatch(map_match, &map_match_seq);
  FuseMapMatch(road_match, &road_match_seq);
  // The motor without duty for a while: the car stands (a zero-velocity update at 10 Hz keeps the
  // speed, and with it the position, from drifting at rest when nothing else measures it).
  if (const auto s = mega ? mega->Latest() : nullptr; s && s->header.seq != mega_seq) {
    mega_seq = s->header.seq;
    const core::TimeUs t = s->header.sample_time_us;
    const float duty = s->payload.motor_duty;
    if (motor_speed) {
      if (const auto v = motor_speed->OnDuty(t, duty, s->header.valid))
        ekf->AddSpeed({v->t_us, v->speed_mps, v->variance_m2ps2});
    }
    if (!s->header.valid || std::abs(duty) > 0.005f) {
      motor_idle_since_us = -1;
    } else if (motor_idle_since_us < 0) {
      motor_idle_since_us = t;
    } else if (t - motor_idle_since_us >= core::FromSeconds(config.zero_velocity_after_s) &&
               t - last_zero_speed_us >= core::FromSeconds(0.1)) {
      last_zero_speed_us = t;
      ekf->AddSpeed({t, 0.0, config.zero_velocity_stddev_mps * config.zero_velocity_stddev_mps});
    }
  }
  if (const auto m = imu->Latest(); m && m->header.seq != imu_seq) {
    imu_seq = m->header.seq;
    if (m->header.valid) FuseImu(m->payload, m->header.sample_time_us);
  }
  ekf->AdvanceTo(ctx.now_us);  // silence of every source is measured against the task's clock
  PublishPose(ctx.now_us);
}

// Wall and road-edge matches are both map-relative poses: one source, one jump rule.
void EstimationGraph::Impl::FuseMapMatch(const core::LatestChannel<autopilot::map_match_t>* channel,
                                         std::int64_t* seq) {
  const auto mm = channel ? channel->Latest() : nullptr;
  if (!mm || mm->header.seq == *seq) return;
  *seq = mm->header.seq;
  if (!mm->header.valid) return;
  estimation::MapPoseSample s;
  s.t_us = mm->header.sample_time_us;
  s.x_m = mm->payload.x_m;
  s.y_m = mm->payload.y_m;
  s.yaw_rad = mm->payload.yaw_rad;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.covariance(r, c) = mm->payload.covariance[3 * r + c];
  }
  ekf->AddMapPose(s);
}

std::optional<estimation::EkfEstimate> EstimationGraph::Impl::PriorAt(core::TimeUs t_us) {
  std::lock_guard<core::PiMutex> lock(ekf_mutex);
  const estimation::EkfEstimate e = ekf->Estimate(t_us);
  if (!e.valid || !e.position_initialised || !e.heading_initialised) return std::nullopt;
  return e;
}

void EstimationGraph::Impl::PublishPose(core::TimeUs now_us) {
  const estimation::EkfEstimate e = ekf->Latest();
  const estimation::EkfHealth h = ekf->Health();
  autopilot::pose_estimate_t out{};
  out.x_m = e.x_m;
  out.y_m = e.y_m;
  out.yaw_rad = e.yaw_rad;
  double lat = 0, lon = 0, alt = 0;
  enu.Reverse(e.x_m, e.y_m, 0.0, lat, lon, alt);
  out.lat_deg = lat;
  out.lon_deg = lon;
  out.speed_mps = static_cast<float>(e.speed_mps);
  out.yaw_rate_radps = static_cast<float>(e.yaw_rate_radps);
  out.gyro_bias_radps = static_cast<float>(e.gyro_bias_radps);
  if (e.valid) odom.Update(e.t_us, e.speed_mps, e.yaw_rate_radps);
  out.odom_x_m = odom.pose().x_m;
  out.odom_y_m = odom.pose().y_m;
  out.odom_yaw_rad = odom.pose().yaw_rad;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.covariance[3 * r + c] = static_cast<float>(e.covariance(r, c));
  }
  out.position_std_m = static_cast<float>(h.position_stddev_m);
  out.yaw_std_rad = static_cast<float>(h.heading_stddev_rad);
  out.speed_std_mps = static_cast<float>(std::sqrt(std::max(0.0, e.covariance(3, 3))));
  out.position_initialised = h.position_initialised;
  out.heading_initialised = h.heading_initialised;
  out.converged = h.converged;
  out.status = h.converged ? "converged" : h.reason;
  for (const estimation::EkfSourceHealth& s : h.sources) {
    autopilot::estimator_source_t src{};
    src.name = estimation::EkfSourceName(s.source);
    src.in_use = s.in_use;
    src.accepted = s.counters.accepted;
    src.gated = s.counters.gated;
    src.rejected_quality = s.counters.rejected_quality;
    src.too_old = s.counters.too_old + s.counters.rejected_clock;
    src.out_of_order = s.counters.out_of_order;
    src.last_nis =
        s.counters.accepted + s.counters.gated > 0 ? static_cast<float>(s.last_nis) : -1.0f;
    src.test_ratio =
        s.counters.accepted + s.counters.gated > 0 ? static_cast<float>(s.last_nis_ratio) : -1.0f;
    src.delay_s = static_cast<float>(s.lag_mean_s);
    if (s.lagging) {
      char note[96];
      std::snprintf(note, sizeof(note), "lagging %.1f s behind the IMU: fused late", s.lag_mean_s);
      src.note = note;
    }
    out.sources.push_back(std::move(src));
  }
  out.num_sources = static_cast<std::int32_t>(out.sources.size());
  const bool valid = e.valid && h.converged;
  pose->Publish(e.valid ? e.t_us : now_us, std::move(out), valid);
}

// Triggered by each scan: its samples (each with its own time) deskewed along the newest
// estimate's speed and yaw rate and matched to the keyscan; degenerate matches come out with
// their weak direction inflated, failed ones as valid = false with the reason.
void EstimationGraph::Impl::LidarOdometryStep(core::TaskContext& ctx) {
  const auto m = scan->Latest();
  if (m && m->header.seq != scan_seq) {
    scan_seq = m->header.seq;
    const autopilot::scan_t& in = m->payload;
    const estimation::LidarScan points = ScanPoints(in, m->header.sample_time_us);
    estimation::MotionPrior prior;
    if (const auto p = pose->Latest(); p && p->header.valid) {
      prior.valid = true;
      prior.speed_mps = p->payload.speed_mps;
      prior.yaw_rate_radps = p->payload.yaw_rate_radps;
    }
    if (!m->header.valid || !in.complete) {
      lidar->Restart();  // a cut revolution: start again from the next whole one
    } else {
      const estimation::LidarOdometryResult r = lidar->Process(points, prior);
      if (r.valid || !r.reason.empty()) {
        autopilot::lidar_odometry_t out{};
        out.from_time_us = r.increment.t0_us;
        out.dx_m = r.increment.dx_m;
        out.dy_m = r.increment.dy_m;
        out.dyaw_rad = r.increment.dyaw_rad;
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j)
            out.covariance[3 * i + j] = static_cast<float>(r.increment.covariance(i, j));
        }
        out.goodness = static_cast<float>(r.overlap);
        out.iterations = r.icp_iterations;
        out.num_points = static_cast<std::int32_t>(points.points.size());
        out.degenerate = r.degenerate;
        out.new_keyscan = r.new_keyscan;
        out.quality =
            r.valid ? (r.degenerate ? "degenerate: weak direction inflated" : "ok") : r.reason;
        out.header.sample_time_us = r.valid ? r.increment.t1_us : points.t_us;
        out.header.valid = r.valid;
        delayed.push_back(std::move(out));
      }
    }
  }
  // Results leave in order once their delay (the sim's lagging-source fault) has passed.
  const core::TimeUs delay_us = core::FromSeconds(config.lidar_odometry_delay_s);
  while (!delayed.empty() && delayed.front().header.sample_time_us + delay_us <= ctx.now_us) {
    autopilot::lidar_odometry_t out = std::move(delayed.front());
    delayed.pop_front();
    const core::TimeUs sample = out.header.sample_time_us;
    const bool valid = out.header.valid;
    odometry->Publish(sample, std::move(out), valid);
  }
}

// Each camera frame with colour: its motion since the previous frame (base_link), published as
// VISUAL_ODOMETRY (valid = passed the quality gate, else the reason) for the EKF.
void EstimationGraph::Impl::VisualOdometryStep(core::TaskContext& ctx) {
  (void)ctx;
  const auto f = camera->Latest();
  if (!f || f->header.seq == camera_seq || f->payload.rgb.empty()) return;
  camera_seq = f->header.seq;
  const perception::VoResult r = vo->Process(f->payload.rgb, f->payload.depth_m);
  const core::TimeUs t = f->payload.time_us;
  autopilot::lidar_odometry_t out{};
  out.from_time_us = vo_previous_us;
  out.dx_m = r.dx_m;
  out.dy_m = r.dy_m;
  out.dyaw_rad = r.dyaw_rad;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.covariance[3 * i + j] = static_cast<float>(r.covariance(i, j));
  }
  out.goodness = r.matches > 0 ? static_cast<float>(r.inliers) / static_cast<float>(r.matches) : 0;
  out.num_points = r.inliers;
  out.quality = r.valid ? "ok" : r.reason;
  out.header.sample_time_us = t;
  const bool valid = r.valid && vo_previous_us >= 0;
  vo_previous_us = t;
  vo_out->Publish(t, std::move(out), valid);
}

// Each whole scan, at most every map_match_interval_s: against the map's walls (MatchToMap). Its
// own row, after lidar odometry: a 12 m search window (an unsure prior) takes longer than the
// odometry's budget.
void EstimationGraph::Impl::MapMatchingStep(core::TaskContext& ctx) {
  const auto m = scan->Latest();
  if (!m || m->header.seq == match_scan_seq) return;
  match_scan_seq = m->header.seq;
  if (!m->header.valid || !m->payload.complete) return;
  if (last_match_us >= 0 &&
      ctx.now_us - last_match_us < core::FromSeconds(config.map_match_interval_s)) {
    return;
  }
  MatchToMap(ScanPoints(m->payload, m->header.sample_time_us), ctx.now_us);
}

// The scan, deskewed to its last point with the estimate's speed and yaw rate and moved to
// base_link, against the map's walls around the estimate at that time.
void EstimationGraph::Impl::MatchToMap(const estimation::LidarScan& revolution,
                                       core::TimeUs now_us) {
  const std::optional<estimation::EkfEstimate> prior = PriorAt(revolution.t_us);
  if (!prior) return;
  const estimation::EkfEstimate& e = *prior;
  last_match_us = now_us;
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(revolution.points.size());
  for (const estimation::ScanPoint& p : revolution.points) {
    const double dt = core::ToSeconds(p.t_us - revolution.t_us);  // <= 0
    const double a = e.yaw_rate_radps * dt;
    const double c = std::cos(a), s = std::sin(a);
    const double x = p.x_m + vehicle.lidar_x_m;
    pts.emplace_back(c * x - s * p.y_m + e.speed_mps * dt, s * x + c * p.y_m);
  }
  const estimation::MapMatch m =
      matcher->Match(pts, {e.x_m, e.y_m, e.yaw_rad}, nullptr,
                     estimation::LargerAxisStddevM(e.covariance.topLeftCorner<2, 2>()));
  map_match->Publish(revolution.t_us, MatchMessage(m, e), m.valid);
}

// Each colour frame, at most every segmentation_interval_s: the road mask (ENet); the not-road
// boundary on the ground as ROAD_BOUNDARY (road_obstacles); the road's edges (on the ground by
// the frame's depth), matched around the estimate at the frame's time to the map's
// drivable-surface outline, as ROAD_MATCH (valid = a match, else the reason) for the EKF.
void EstimationGraph::Impl::SegmentationStep(core::TaskContext& ctx) {
  (void)ctx;
  const auto f = road_camera->Latest();
  if (!f || f->header.seq == road_camera_seq || f->payload.rgb.empty()) return;
  road_camera_seq = f->header.seq;
  const core::TimeUs t = f->payload.time_us;
  if (last_road_us >= 0 && t - last_road_us < core::FromSeconds(segmentation_interval_s)) return;
  const std::optional<estimation::EkfEstimate> prior =
      road_matcher ? PriorAt(t) : std::optional<estimation::EkfEstimate>();
  if (!prior && road_boundary == nullptr) return;  // nothing to match around yet
  last_road_us = t;
  const perception::DepthFrame& frame = f->payload;
  auto seg = segmenter->Segment({frame.width, frame.height, frame.rgb, t});
  if (seg.ok()) {
    road_segmentation->Publish(t, SegmentationMessage(*seg), seg->usable);
    road_mask->Publish(t, perception::RoadMask{t, seg->width, seg->height, frame.rgb, seg->mask,
                                               seg->usable});
  }
  const bool sized = frame.width == camera_model.width && frame.height == camera_model.height;
  if (road_boundary != nullptr && seg.ok() && sized && seg->usable) {
    const perception::RoadBoundaryPoints b = perception::FindRoadBoundary(
        camera_model, seg->mask, seg->road_probability, frame.depth_m, boundary_options);
    perception::RoadBoundary out;
    out.time_us = t;
    for (std::size_t i = 0; i < b.points.size(); ++i) {
      out.x_m.push_back(static_cast<float>(b.points[i].x()));
      out.y_m.push_back(static_cast<float>(b.points[i].y()));
      out.confidence.push_back(b.confidence[i]);
    }
    road_boundary->Publish(t, std::move(out));
  }
  if (!prior) return;
  estimation::MapMatch m;
  if (!seg.ok()) {
    m.reason = "segmentation: " + seg.status().message();
  } else if (!sized) {
    m.reason = "the frame is not the configured camera's size";
  } else if (!seg->usable) {
    m.reason = Unreadable(*seg);
  } else if (RoadAhead(seg->mask, frame.width, frame.height) < 0.5) {
    // Off the road (a lawn, a car park's edge): the edges in view are some other way's, and one
    // straight edge fits any parallel one nearby. Only a car on a road localises by its edges.
    m.reason = "not on a road: under half of the ground just ahead is road";
  } else {
    const perception::RoadEdgePoints edges =
        perception::FindRoadEdges(camera_model, seg->mask, frame.depth_m, {0.6, 8.0, 0.06});
    m = road_matcher->Match(edges.points, {prior->x_m, prior->y_m, prior->yaw_rad}, &edges.outward,
                            estimation::LargerAxisStddevM(prior->covariance.topLeftCorner<2, 2>()));
  }
  road_match->Publish(t, MatchMessage(m, *prior), m.valid);
}

EstimationGraph::EstimationGraph(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
EstimationGraph::~EstimationGraph() = default;

core::StatusOr<std::unique_ptr<EstimationGraph>> EstimationGraph::Create(
    const AppConfig& config, core::TimeUs utc_at_zero_us, core::ChannelRegistry* registry) {
  auto g = std::make_unique<Impl>();
  g->gnss_clock = GnssClock(utc_at_zero_us, core::FromSeconds(60.0));
  g->config = config.estimation;
  g->vehicle = config.vehicle;
  // The ENU origin is the site's, as for the GNSS driver and the simulator.
  auto site = sim::LoadSite(config.site_path);
  if (!site.ok()) return site.status();
  g->config.ekf.origin_lat_deg = site->origin.lat_deg;
  g->config.ekf.origin_lon_deg = site->origin.lon_deg;
  g->config.ekf.origin_alt_m = site->origin.alt_m;
  auto ekf = estimation::RobotEkf::Create(g->config.ekf);
  if (!ekf.ok())
    return core::InvalidArgumentError(config.path + ": [estimation]: " + ekf.status().message());
  g->ekf = std::move(ekf).value();
  g->enu.Reset(g->config.ekf.origin_lat_deg, g->config.ekf.origin_lon_deg,
               g->config.ekf.origin_alt_m);
  g->imu = registry->FindLatest<autopilot::imu_t>(kImu);
  g->gnss = registry->FindLatest<autopilot::gnss_fix_t>(kGnssFix);
  g->scan = registry->FindLatest<autopilot::scan_t>(kScan);
  g->mega = registry->FindLatest<autopilot::mega_state_t>(kMegaState);
  if (!g->imu || !g->gnss || !g->scan)
    return core::InternalError("estimation needs the IMU, GNSS_FIX and SCAN channels");
  estimation::LidarOdometry::Options lidar_options;
  if (g->config.lidar_odometry_matcher == "scan-to-map") {
    lidar_options.matcher = estimation::LidarOdometry::Matcher::kScanToMap;
    // The map holds what the lidar can see from where it is (KISS-ICP's local map radius).
    lidar_options.scan_to_map.map_radius_m = lidar_options.max_range_m;
  }
  auto lidar = estimation::LidarOdometry::Create(lidar_options);
  if (!lidar.ok()) return lidar.status();
  g->lidar = std::move(lidar).value();
  g->odometry = Logged<autopilot::lidar_odometry_t>(registry, kLidarOdometry);
  if (g->config.motor_speed_stddev_mps > 0.0) {
    estimation::MotorSpeed::Options mo;
    mo.full_duty_speed_mps = g->config.motor_full_duty_speed_mps;
    mo.stddev_mps = g->config.motor_speed_stddev_mps;
    mo.stddev_fraction = g->config.motor_speed_stddev_fraction;
    mo.settle_s = g->config.motor_speed_settle_s;
    mo.time_constant_s = g->config.motor_time_constant_s;
    mo.max_accel_mps2 = g->config.motor_max_accel_mps2;
    if (const core::Status st = mo.Validate(); !st.ok())
      return core::InvalidArgumentError(config.path + ": [estimation] " + st.message());
    g->motor_speed.emplace(mo);
  }
  if (config.camera.visual_odometry) {
    g->camera = registry->FindLatest<perception::DepthFrame>(kDepthImage);
    if (g->camera != nullptr) {
      auto vo = perception::RgbdOdometry::Create(DepthCameraOf(config.camera, config.vehicle), {});
      if (!vo.ok()) return vo.status();
      g->vo = std::move(vo).value();
      g->vo_out = Logged<autopilot::lidar_odometry_t>(registry, kVisualOdometry);
    }
  }
  if (config.camera.segmentation()) {
    g->road_camera = registry->FindLatest<perception::DepthFrame>(kDepthImage);
  }
  const bool road_edges = g->road_camera != nullptr && config.camera.road_edges;
  auto matchers =
      MakeSiteMatchers(config, *site, g->config.map_match_interval_s > 0.0, road_edges);
  if (!matchers.ok()) return matchers.status();
  if (matchers->walls) {
    g->matcher = std::move(matchers->walls);
    g->map_match = Logged<autopilot::map_match_t>(registry, kMapMatch);
  }
  if (matchers->road_edges) {
    g->road_matcher = std::move(matchers->road_edges);
    g->road_match = Logged<autopilot::map_match_t>(registry, kRoadMatch);
  }
  if (g->road_camera != nullptr) {
    perception::RoadSegmenter::Options so;
    so.model_path = config.camera.segmentation_model;
    so.input_width_px = config.camera.depth_width;
    so.input_height_px = config.camera.depth_height;
    so.intra_op_threads = config.camera.segmentation_threads;
    so.min_texture = static_cast<float>(config.camera.segmentation_min_texture);
    so.max_clipped_fraction = static_cast<float>(config.camera.segmentation_max_clipped);
    auto segmenter = perception::RoadSegmenter::Create(so);
    if (!segmenter.ok()) {
      return core::InvalidArgumentError(
          config.path + ": [camera] segmentation_model: " + segmenter.status().message());
    }
    g->segmenter = std::make_unique<perception::RoadSegmenter>(std::move(segmenter).value());
    g->camera_model = DepthCameraOf(config.camera, config.vehicle);
    g->segmentation_interval_s = config.camera.segmentation_interval_s;
    g->road_segmentation = Logged<autopilot::road_segmentation_t>(registry, kRoadSegmentation);
    g->road_mask = &registry->AddLatest<perception::RoadMask>(ChannelSpecOf(kRoadMask));
    if (config.camera.road_obstacles) {
      g->road_boundary =
          &registry->AddLatest<perception::RoadBoundary>(ChannelSpecOf(kRoadBoundary));
      g->boundary_options.max_range_m = config.camera.road_obstacle_max_range_m;
      g->boundary_options.min_confidence =
          static_cast<float>(config.camera.road_obstacle_min_confidence);
    }
  }
  // Replay has no camera frames: it plays the camera nodes' logged results into these channels.
  if (g->vo_out == nullptr)
    g->vo_out = registry->FindLatest<autopilot::lidar_odometry_t>(kVisualOdometry);
  if (g->road_match == nullptr)
    g->road_match = registry->FindLatest<autopilot::map_match_t>(kRoadMatch);
  g->pose = Logged<autopilot::pose_estimate_t>(registry, kPoseEstimate);
  g->initial_pose = Logged<autopilot::initial_pose_t>(registry, kInitialPose);
  return std::unique_ptr<EstimationGraph>(new EstimationGraph(std::move(g)));
}

core::TaskStep EstimationGraph::StepFor(const std::string& task) {
  Impl* g = impl_.get();
  if (task == kEkfTask) return [g](core::TaskContext& ctx) { g->EkfStep(ctx); };
  if (task == kLidarOdometryTask) return [g](core::TaskContext& ctx) { g->LidarOdometryStep(ctx); };
  if (task == kMapMatchingTask) return [g](core::TaskContext& ctx) { g->MapMatchingStep(ctx); };
  if (task == kVisualOdometryTask)
    return [g](core::TaskContext& ctx) { g->VisualOdometryStep(ctx); };
  if (task == kSegmentationTask) return [g](core::TaskContext& ctx) { g->SegmentationStep(ctx); };
  return {};
}

bool EstimationGraph::has_task(const std::string& task) const {
  if (task == kMapMatchingTask) return impl_->matcher.has_value();
  if (task == kVisualOdometryTask) return impl_->vo != nullptr;
  if (task == kSegmentationTask) return impl_->segmenter != nullptr;
  return false;
}

const core::LatestChannel<autopilot::pose_estimate_t>* EstimationGraph::pose() const {
  return impl_->pose;
}

}  // namespace autopilot::estimation
