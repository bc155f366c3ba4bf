#include "autopilot/sim/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

namespace autopilot::sim {

namespace {

// Sub-seeds of the one --seed, so the devices' noise is independent of each other.
std::uint64_t SubSeed(std::uint64_t seed, std::uint64_t device) {
  return seed * 0x9E3779B97F4A7C15ULL + device;
}

constexpr double kIrMaxRangeM = 1.0;

bool InWindow(double t_s, double from_s, double for_s) {
  return from_s >= 0 && t_s >= from_s && t_s < from_s + for_s;
}

}  // namespace

core::Status SimulationOptions::Validate() const {
  if (site_path.empty()) return core::InvalidArgumentError("site_path is empty");
  AUTOPILOT_RETURN_IF_ERROR(vehicle.Validate());
  AUTOPILOT_RETURN_IF_ERROR(mega.Validate());
  AUTOPILOT_RETURN_IF_ERROR(lidar.Validate());
  AUTOPILOT_RETURN_IF_ERROR(nmea.Validate());
  if (!(gnss_rate_hz >= 1 && gnss_rate_hz <= 10))
    return core::InvalidArgumentError("gnss_rate_hz must be in [1, 10]");
  if (!(motor_gain_error >= 0.0 && motor_gain_error <= 0.3))
    return core::InvalidArgumentError("motor_gain_error must be in [0, 0.3]");
  if (!(pedestrian_yield_margin_m >= 0.0 && pedestrian_yield_margin_m <= 10.0) ||
      !(pedestrian_pass_margin_m >= 0.0 && pedestrian_pass_margin_m <= pedestrian_yield_margin_m))
    return core::InvalidArgumentError(
        "pedestrian margins: need 0 <= pass <= yield <= 10 m (pass beyond yield would walk the "
        "walkers into the circle they wait at)");
  if (gnss_baud < 4800 || gnss_baud > 921600)
    return core::InvalidArgumentError("gnss_baud must be in [4800, 921600]");
  if (gnss_tx_buffer_bytes < 256 || gnss_tx_buffer_bytes > (1 << 20))
    return core::InvalidArgumentError("gnss_tx_buffer_bytes must be in [256, 1048576]");
  for (double rate : {faults.lidar_garbage_bytes_per_s, faults.link_garbage_bytes_per_s,
                      faults.gnss_garbage_bytes_per_s}) {
    if (!(rate >= 0 && rate <= 1e5))
      return core::InvalidArgumentError("garbage_bytes_per_s must be in [0, 1e5]");
  }
  if (!(faults.garbage_from_s >= 0) || !(faults.garbage_for_s >= 0))
    return core::InvalidArgumentError("garbage_from_s and garbage_for_s must be >= 0");
  if (!(events.step_out_ahead_m >= 0 && events.step_out_ahead_m <= 20) ||
      (events.step_out_side != 1 && events.step_out_side != -1) ||
      !(events.step_out_speed_mps > 0 && events.step_out_speed_mps <= 5) ||
      !(events.estop_hold_s >= 0 && events.estop_hold_s <= 600)) {
    return core::InvalidArgumentError(
        "events: step_out_ahead_m in [0, 20], step_out_side +-1, step_out_speed_mps in (0, 5], "
        "estop_hold_s in [0, 600]");
  }
  return core::Status::Ok();
}

core::StatusOr<std::unique_ptr<Simulation>> Simulation::Create(const SimulationOptions& options,
                                                               std::unique_ptr<MegaDevice> mega) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  auto site = LoadSite(options.site_path);
  if (!site.ok()) return site.status();
  World::Options wo = WorldOptionsFromSite(*site, options.seed);
  wo.placed_boxes = options.placed_boxes;
  wo.pedestrian_patience_s = options.pedestrian_patience_s;
  AUTOPILOT_RETURN_IF_ERROR(wo.Validate());
  auto world = World::FromOsmFile(site->map_path, wo);
  if (!world.ok()) return world.status();
  SimulationOptions o = options;
  o.gnss.seed = SubSeed(options.seed, 3);
  o.gnss.origin_lat_deg = site->origin.lat_deg;
  o.gnss.origin_lon_deg = site->origin.lon_deg;
  o.gnss.origin_alt_m = site->origin.alt_m;
  o.lidar.seed = SubSeed(options.seed, 2);
  if (o.motor_gain_error > 0.0) {
    std::mt19937_64 motor(SubSeed(options.seed, 5));
    o.vehicle.speed_gain +=
        std::uniform_real_distribution<double>(-o.motor_gain_error, o.motor_gain_error)(motor);
  }
  AUTOPILOT_RETURN_IF_ERROR(o.gnss.Validate());
  if (!o.has_start_pose && !o.start_place.empty()) {
    const auto place = world->FindPlace(o.start_place);
    if (!place) {
      return core::NotFoundError("start place '" + o.start_place +
                                 "' (sim.start_place, or --start) is not on the map " +
                                 site->map_path);
    }
    const Point2 p = place->entrance.value_or(place->position);
    // The nearest point of the road network where the footprint is clear, facing the way with
    // more room ahead (the entrance itself is on the building's outline). Clear means with a
    // hand's width all round, as a person parks the car: a start a few centimetres from a wall
    // boxes the car in before it moves (the planner's footprint circles and costmap cells are
    // coarser than that).
    constexpr double kParkedClearanceM = 0.15;
    double best = std::numeric_limits<double>::infinity();
    const VehicleOptions& v = o.vehicle;
    const double ahead = 0.5 * v.length_m - v.rear_overhang_m;
    for (const auto& seg : world->drivable_segments()) {
      const double len = std::hypot(seg.b.x_m - seg.a.x_m, seg.b.y_m - seg.a.y_m);
      if (len < 1.0) continue;
      const double ux = (seg.b.x_m - seg.a.x_m) / len;
      const double uy = (seg.b.y_m - seg.a.y_m) / len;
      for (double d = 0.0; d <= len; d += 0.5) {
        const double x = seg.a.x_m + d * ux;
        const double y = seg.a.y_m + d * uy;
        const double dist = std::hypot(p.x_m - x, p.y_m - y);
        if (dist >= best) continue;
        for (const double yaw : {std::atan2(uy, ux), std::atan2(-uy, -ux)}) {
          const double cx = x + ahead * std::cos(yaw);
          const double cy = y + ahead * std::sin(yaw);
          const FootprintCheck f = world->FootprintCollides(cx, cy, yaw, v.length_m, v.width_m);
          if (f.collides || f.off_drivable) continue;
          if (world
                  ->FootprintCollides(cx, cy, yaw, v.length_m + 2.0 * kParkedClearanceM,
                                      v.width_m + 2.0 * kParkedClearanceM)
                  .collides) {
            continue;
          }
          const RayHit room = world->RayCast(x, y, yaw, 5.0);
          if (room.hit && room.range_m < 2.0) continue;
          best = dist;
          o.start_x_m = x;
          o.start_y_m = y;
          o.start_yaw_rad = yaw;
          break;
        }
      }
    }
    o.has_start_pose = std::isfinite(best);
  }
  if (!o.has_start_pose) {
    // The start of the longest road segment (not a footway), facing along it.
    const auto& types = world->way_types();
    double best = -1;
    for (const auto& s : world->drivable_segments()) {
      const std::string& t =
          s.way_index >= 0 ? types[static_cast<std::size_t>(s.way_index)] : std::string();
      if (t != "service" && t != "residential") continue;
      const double len = std::hypot(s.b.x_m - s.a.x_m, s.b.y_m - s.a.y_m);
      if (len > best) {
        best = len;
        o.start_yaw_rad = std::atan2(s.b.y_m - s.a.y_m, s.b.x_m - s.a.x_m);
        o.start_x_m = s.a.x_m + 1.0 * std::cos(o.start_yaw_rad);
        o.start_y_m = s.a.y_m + 1.0 * std::sin(o.start_yaw_rad);
      }
    }
    if (best < 0)
      return core::FailedPreconditionError(
          "the map has no service or residential road to start on");
  }
  if (!mega) mega = std::make_unique<MegaModel>(o.mega, SubSeed(o.seed, 1));
  return std::unique_ptr<Simulation>(new Simulation(o, std::move(world).value(), std::move(mega)));
}

