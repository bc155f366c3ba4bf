#include "sensor_graph.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "autopilot/core/wall_clock.hpp"
#include "autopilot/drivers/byte_io.hpp"
#include "autopilot/drivers/camera.hpp"
#include "autopilot/drivers/net_source.hpp"
#include "autopilot/drivers/sensor_drivers.hpp"
#include "autopilot/drivers/serial_port.hpp"
#include "autopilot/perception/camera_frames.hpp"
#include "autopilot/safety/supervisor_node.hpp"
#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/simulation.hpp"
#include "autopilot/sim_truth_t.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"
#include "firmware_mega.h"
#include "task_table.hpp"

namespace autopilot::app {

using namespace autopilot::config;
using namespace autopilot::drivers;

namespace {

core::FifoChannel<ByteChunk>* Bytes(core::ChannelRegistry* reg, const char* name) {
  // Deep enough for a second of any device's chunks between two driver steps.
  return &reg->AddFifo<ByteChunk>(ChannelSpecOf(name), 4096);
}

// The robot's camera from [camera]: the Astra (V4L2 colour + OpenNI2 depth) or a recording.
std::unique_ptr<drivers::RgbdCamera> MakeCamera(const CameraConfig& c) {
  drivers::RgbdCameraOptions o;
  o.width = c.depth_width;
  o.height = c.depth_height;
  if (c.source == "folder")
    return std::make_unique<drivers::RgbdCamera>(
        nullptr, drivers::MakeFolderSource({c.folder, c.folder_loop}), o);
  std::unique_ptr<drivers::FrameSource> colour;
  if (!c.colour_device.empty())
    colour = drivers::MakeV4l2ColourSource(
        {c.colour_device, c.capture_width, c.capture_height, c.capture_rate_hz});
  drivers::OpenNi2DepthOptions d;
  d.uri = c.depth_uri;
  d.width = c.capture_width;
  d.height = c.capture_height;
  d.rate_hz = c.capture_rate_hz;
  return std::make_unique<drivers::RgbdCamera>(std::move(colour),
                                               drivers::MakeOpenNi2DepthSource(d), o);
}

}  // namespace

struct SensorGraph::Impl {
  const core::Clock* clock = nullptr;
  std::vector<std::string> notes;
  std::unique_ptr<ByteIo> lidar_io, gnss_io, link_io;
  std::unique_ptr<LidarDriver> lidar;
  std::unique_ptr<GnssDriver> gnss;
  std::unique_ptr<LinkDriver> link;
  std::unique_ptr<CameraDriver> camera_driver;  // the robot's camera (camera.frames())
  // sim
  std::unique_ptr<sim::Simulation> simulation;
  core::FifoChannel<ByteChunk>* lidar_rx = nullptr;
  core::FifoChannel<ByteChunk>* lidar_tx = nullptr;
  core::FifoChannel<ByteChunk>* gnss_rx = nullptr;
  core::FifoChannel<ByteChunk>* link_rx = nullptr;
  core::FifoChannel<ByteChunk>* link_tx = nullptr;
  core::LatestChannel<autopilot::sim_truth_t>* truth = nullptr;
  core::LatestChannel<autopilot::drive_command_t>* control = nullptr;
  std::vector<ScriptSegment> script;
  std::int64_t sim_steps = 0;
  // The simulated Astra (camera.depth): frames every depth_every steps.
  core::LatestChannel<perception::DepthFrame>* depth = nullptr;
  CameraConfig camera;
  VehicleConfig vehicle;
  sim::DepthCameraModel depth_model;
  std::int64_t depth_every = 10;
  std::mt19937_64 depth_rng{1};
  double brightness = 1.0;  // this run's light, drawn from the seed
  // The simulated operator (sim.events.estop_at_s).
  sim::ScriptedEvents events;
  core::FifoChannel<autopilot::estop_t>* estops = nullptr;
  core::FifoChannel<autopilot::operator_command_t>* commands = nullptr;
  std::optional<safety::HmacKey> operator_key;
  int operator_phase = 0;  // 0 waiting, 1 e-stop engaged, 2 released and resumed

