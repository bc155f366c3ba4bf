// Local costmap and local planner cost. Per YDLIDAR X4-like scan (720 beams, 10 m range, 5 cm
// voxels) along a drive through a campus-like yard: LocalCostmap::InsertScan against plain
// octomap::OcTree::insertPointCloud on the same scans (same rays: returns marked, no-returns
// cleared to 10 m), then Project() (2D projection + inflation of the 20 m window), and the
// 10 Hz costmap cycle against its 100 ms budget. Then LocalPlanner::Plan() for a free route, a
// slide around an obstacle and the OMPL fallback round a U. Prints p50/p99/max of the thread's
// CPU time per call; not a test: usage `costmap_bench [scans]`.

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>
#include <random>
#include <vector>

#include "autopilot/mapping/local_costmap.hpp"
#include "autopilot/planning/local_planner.hpp"
#include "bench_geometry.hpp"

namespace {

using autopilot::mapping::Costmap2d;
using autopilot::mapping::LidarScan;
using autopilot::mapping::LocalCostmap;
using autopilot::mapping::SensorPose2d;

constexpr double kMaxRange = 10.0;

using Seg = autopilot::bench::Segment;
struct Circle {
  double x, y, r;
};

// A 40 x 16 m yard: walls, building corners, parked boxes and trees (circles).
struct Yard {
  std::vector<Seg> segs = {{-20, -8, 20, -8},   {20, -8, 20, 8}, {20, 8, -20, 8}, {-20, 8, -20, -8},
                           {-12, 3, -6, 3},     {-6, 3, -6, 8},  {2, -8, 2, -4},  {2, -4, 8, -4},
                           {10, 2, 11, 2},      {11, 2, 11, 3},  {11, 3, 10, 3},  {10, 3, 10, 2},
                           {-3, -2.5, -2, -2.5}};
  std::vector<Circle> trees = {{-15, -4, 0.3}, {-9, -5, 0.25}, {-1, 4, 0.3}, {5, 5, 0.4},
                               {14, -3, 0.3},  {16, 4, 0.25},  {7, 0.5, 0.2}};

