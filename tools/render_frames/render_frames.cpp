// render_frames: colour frames of the simulated campus with their CamVid-style labels, in
// CamVid's folder layout (train/, trainannot/, val/, valannot/; same file name for a frame and
// its label), so tools/train_enet and `autopilot eval segmentation` read them as they read
// CamVid.
//
//   render_frames --site maps/campus/site.toml --out train/rendered --count 600 --seed 1
//
// Each frame is the Astra's view from a random pose on the drivable surface: a random point of
// a random way (weighted by length), up to 0.7 of the half width off the centreline, heading
// along the way (either direction) +-35 deg, the camera 0.25-0.35 m up and pitched 10-18 deg
// down; pedestrians at a random time; light 0.55-1.2 with 2 DN of pixel noise. A frame of
// nothing but sky or wall (under 5 % drivable) is drawn again. Every fifth frame goes to val.
// Deterministic for a seed.

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"

namespace fs = std::filesystem;
namespace sim = autopilot::sim;

namespace {

struct Args {
  std::string site = "maps/campus/site.toml";
  std::string out = "train/rendered";
  int count = 600;
  int width = 480;
  int height = 360;
  double fx_px = 427.5;  // the Astra's 570 px at 640 wide, scaled to 480
  std::uint64_t seed = 1;
  int val_every = 5;
};

int Run(const Args& a) {
  auto site = sim::LoadSite(a.site);
  if (!site.ok()) {
    std::cerr << "render_frames: " << site.status().ToString() << "\n";
    return 2;
  }
  auto world = sim::World::FromOsmFile(site->map_path, sim::WorldOptionsFromSite(*site, a.seed));
  if (!world.ok()) {
    std::cerr << "render_frames: " << world.status().ToString() << "\n";
    return 2;
  }
  const auto& segs = world->drivable_segments();
  std::vector<double> lengths;
  for (const auto& s : segs) lengths.push_back(std::hypot(s.b.x_m - s.a.x_m, s.b.y_m - s.a.y_m));
  if (segs.empty()) {
    std::cerr << "render_frames: the site has no drivable way\n";
    return 2;
  }
  for (const char* d : {"train", "trainannot", "val", "valannot"}) {
    fs::create_directories(fs::path(a.out) / d);
  }
  sim::DepthCameraModel cam;
  cam.width = a.width;
  cam.height = a.height;
  cam.fx_px = cam.fy_px = a.fx_px;
  cam.cx_px = 0.5 * (a.width - 1);
  cam.cy_px = 0.5 * (a.height - 1);

  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::discrete_distribution<std::size_t> pick(lengths.begin(), lengths.end());
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  int written = 0;
  int redrawn = 0;
  double time_s = 0.0;
  while (written < a.count) {
    const auto& s = segs[pick(rng)];
    const double f = u01(rng);
    const double dx = s.b.x_m - s.a.x_m, dy = s.b.y_m - s.a.y_m;
    const double len = std::hypot(dx, dy);
    const double lateral = (2.0 * u01(rng) - 1.0) * 0.7 * s.half_width_m;
    sim::DepthCameraPose pose;
    pose.x_m = s.a.x_m + f * dx - lateral * dy / len;
    pose.y_m = s.a.y_m + f * dy + lateral * dx / len;
    pose.yaw_rad = std::atan2(dy, dx) + (u01(rng) < 0.5 ? 0.0 : 180.0 * kDeg) +
                   (2.0 * u01(rng) - 1.0) * 35.0 * kDeg;
    pose.z_m = 0.25 + 0.1 * u01(rng);
    pose.pitch_rad = (10.0 + 8.0 * u01(rng)) * kDeg;
    const double step = 20.0 * u01(rng);
    world->Step(step);
    time_s += step;
    const double brightness = 0.55 + 0.65 * u01(rng);
    const sim::RgbdImage img = sim::RenderRgbd(*world, pose, cam, brightness, &rng, 2.0);
    const cv::Mat label(img.height, img.width, CV_8UC1,
                        const_cast<std::uint8_t*>(img.label.data()));
    if (cv::countNonZero(label == 3) < 0.05 * img.width * img.height) {
      ++redrawn;
      continue;
    }
    const cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.rgb.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    const bool val = a.val_every > 0 && written % a.val_every == a.val_every - 1;
    char name[64];
    std::snprintf(name, sizeof name, "sim_%05d.png", written);
    const fs::path dir(a.out);
    if (!cv::imwrite((dir / (val ? "val" : "train") / name).string(), bgr) ||
        !cv::imwrite((dir / (val ? "valannot" : "trainannot") / name).string(), label)) {
      std::cerr << "render_frames: cannot write " << (dir / name) << "\n";
      return 1;
    }
    ++written;
  }
  std::cerr << "render_frames: " << written << " frames (" << redrawn
            << " redrawn: under 5 % drivable) in " << a.out << ", " << time_s
            << " s of pedestrian time\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  CLI::App app{"Render labelled camera frames of the simulated site (CamVid layout)"};
  app.add_option("--site", a.site, "Site settings (site.toml)")->check(CLI::ExistingFile);
  app.add_option("--out", a.out, "Output folder: train/, trainannot/, val/, valannot/");
  app.add_option("--count", a.count, "Frames")->check(CLI::Range(1, 1000000));
  app.add_option("--width", a.width, "px")->check(CLI::Range(16, 4096));
  app.add_option("--height", a.height, "px")->check(CLI::Range(16, 4096));
  app.add_option("--fx", a.fx_px, "Focal length, px")->check(CLI::PositiveNumber);
  app.add_option("--seed", a.seed, "Seed of the world's obstacles and of every pose");
  app.add_option("--val-every", a.val_every, "Every k-th frame to val/; 0: none")
      ->check(CLI::Range(0, 1000));
  CLI11_PARSE(app, argc, argv);
  return Run(a);
}