  // The operator as a person at a pendant and a laptop would: e-stop; later, release and a
  // signed resume (signed with the wall clock, as `autopilot command` signs).
  void OperatorStep(core::TimeUs now_us) {
    if (estops == nullptr || events.estop_at_s < 0 || operator_phase >= 2) return;
    const double t_s = core::ToSeconds(now_us);
    const auto estop = [&](bool engage) {
      autopilot::estop_t e{};
      e.engage = engage;
      e.source = "sim operator";
      estops->Publish(now_us, std::move(e));
    };
    if (operator_phase == 0 && t_s >= events.estop_at_s) {
      estop(true);
      operator_phase = 1;
    } else if (operator_phase == 1 && t_s >= events.estop_at_s + events.estop_hold_s) {
      estop(false);
      if (operator_key) {
        safety::OperatorCommand c;
        c.command = "resume";
        c.counter = 1;
        c.time_us = core::UnixNowUs();
        commands->Publish(now_us, safety::SignedCommandMessage(*operator_key, c));
      }
      operator_phase = 2;
    }
  }

  void RenderDepthFrame(core::TimeUs now_us) {
    const sim::VehicleState& v = simulation->vehicle();
    const double c = std::cos(v.yaw_rad), s = std::sin(v.yaw_rad);
    const sim::DepthCameraPose pose{v.x_m + c * vehicle.camera_x_m, v.y_m + s * vehicle.camera_x_m,
                                    vehicle.camera_z_m, v.yaw_rad,
                                    vehicle.camera_pitch_deg * M_PI / 180.0};
    perception::DepthFrame f;
    f.time_us = now_us;
    if (camera.colour()) {
      // The registered colour frame too (one cast); the depth gets the Astra's range and noise.
      sim::RgbdImage img = sim::RenderRgbd(simulation->world(), pose, depth_model, brightness,
                                           &depth_rng, camera.sim_pixel_noise);
      std::normal_distribution<double> n01(0.0, 1.0);
      for (float& z : img.depth_m) {
        if (z < depth_model.min_range_m || z > depth_model.max_range_m) {
          z = 0.0f;
        } else {
          z += static_cast<float>(depth_model.noise_per_m2 * z * z * n01(depth_rng));
        }
      }
      f.width = img.width;
      f.height = img.height;
      f.depth_m = std::move(img.depth_m);
      f.rgb = std::move(img.rgb);
    } else {
      sim::DepthImage img = sim::RenderDepth(simulation->world(), pose, depth_model, &depth_rng);
      f.width = img.width;
      f.height = img.height;
      f.depth_m = std::move(img.depth_m);
    }
    depth->Publish(now_us, std::move(f));
  }

  void SimStep(core::TaskContext& ctx) {
    while (auto m = lidar_tx->Pop()) simulation->HostToLidar(m->payload.bytes, m->payload.time_us);
    while (auto m = link_tx->Pop()) simulation->HostToLink(m->payload.bytes, m->payload.time_us);
    sim::DeviceBytes out;
    simulation->Step(ctx.now_us, &out);
    const auto forward = [](std::vector<sim::BytesAt>& from, core::FifoChannel<ByteChunk>* to) {
      for (auto& c : from) to->Publish(c.time_us, ByteChunk{c.time_us, std::move(c.bytes)});
    };
    forward(out.lidar, lidar_rx);
    forward(out.gnss, gnss_rx);
    forward(out.link, link_rx);
    if (sim_steps++ % 10 == 0) {  // 10 Hz ground truth
      const sim::VehicleState& v = simulation->vehicle();
      autopilot::sim_truth_t t{};
      t.x_m = v.x_m;
      t.y_m = v.y_m;
      t.yaw_rad = v.yaw_rad;
      t.speed_mps = static_cast<float>(v.speed_mps);
      t.steering_rad = static_cast<float>(v.steering_rad);
      t.on_drivable = simulation->on_drivable();
      t.collided = simulation->collision().collided;
      t.collision_with = simulation->collision().with;
      t.num_pedestrians = static_cast<std::int32_t>(simulation->world().pedestrians().size());
      truth->Publish(ctx.now_us, std::move(t));
    }
    if (depth != nullptr && (sim_steps - 1) % depth_every == 0) RenderDepthFrame(ctx.now_us);
    OperatorStep(ctx.now_us);
  }