Simulation::Simulation(const SimulationOptions& options, World world,
                       std::unique_ptr<MegaDevice> mega)
    : options_(options),
      world_(std::move(world)),
      vehicle_(options.vehicle, VehicleState{options.start_x_m, options.start_y_m,
                                             options.start_yaw_rad, 0, 0, 0, 0}),
      mega_(std::move(mega)),
      lidar_(options.lidar),
      gnss_(options.gnss),
      rng_(SubSeed(options.seed, 4)) {}

void Simulation::HostToLidar(std::span<const std::uint8_t> bytes, core::TimeUs now_us) {
  lidar_.OnHostBytes(bytes, now_us, &lidar_pending_);
}

void Simulation::HostToLink(std::span<const std::uint8_t> bytes, core::TimeUs now_us) {
  mega_->ReceiveFromHost(bytes, now_us);
}

MegaSensorInputs Simulation::SenseForMega() const {
  MegaSensorInputs in;
  const VehicleState& s = vehicle_.state();
  const double c = std::cos(s.yaw_rad);
  const double sn = std::sin(s.yaw_rad);
  for (int i = 0; i < 3; ++i) {
    const IrMount& m = options_.ir_mounts[static_cast<std::size_t>(i)];
    const double x = s.x_m + c * m.x_m - sn * m.y_m;
    const double y = s.y_m + sn * m.x_m + c * m.y_m;
    const RayHit hit =
        world_.RayCast(x, y, s.yaw_rad + m.yaw_rad, kIrMaxRangeM, options_.ir_height_m);
    in.ir_range_m[i] = hit.hit ? hit.range_m : -1.0;
  }
  in.bump = collision_.collided;
  return in;
}