  double Cast(double x, double y, double a) const {
    const double dx = std::cos(a);
    const double dy = std::sin(a);
    double best = 1e9;
    for (const Seg& s : segs) {
      best = std::min(best, autopilot::bench::RayToSegmentM(x, y, dx, dy, s));
    }
    for (const Circle& c : trees) {
      const double fx = x - c.x;
      const double fy = y - c.y;
      const double b = fx * dx + fy * dy;
      const double disc = b * b - (fx * fx + fy * fy - c.r * c.r);
      if (disc < 0) continue;
      const double t = -b - std::sqrt(disc);
      if (t > 0) best = std::min(best, t);
    }
    return best;
  }
};

struct TimedScan {
  LidarScan scan;
  SensorPose2d pose;
};

std::vector<TimedScan> MakeScans(int n, std::mt19937_64* rng) {
  const Yard yard;
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> dropout(0.0, 1.0);
  std::vector<TimedScan> scans;
  for (int k = 0; k < n; ++k) {
    // Along y = 0 from x = -17 at 1 m/s, a scan every 1/7 s, with a gentle weave.
    const double x = -17.0 + std::fmod(k / 7.0, 34.0);
    const double y = 0.8 * std::sin(0.3 * x);
    const double yaw = std::atan(0.24 * std::cos(0.3 * x));
    TimedScan t;
    t.pose = {x, y, yaw, 0.2};
    for (int i = 0; i < 720; ++i) {
      const double a = -std::numbers::pi + i * std::numbers::pi / 360.0;
      double r = yard.Cast(x, y, yaw + a);
      if (r > kMaxRange || dropout(*rng) < 0.03) {
        r = 0.0;  // no return
      } else {
        r += noise(*rng);
      }
      t.scan.angles_rad.push_back(static_cast<float>(a));
      t.scan.ranges_m.push_back(static_cast<float>(r));
    }
    scans.push_back(std::move(t));
  }
  return scans;
}

// CPU time of this thread, us: unlike wall time, not inflated when other processes share the
// cores (the 2-vCPU build machine often runs at a load of 10).
double ThreadCpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

double Micros(double a_us, double b_us) { return b_us - a_us; }

struct Stats {
  double p50, p99, max;
};
Stats Print(const char* name, std::vector<double> us) {
  std::sort(us.begin(), us.end());
  const Stats s{us[us.size() / 2], us[std::min(us.size() - 1, us.size() * 99 / 100)], us.back()};
  std::printf("%-50s n=%5zu  p50 %8.3f ms  p99 %8.3f ms  max %8.3f ms (CPU)\n", name, us.size(),
              s.p50 / 1e3, s.p99 / 1e3, s.max / 1e3);
  return s;
}

// The baseline: plain OctoMap (what session 1's occupancy window did). No-return endpoints just past 10 m
// so insertPointCloud clears to max range and marks nothing.
void InsertPlain(octomap::OcTree* tree, const TimedScan& t) {
  octomap::Pointcloud cloud;
  cloud.reserve(t.scan.ranges_m.size());
  const auto z = static_cast<float>(t.pose.z_m);
  for (std::size_t i = 0; i < t.scan.ranges_m.size(); ++i) {
    double r = t.scan.ranges_m[i];
    if (!(r > 0.0) || r > kMaxRange) r = kMaxRange + 0.1;
    if (r < 0.12) continue;
    const double a = t.pose.yaw_rad + t.scan.angles_rad[i];
    cloud.push_back(static_cast<float>(t.pose.x_m + r * std::cos(a)),
                    static_cast<float>(t.pose.y_m + r * std::sin(a)), z);
  }
  tree->insertPointCloud(
      cloud, octomap::point3d(static_cast<float>(t.pose.x_m), static_cast<float>(t.pose.y_m), z),
      kMaxRange);
}

void BenchCostmap(int n) {
  std::mt19937_64 rng(7);
  const std::vector<TimedScan> scans = MakeScans(n, &rng);
  LocalCostmap::Options options;                // 20 m window, 5 cm
  options.no_return_clear_range_m = kMaxRange;  // the same rays as the baseline
  auto created = LocalCostmap::Create(options);
  if (!created.ok()) std::abort();
  LocalCostmap costmap = std::move(created).value();
  octomap::OcTree plain(options.resolution_m);

  std::vector<double> ours_us, plain_us, follow_us, project_us;
  for (int k = 0; k < n; ++k) {
    const TimedScan& t = scans[static_cast<std::size_t>(k)];
    auto t0 = ThreadCpuUs();
    const bool moved = costmap.Follow(t.pose.x_m, t.pose.y_m);
    auto t1 = ThreadCpuUs();
    if (!costmap.InsertScan(t.scan, t.pose).ok()) std::abort();
    auto t2 = ThreadCpuUs();
    InsertPlain(&plain, t);
    auto t3 = ThreadCpuUs();
    if (moved) follow_us.push_back(Micros(t0, t1));
    ours_us.push_back(Micros(t1, t2));
    plain_us.push_back(Micros(t2, t3));
    if (k % 7 < 5) {  // 10 Hz projections over 7 Hz scans: 10 of every 14 scans
      const auto p0 = ThreadCpuUs();
      const Costmap2d grid = costmap.Project(static_cast<autopilot::core::TimeUs>(k) * 142857);
      project_us.push_back(Micros(p0, ThreadCpuUs()));
      if (grid.cells.empty()) std::abort();
    }
  }
  std::printf(
      "costmap: %d scans of 720 beams (10 m, 5 cm voxels), 20 m window, %zu leaves in "
      "the window, %zu in the plain tree\n",
      n, costmap.NumLeafNodes(), plain.getNumLeafNodes());
  const Stats ours = Print("LocalCostmap::InsertScan", ours_us);
  const Stats base = Print("octomap::OcTree::insertPointCloud (baseline)", plain_us);
  std::printf("%-50s p50 %.2fx  p99 %.2fx faster\n", "ratio baseline / ours", base.p50 / ours.p50,
              base.p99 / ours.p99);
  const double follow_p99 =
      follow_us.empty() ? 0.0 : Print("LocalCostmap::Follow (window moved, crop)", follow_us).p99;
  const Stats proj = Print("LocalCostmap::Project (projection + inflation)", project_us);
  // One 100 ms cycle: 0.7 scans (7 Hz) inserted, one projection, one move of the window every
  // second (1 m at 1 m/s).
  const double cycle_p99_ms = (0.7 * ours.p99 + proj.p99 + 0.1 * follow_p99) / 1e3;
  std::printf(
      "10 Hz cycle (0.7 x insert p99 + project p99 + 0.1 x follow p99): %.2f ms of "
      "100 ms = %.1f %% of the budget on this CPU\n",
      cycle_p99_ms, cycle_p99_ms);
}

Costmap2d FreeGrid() {
  Costmap2d g;
  g.width = 400;
  g.height = 400;
  g.resolution_m = 0.05;
  g.origin_x_m = -5.0;
  g.origin_y_m = -10.0;
  g.cells.assign(400U * 400U, Costmap2d::kFree);
  return g;
}

void Box(Costmap2d* g, double x0, double y0, double x1, double y1) {
  for (int row = 0; row < g->height; ++row) {
    for (int col = 0; col < g->width; ++col) {
      const double x = g->CellCentreX(col);
      const double y = g->CellCentreY(row);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) {
        g->cells[static_cast<std::size_t>(row * g->width + col)] = Costmap2d::kLethal;
      }
    }
  }
}

