// Prints query throughput of the campus World: rays, drivable points, footprints, sky
// visibility per second, single thread. Usage: sim_world_bench [site.toml]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  using autopilot::sim::World;
  const std::string site_path =
      argc > 1 ? argv[1] : std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml";
  auto site = autopilot::sim::LoadSite(site_path);
  if (!site.ok()) {
    std::fprintf(stderr, "%s\n", site.status().ToString().c_str());
    return 1;
  }
  const auto t_load = Clock::now();
  auto world = World::FromOsmFile(site->map_path, autopilot::sim::WorldOptionsFromSite(*site, 1));
  if (!world.ok()) {
    std::fprintf(stderr, "%s\n", world.status().ToString().c_str());
    return 1;
  }
  std::printf("load: %.1f ms, %d segments, %d solids, %d bins, %d pedestrians\n",
              1e3 * SecondsSince(t_load), world->stats().drivable_segments,
              static_cast<int>(world->solids().size()), world->stats().bins,
              world->stats().pedestrians);

  // Lidar-like poses: points along the drivable centrelines.
  std::vector<std::pair<double, double>> poses;
  for (const auto& seg : world->drivable_segments()) {
    for (double f = 0.1; f < 1.0; f += 0.2) {
      poses.emplace_back(seg.a.x_m + f * (seg.b.x_m - seg.a.x_m),
                         seg.a.y_m + f * (seg.b.y_m - seg.a.y_m));
    }
  }
  constexpr int kBeams = 720;  // one X4 revolution at 0.5 deg
  std::size_t rays = 0;
  std::size_t hits = 0;
  const auto t_rays = Clock::now();
  for (int rep = 0; rep < 3; ++rep) {
    for (const auto& [x, y] : poses) {
      for (int b = 0; b < kBeams; ++b) {
        const auto h = world->RayCast(x, y, 2.0 * M_PI * b / kBeams, 10.0);
        hits += h.hit ? 1u : 0u;
        ++rays;
      }
    }
  }
  const double ray_s = SecondsSince(t_rays);
  std::printf(
      "RayCast(10 m): %.2f M rays/s (%zu rays, %.1f %% returns); the lidar needs 0.035 M/s\n",
      static_cast<double>(rays) / ray_s * 1e-6, rays,
      100.0 * static_cast<double>(hits) / static_cast<double>(rays));

  std::size_t n = 0;
  std::size_t drivable = 0;
  const auto t_drv = Clock::now();
  const auto lo = world->bounds_min();
  const auto hi = world->bounds_max();
  for (double y = lo.y_m; y < hi.y_m; y += 0.5) {
    for (double x = lo.x_m; x < hi.x_m; x += 0.5) {
      drivable += world->IsDrivable(x, y) ? 1u : 0u;
      ++n;
    }
  }
  std::printf("IsDrivable: %.2f M queries/s (%.1f %% of the bounds drivable)\n",
              static_cast<double>(n) / SecondsSince(t_drv) * 1e-6,
              100.0 * static_cast<double>(drivable) / static_cast<double>(n));

  std::size_t collisions = 0;
  n = 0;
  const auto t_fp = Clock::now();
  for (const auto& [x, y] : poses) {
    for (int k = 0; k < 8; ++k) {
      collisions += world->FootprintCollides(x, y, k * M_PI / 4, 0.45, 0.34).collides ? 1u : 0u;
      ++n;
    }
  }
  std::printf("FootprintCollides: %.2f M queries/s (%zu of %zu collide)\n",
              static_cast<double>(n) / SecondsSince(t_fp) * 1e-6, collisions, n);

  double sky = 0.0;
  n = 0;
  const auto t_sky = Clock::now();
  for (std::size_t i = 0; i < poses.size(); i += 3) {
    sky += world->SkyVisibility(poses[i].first, poses[i].second);
    ++n;
  }
  std::printf("SkyVisibility: %.0f queries/s (mean %.3f over the ways)\n",
              static_cast<double>(n) / SecondsSince(t_sky), sky / static_cast<double>(n));

  const auto t_step = Clock::now();
  for (int i = 0; i < 10000; ++i) world->Step(0.01);
  std::printf("Step(10 ms), %d pedestrians: %.2f us per step\n", world->stats().pedestrians,
              1e6 * SecondsSince(t_step) / 10000);
  return 0;
}