void Simulation::AddGarbage(double rate_per_s, double dt_s, core::TimeUs now_us,
                            std::vector<BytesAt>* out) {
  if (rate_per_s <= 0) return;
  std::poisson_distribution<int> count(rate_per_s * dt_s);
  const int n = count(rng_);
  if (n == 0) return;
  BytesAt g{now_us, {}};
  for (int i = 0; i < n; ++i) g.bytes.push_back(static_cast<std::uint8_t>(rng_()));
  out->push_back(std::move(g));
}

void Simulation::StepLidar(core::TimeUs now_us, DeviceBytes* out) {
  const VehicleState& s = vehicle_.state();
  const double lx = s.x_m + options_.lidar_ahead_m * std::cos(s.yaw_rad);
  const double ly = s.y_m + options_.lidar_ahead_m * std::sin(s.yaw_rad);
  const double max_range = options_.lidar.max_range_m + 0.5;
  lidar_.Advance(
      now_us,
      [&](double angle_rad) {
        const RayHit hit = world_.RayCast(lx, ly, s.yaw_rad + angle_rad, max_range);
        return hit.hit ? hit.range_m : std::nan("");
      },
      &lidar_pending_);
  // Chunks reach the host at their own times; hand over those that have arrived.
  const double t_s = core::ToSeconds(now_us - start_us_);
  const bool silent =
      InWindow(t_s, options_.faults.lidar_silent_from_s, options_.faults.lidar_silent_for_s);
  const auto arrived = [&](const drivers::X4Chunk& c) { return c.time_us <= now_us; };
  const auto split = std::stable_partition(lidar_pending_.begin(), lidar_pending_.end(), arrived);
  if (!silent) {
    for (auto it = lidar_pending_.begin(); it != split; ++it)
      out->lidar.push_back(BytesAt{it->time_us, std::move(it->bytes)});
  }
  lidar_pending_.erase(lidar_pending_.begin(), split);
}

void Simulation::StepGnss(core::TimeUs now_us, DeviceBytes* out) {
  if (now_us >= next_gnss_us_) {
    const VehicleState& s = vehicle_.state();
    GnssTruth truth;
    truth.time_us = now_us - start_us_;
    // The antenna at its lever arm: its position, and its velocity with the turn's part.
    const double c = std::cos(s.yaw_rad), sn = std::sin(s.yaw_rad);
    const double ax = c * options_.antenna_x_m - sn * options_.antenna_y_m;
    const double ay = sn * options_.antenna_x_m + c * options_.antenna_y_m;
    truth.position_enu_m = {s.x_m + ax, s.y_m + ay, options_.antenna_height_m};
    truth.velocity_enu_mps = {s.speed_mps * c - s.yaw_rate_radps * ay,
                              s.speed_mps * sn + s.yaw_rate_radps * ax, 0.0};
    truth.sky_visibility = world_.SkyVisibility(s.x_m, s.y_m);
    const GnssReceiverSample sample = gnss_.Step(truth);
    if (!sample.silent) {
      std::string text;
      drivers::EncodeNmeaEpoch(sample.fix, options_.nmea, &text);
      // The UART: 10 bits a byte at the receiver's baud, one chunk per sentence line, behind
      // what the transmit buffer still holds; a sentence that does not fit in it is lost.
      const double byte_us = 1e7 / options_.gnss_baud;
      double t = static_cast<double>(std::max(now_us, gnss_line_free_us_));
      std::size_t start = 0;
      while (start < text.size()) {
        std::size_t end = text.find('\n', start);
        end = end == std::string::npos ? text.size() : end + 1;
        const double held = (t - static_cast<double>(now_us)) / byte_us;
        if (held + static_cast<double>(end - start) > options_.gnss_tx_buffer_bytes) {
          ++gnss_sentences_lost_;
          start = end;
          continue;
        }
        t += byte_us * static_cast<double>(end - start);
        gnss_pending_.push_back(BytesAt{static_cast<core::TimeUs>(std::ceil(t)),
                                        {text.begin() + static_cast<std::ptrdiff_t>(start),
                                         text.begin() + static_cast<std::ptrdiff_t>(end)}});
        start = end;
      }
      gnss_line_free_us_ = static_cast<core::TimeUs>(std::ceil(t));
    }
    next_gnss_us_ += core::PeriodFromRateUs(options_.gnss_rate_hz);
  }
  const auto split = std::stable_partition(gnss_pending_.begin(), gnss_pending_.end(),
                                           [&](const BytesAt& c) { return c.time_us <= now_us; });
  std::move(gnss_pending_.begin(), split, std::back_inserter(out->gnss));
  gnss_pending_.erase(gnss_pending_.begin(), split);
}