  // The keyboard-free test command: each segment held for its duration, then zero.
  void ScriptStep(core::TaskContext& ctx) {
    double t = core::ToSeconds(ctx.now_us);
    autopilot::drive_command_t c{};
    for (const ScriptSegment& s : script) {
      if (t < s.duration_s) {
        c.enabled = true;
        c.speed_mps = static_cast<float>(s.speed_mps);
        c.steering_rad = static_cast<float>(s.steering_rad);
        break;
      }
      t -= s.duration_s;
    }
    if (!c.enabled) c.reason = "script finished";
    control->Publish(ctx.now_us, std::move(c));
  }
};

SensorGraph::SensorGraph(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SensorGraph::~SensorGraph() = default;
const std::vector<std::string>& SensorGraph::notes() const { return impl_->notes; }
bool SensorGraph::has_camera_driver() const { return impl_->camera_driver != nullptr; }

void SensorGraph::SetSimOperator(core::FifoChannel<autopilot::estop_t>* estops,
                                 core::FifoChannel<autopilot::operator_command_t>* commands,
                                 std::optional<safety::HmacKey> key) {
  impl_->estops = estops;
  impl_->commands = commands;
  impl_->operator_key = std::move(key);
}

core::StatusOr<std::unique_ptr<SensorGraph>> SensorGraph::Create(
    bool simulate, const AppConfig& config, std::uint64_t seed, const std::string& firmware_elf,
    const core::Clock& clock, core::ChannelRegistry* registry,
    core::LatestChannel<autopilot::drive_command_t>* drive,
    core::LatestChannel<autopilot::drive_command_t>* control,
    const core::LatestChannel<autopilot::safety_status_t>* safety) {
  auto g = std::make_unique<Impl>();
  g->clock = &clock;
  g->control = control;
  auto site = sim::LoadSite(config.site_path);
  if (!site.ok()) return site.status();
  const GeoOriginDeg origin{site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m};

  if (simulate) {
    sim::SimulationOptions so = config.sim;
    so.seed = seed;
    std::unique_ptr<sim::MegaDevice> mega;
    if (!firmware_elf.empty()) {
      // The steering servo: 750 ticks per rad either side of 2048 (the firmware's default
      // calibration, as the built-in model).
      auto fw = sim::FirmwareMega::Create(firmware_elf, so.mega.max_speed_mps, 1.0 / 750.0);
      if (!fw.ok()) return fw.status();
      mega = std::move(fw).value();
    }
    auto simulation = sim::Simulation::Create(so, std::move(mega));
    if (!simulation.ok()) return simulation.status();
    g->simulation = std::move(simulation).value();
    g->events = so.events;
    g->lidar_rx = Bytes(registry, kLidarRx);
    g->lidar_tx = Bytes(registry, kLidarTx);
    g->gnss_rx = Bytes(registry, kGnssRx);
    auto* gnss_tx = Bytes(registry, kGnssTx);
    g->link_rx = Bytes(registry, kLinkRx);
    g->link_tx = Bytes(registry, kLinkTx);
    g->lidar_io = std::make_unique<ChannelByteIo>(g->lidar_rx, g->lidar_tx);
    g->gnss_io = std::make_unique<ChannelByteIo>(g->gnss_rx, gnss_tx);
    g->link_io = std::make_unique<ChannelByteIo>(g->link_rx, g->link_tx);
    g->truth = Logged<autopilot::sim_truth_t>(registry, kSimTruth);
    g->script = config.script;
    if (config.camera.frames()) {
      g->camera = config.camera;
      g->vehicle = config.vehicle;
      g->depth = &registry->AddLatest<perception::DepthFrame>(ChannelSpecOf(kDepthImage));
      const perception::PinholeCamera cam = DepthCameraOf(config.camera, config.vehicle);
      g->depth_model.width = cam.width;
      g->depth_model.height = cam.height;
      g->depth_model.fx_px = cam.fx_px;
      g->depth_model.fy_px = cam.fy_px;
      g->depth_model.cx_px = cam.cx_px;
      g->depth_model.cy_px = cam.cy_px;
      g->depth_every = std::max<std::int64_t>(1, std::llround(100.0 / config.camera.depth_rate_hz));
      g->depth_rng.seed(seed * 0x9E3779B97F4A7C15ULL + 11);
      std::uniform_real_distribution<double> light(config.camera.sim_brightness_min, 1.2);
      g->brightness = light(g->depth_rng);
    }
  } else {
    // The robot's devices. A device missing at start is not fatal: its source keeps retrying,
    // and the safety supervisor keeps the robot still while its channel is silent.
    const auto open = [&](std::unique_ptr<drivers::ByteSource> source, auto* typed) {
      const core::Status s = typed->Open();
      if (!s.ok()) g->notes.push_back(s.message() + " (retrying)");
      return std::make_unique<SourceByteIo>(std::move(source));
    };
    const auto serial = [&](const std::string& path, int baud, drivers::DtrAtOpen dtr) {
      drivers::SerialPortOptions o;
      o.path = path;
      o.baud = baud;
      o.dtr = dtr;
      auto port = std::make_unique<drivers::SerialPort>(o, clock);
      auto* raw = port.get();
      return open(std::move(port), raw);
    };
    // The X4's USB adapter powers the lidar's motor from DTR.
    g->lidar_io = serial(config.lidar.port, config.lidar.baud, drivers::DtrAtOpen::kAssert);
    g->link_io = serial(config.link.port, config.link.baud, drivers::DtrAtOpen::kUnchanged);
    if (config.gnss.kind == "tcp") {
      drivers::TcpClientOptions o;
      o.host = config.gnss.host;
      o.port = config.gnss.net_port;
      auto src = std::make_unique<drivers::TcpClientSource>(o, clock);
      auto* raw = src.get();
      g->gnss_io = open(std::move(src), raw);
    } else if (config.gnss.kind == "udp") {
      drivers::UdpSourceOptions o;
      o.port = config.gnss.net_port;
      auto src = std::make_unique<drivers::UdpSource>(o, clock);
      auto* raw = src.get();
      g->gnss_io = open(std::move(src), raw);
    } else {
      g->gnss_io = serial(config.gnss.port, config.gnss.baud, drivers::DtrAtOpen::kUnchanged);
    }
    if (config.camera.frames()) {
      auto camera = MakeCamera(config.camera);
      if (const core::Status s = camera->Open(clock.NowUs()); !s.ok())
        g->notes.push_back("camera " + s.message() + " (retrying)");
      g->camera_driver = std::make_unique<CameraDriver>(
          std::move(camera), config.camera.depth_rate_hz,
          &registry->AddLatest<perception::DepthFrame>(ChannelSpecOf(kDepthImage)),
          Logged<autopilot::driver_stats_t>(registry, kCameraStats));
    }
  }

  g->lidar = std::make_unique<LidarDriver>(
      g->lidar_io.get(), drivers::X4ParserOptions{}, drivers::X4ScanAssemblerOptions{},
      Logged<autopilot::scan_t>(registry, kScan),
      Logged<autopilot::driver_stats_t>(registry, kLidarStats));
  g->gnss = std::make_unique<GnssDriver>(g->gnss_io.get(), drivers::NmeaParserOptions{}, origin,
                                         Logged<autopilot::gnss_fix_t>(registry, kGnssFix),
                                         Logged<autopilot::driver_stats_t>(registry, kGnssStats));
  g->link = std::make_unique<LinkDriver>(g->link_io.get(), drive, safety,
                                         Logged<autopilot::imu_t>(registry, kImu),
                                         Logged<autopilot::mega_state_t>(registry, kMegaState),
                                         Logged<autopilot::driver_stats_t>(registry, kLinkStats));
  return std::unique_ptr<SensorGraph>(new SensorGraph(std::move(g)));
}

core::TaskStep SensorGraph::StepFor(const std::string& task) {
  Impl* g = impl_.get();
  if (task == kLidarTask) return [g](core::TaskContext& ctx) { g->lidar->Step(ctx); };
  if (task == kGnssTask) return [g](core::TaskContext& ctx) { g->gnss->Step(ctx); };
  if (task == kLinkTask) return [g](core::TaskContext& ctx) { g->link->Step(ctx); };
  if (task == kCameraTask && g->camera_driver)
    return [g](core::TaskContext& ctx) { g->camera_driver->Step(ctx); };
  if (task == kSimDevicesTask && g->simulation)
    return [g](core::TaskContext& ctx) { g->SimStep(ctx); };
  if (task == kSimScriptTask && g->simulation)
    return [g](core::TaskContext& ctx) { g->ScriptStep(ctx); };
  return {};
}

}  // namespace autopilot::app