void BenchPlanner(int runs) {
  using autopilot::planning::LocalPlanner;
  using autopilot::planning::PathPose;
  std::vector<Eigen::Vector2d> route;
  for (double x = -2.0; x <= 12.0 + 1e-9; x += 0.3) route.emplace_back(x, 0.0);
  LocalPlanner::Options options;
  options.ompl_max_iterations = 300;  // the OMPL case: bounded by iterations, cap 5 s
  options.ompl_time_budget_s = 5.0;
  options.look_ahead_m = 8.0;
  options.seed = 2;
  auto created = LocalPlanner::Create(options);
  if (!created.ok()) std::abort();
  const LocalPlanner planner = std::move(created).value();
  Costmap2d free_grid = FreeGrid();
  Costmap2d slide_grid = FreeGrid();
  Box(&slide_grid, 2.85, 0.1, 3.15, 0.4);
  Costmap2d u_grid = FreeGrid();
  Box(&u_grid, 4.0, -1.6, 4.2, 1.6);
  Box(&u_grid, 2.0, 1.4, 4.2, 1.6);
  Box(&u_grid, 2.0, -1.6, 4.2, -1.4);
  struct Case {
    const char* name;
    const Costmap2d* grid;
    int runs;
  };
  const Case cases[] = {
      {"LocalPlanner::Plan free route (400x400 costmap)", &free_grid, runs},
      {"LocalPlanner::Plan slide round a box", &slide_grid, runs},
      {"LocalPlanner::Plan OMPL round a U (300 RRT* iter.)", &u_grid, std::max(3, runs / 10)}};
  for (const Case& c : cases) {
    std::vector<double> us;
    const char* status = "";
    for (int i = 0; i < c.runs; ++i) {
      const auto t0 = ThreadCpuUs();
      const auto plan = planner.Plan(route, PathPose{0.0, 0.0, 0.0}, *c.grid);
      us.push_back(Micros(t0, ThreadCpuUs()));
      if (!plan.ok()) std::abort();
      status = LocalPlanStatusName(plan->status);
    }
    std::printf("[%s] ", status);
    Print(c.name, us);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::max(20, std::atoi(argv[1])) : 300;
  BenchCostmap(n);
  BenchPlanner(std::max(10, n / 10));
  return 0;
}