void Simulation::Step(core::TimeUs now_us, DeviceBytes* out) {
  if (start_us_ < 0) {
    start_us_ = now_us;
    last_us_ = now_us;
    next_gnss_us_ = now_us;
  }
  const double dt_s = core::ToSeconds(now_us - last_us_);
  last_us_ = now_us;
  const double t_s = core::ToSeconds(now_us - start_us_);

  // Physics from the last step to now under the command the firmware gave then.
  if (options_.pedestrians_yield) {
    const VehicleState& v = vehicle_.state();
    const VehicleOptions& vo = options_.vehicle;
    const double ahead = 0.5 * vo.length_m - vo.rear_overhang_m;
    Circle keep_out;
    keep_out.centre = {v.x_m + ahead * std::cos(v.yaw_rad), v.y_m + ahead * std::sin(v.yaw_rad)};
    const double circumscribed = 0.5 * std::hypot(vo.length_m, vo.width_m);
    keep_out.radius_m = circumscribed + options_.pedestrian_yield_margin_m;
    world_.SetKeepOut(keep_out, options_.pedestrian_pass_margin_m > 0.0
                                    ? circumscribed + options_.pedestrian_pass_margin_m
                                    : 0.0);
  }
  if (!stepped_out_ && options_.events.step_out_at_s >= 0 &&
      t_s >= options_.events.step_out_at_s) {
    // Out from beside the car's path (its half width and 0.6 m more), across it, and away.
    stepped_out_ = true;
    const VehicleState& v = vehicle_.state();
    const VehicleOptions& vo = options_.vehicle;
    const double ahead = vo.length_m - vo.rear_overhang_m + options_.events.step_out_ahead_m;
    const double c = std::cos(v.yaw_rad);
    const double sn = std::sin(v.yaw_rad);
    const Point2 in_path{v.x_m + ahead * c, v.y_m + ahead * sn};
    const Point2 left{-sn, c};
    const double side = options_.events.step_out_side;
    const double from = side * (0.5 * vo.width_m + 0.6);
    const double to = -side * (0.5 * vo.width_m + 4.0);
    world_.AddCrossing({in_path.x_m + from * left.x_m, in_path.y_m + from * left.y_m},
                       {in_path.x_m + to * left.x_m, in_path.y_m + to * left.y_m},
                       options_.events.step_out_speed_mps);
  }
  world_.Step(dt_s);
  if (!collision_.collided) {
    vehicle_.Step(command_, dt_s);
    double cx = 0;
    double cy = 0;
    vehicle_.FootprintCentre(&cx, &cy);
    const VehicleState& s = vehicle_.state();
    const FootprintCheck f = world_.FootprintCollides(cx, cy, s.yaw_rad, options_.vehicle.length_m,
                                                      options_.vehicle.width_m);
    on_drivable_ = !f.off_drivable;
    if (f.collides) {
      // A collision ends the run's motion: the robot is stuck against what it hit.
      collision_ = {true, now_us, HitKindName(f.kind)};
      VehicleState stopped = s;
      stopped.speed_mps = 0;
      stopped.acceleration_mps2 = 0;
      stopped.yaw_rate_radps = 0;
      vehicle_.set_state(stopped);
    }
  }

  // The Mega: its control cycle and telemetry.
  std::vector<std::uint8_t> link_bytes;
  command_ = mega_->Step(now_us, vehicle_.state(), SenseForMega(), &link_bytes);
  if (!InWindow(t_s, options_.faults.link_silent_from_s, options_.faults.link_silent_for_s) &&
      !link_bytes.empty()) {
    out->link.push_back(BytesAt{now_us, std::move(link_bytes)});
  }
  const DeviceFaultOptions& f = options_.faults;
  const bool garbage = InWindow(t_s, f.garbage_from_s, f.garbage_for_s);
  if (garbage) AddGarbage(f.link_garbage_bytes_per_s, dt_s, now_us, &out->link);

  StepLidar(now_us, out);
  if (garbage) AddGarbage(f.lidar_garbage_bytes_per_s, dt_s, now_us, &out->lidar);
  StepGnss(now_us, out);
  if (garbage) AddGarbage(f.gnss_garbage_bytes_per_s, dt_s, now_us, &out->gnss);
}

}  // namespace autopilot::sim
