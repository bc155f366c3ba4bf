// Route benchmark: map load, graph build (+ R-tree), snapping, and A* query time p50/p99/max on
// the campus map, the shared OSM extract (Monaco) and a real campus (Northwestern), against
// Dijkstra in the same process; the load + graph time and peak memory of each map in a child
// process of its own, against osmnx's graph_from_xml on the same file in the same run when
// ROUTE_BENCH_PYTHON names a Python with osmnx (bench/osmnx_baseline.py).
// Usage: route_bench [queries per map, default 2000]

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/mapping/router.hpp"

namespace {

using autopilot::mapping::CentreOf;
using autopilot::mapping::GeoOrigin;
using autopilot::mapping::LoadOsmFile;
using autopilot::mapping::RouteGraph;
using autopilot::mapping::Router;
using Clock = std::chrono::steady_clock;

double Us(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

struct Stats {
  double p50 = 0, p99 = 0, max = 0, mean = 0;
};

Stats Summarise(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.p50 = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  s.max = v.back();
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  return s;
}

void Print(const char* what, const Stats& s, const char* unit) {
  std::printf("  %-26s p50 %9.1f  p99 %9.1f  max %9.1f  mean %9.1f %s\n", what, s.p50, s.p99, s.max,
              s.mean, unit);
}

// Map load + graph build in a fresh child process: its wall time and peak resident memory.
void LoadInChild(const std::string& path, const autopilot::mapping::RouteProfile& profile,
                 double* ms, double* peak_mb) {
  *ms = -1;
  *peak_mb = -1;
  int fds[2];
  if (pipe(fds) != 0) return;
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    const auto t0 = Clock::now();
    auto map = LoadOsmFile(path);
    bool ok = map.ok();
    if (ok) {
      auto graph = RouteGraph::Build(*map, profile, CentreOf(*map));
      ok = graph.ok() && Router::Create(*graph, {}).ok();
    }
    const double t = Us(t0, Clock::now()) * 1e-3;
    if (ok && write(fds[1], &t, sizeof(t)) != static_cast<ssize_t>(sizeof(t))) ok = false;
    _exit(ok ? 0 : 1);
  }
  close(fds[1]);
  if (pid < 0) {
    close(fds[0]);
    return;
  }
  double t = -1;
  const bool got = read(fds[0], &t, sizeof(t)) == static_cast<ssize_t>(sizeof(t));
  close(fds[0]);
  int status = 0;
  struct rusage usage {};
  if (wait4(pid, &status, 0, &usage) == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0 &&
      got) {
    *ms = t;
    *peak_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;
  }
}

// osmnx's graph_from_xml on the same file (bench/osmnx_baseline.py prints "<seconds> <peak MB>").
bool Osmnx(const std::string& path, double* ms, double* peak_mb) {
  const char* python = std::getenv("ROUTE_BENCH_PYTHON");
  if (python == nullptr || *python == '\0') return false;
  const std::string cmd = std::string(python) + " " + AUTOPILOT_SOURCE_DIR +
                          "/bench/osmnx_baseline.py '" + path + "' 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return false;
  double seconds = -1, mb = -1;
  const int n = std::fscanf(p, "%lf %lf", &seconds, &mb);
  const int rc = pclose(p);
  if (n != 2 || rc != 0) return false;
  *ms = seconds * 1e3;
  *peak_mb = mb;
  return true;
}

void LoadFigures(const std::string& name, const std::string& path,
                 const autopilot::mapping::RouteProfile& profile) {
  std::vector<double> ms, mb;
  for (int i = 0; i < 3; ++i) {
    double t = 0, m = 0;
    LoadInChild(path, profile, &t, &m);
    if (t < 0) {
      std::printf("  %s: the child process failed\n", name.c_str());
      return;
    }
    ms.push_back(t);
    mb.push_back(m);
  }
  std::sort(ms.begin(), ms.end());
  std::sort(mb.begin(), mb.end());
  std::printf("  %-26s median of 3: %.0f ms, peak RSS %.0f MB (a fresh process each)\n",
              "load + graph, own process", ms[1], mb[1]);
  std::vector<double> ox_ms, ox_mb;
  for (int i = 0; i < 3; ++i) {
    double t = 0, m = 0;
    if (!Osmnx(path, &t, &m)) break;
    ox_ms.push_back(t);
    ox_mb.push_back(m);
  }
  if (ox_ms.size() < 3) {
    std::printf("  osmnx baseline: not run (ROUTE_BENCH_PYTHON: a Python with osmnx)\n");
    return;
  }
  std::sort(ox_ms.begin(), ox_ms.end());
  std::sort(ox_mb.begin(), ox_mb.end());
  std::printf("  %-26s median of 3: %.0f ms, peak RSS %.0f MB; this project %.1fx faster\n",
              "osmnx graph_from_xml", ox_ms[1], ox_mb[1], ox_ms[1] / ms[1]);
}

int Bench(const std::string& name, const std::string& path, const GeoOrigin* origin,
          const autopilot::mapping::RouteProfile& profile, int queries) {
  if (!std::filesystem::exists(path)) {
    std::printf("%s: %s absent, skipped\n", name.c_str(), path.c_str());
    return 0;
  }
  std::vector<double> load_ms, build_ms;
  for (int i = 0; i < 5; ++i) {
    const auto t0 = Clock::now();
    auto map = LoadOsmFile(path);
    const auto t1 = Clock::now();
    if (!map.ok()) {
      std::fprintf(stderr, "%s\n", map.status().ToString().c_str());
      return 1;
    }
    auto graph = RouteGraph::Build(*map, profile, origin ? *origin : CentreOf(*map));
    if (!graph.ok()) return 1;
    auto router = Router::Create(*graph, {});
    const auto t2 = Clock::now();
    if (!router.ok()) return 1;
    load_ms.push_back(Us(t0, t1) * 1e-3);
    build_ms.push_back(Us(t1, t2) * 1e-3);
  }
  auto map = LoadOsmFile(path);
  auto graph = RouteGraph::Build(*map, profile, origin ? *origin : CentreOf(*map));
  auto router = Router::Create(*graph, {});
  Router::Options corners_only;
  corners_only.waypoint_spacing_m = 1000.0;  // no densification: the search alone
  auto sparse = Router::Create(*graph, corners_only);
  double min_x = 1e18, max_x = -1e18, min_y = 1e18, max_y = -1e18;
  for (const auto& n : graph->nodes()) {
    min_x = std::min(min_x, n.x_m);
    max_x = std::max(max_x, n.x_m);
    min_y = std::min(min_y, n.y_m);
    max_y = std::max(max_y, n.y_m);
  }
  std::printf(
      "%s: %zu nodes, %zu ways in the file; graph %zu nodes, %zu edges (%d one-way), "
      "%zu components (largest %d nodes), %.0f m x %.0f m\n",
      name.c_str(), map->nodes.size(), map->ways.size(), graph->nodes().size(),
      graph->edges().size(), graph->stats().oneway_edges, graph->component_sizes().size(),
      graph->component_sizes().front(), max_x - min_x, max_y - min_y);
  Print("map load (libosmium)", Summarise(load_ms), "ms");
  Print("graph + R-tree build", Summarise(build_ms), "ms");
  LoadFigures(name, path, profile);

  std::mt19937 rng(1);
  std::uniform_real_distribution<double> ux(min_x, max_x), uy(min_y, max_y);
  std::vector<double> snap_us, astar_us, dijkstra_us, astar_settled, dijkstra_settled, length_m;
  std::vector<double> search_astar_us, search_dijkstra_us;
  int no_route = 0;
  while (static_cast<int>(astar_us.size()) < queries) {
    const double ax = ux(rng), ay = uy(rng), bx = ux(rng), by = uy(rng);
    const auto t0 = Clock::now();
    auto a = router->SnapXy(ax, ay);
    auto b = router->SnapXy(bx, by);
    const auto t1 = Clock::now();
    if (!a.ok() || !b.ok()) continue;
    snap_us.push_back(Us(t0, t1) * 0.5);
    const auto t2 = Clock::now();
    auto r = router->FindRoute(*a, *b, Router::Search::kAStar);
    const auto t3 = Clock::now();
    auto d = router->FindRoute(*a, *b, Router::Search::kDijkstra);
    const auto t4 = Clock::now();
    if (!r.ok()) {
      ++no_route;
      continue;
    }
    if (!d.ok() || std::abs(d->cost - r->cost) > 1e-9 * r->cost) {
      std::fprintf(stderr, "A* and Dijkstra disagree\n");
      return 1;
    }
    const auto t5 = Clock::now();
    auto sa = sparse->FindRoute(*a, *b, Router::Search::kAStar);
    const auto t6 = Clock::now();
    auto sd = sparse->FindRoute(*a, *b, Router::Search::kDijkstra);
    const auto t7 = Clock::now();
    if (!sa.ok() || !sd.ok()) return 1;
    search_astar_us.push_back(Us(t5, t6));
    search_dijkstra_us.push_back(Us(t6, t7));
    astar_us.push_back(Us(t2, t3));
    dijkstra_us.push_back(Us(t3, t4));
    astar_settled.push_back(r->settled_nodes);
    dijkstra_settled.push_back(d->settled_nodes);
    length_m.push_back(r->length_m);
  }
  Print("snap (per point)", Summarise(snap_us), "us");
  Print("A* search (corners only)", Summarise(search_astar_us), "us");
  Print("Dijkstra search (corners)", Summarise(search_dijkstra_us), "us");
  Print("A* query + densify 0.3 m", Summarise(astar_us), "us");
  Print("Dijkstra + densify 0.3 m", Summarise(dijkstra_us), "us");
  Print("A* settled nodes", Summarise(astar_settled), "");
  Print("Dijkstra settled nodes", Summarise(dijkstra_settled), "");
  Print("route length", Summarise(length_m), "m");
  const Stats sa = Summarise(search_astar_us), sd = Summarise(search_dijkstra_us);
  std::printf(
      "  %d queries (+%d pairs without a route); A*/Dijkstra search time p50 %.2f, "
      "mean %.2f\n\n",
      queries, no_route, sa.p50 / sd.p50, sa.mean / sd.mean);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int queries = argc > 1 ? std::max(10, std::atoi(argv[1])) : 2000;
  const std::string src = AUTOPILOT_SOURCE_DIR;
  const GeoOrigin campus{47.25, 8.0, 480.0};  // maps/campus/site.toml
  const autopilot::mapping::RouteProfile robot;
  autopilot::mapping::RouteProfile city;  // the bigger streets' pavements too
  city.highways.push_back({"tertiary", 1.5, 1.8, false});
  city.highways.push_back({"secondary", 1.5, 2.0, false});
  city.highways.push_back({"primary", 1.5, 2.2, false});
  int rc = Bench("campus", src + "/maps/campus/campus.osm", &campus, robot, queries);
  const std::string monaco = src + "/../shared/data/osm/monaco.osm";
  rc |= Bench("monaco (default profile)", monaco, nullptr, robot, queries);
  rc |= Bench("monaco (city profile)", monaco, nullptr, city, queries);
  rc |= Bench("northwestern (city profile)", src + "/../shared/data/osm/northwestern-evanston.osm",
              nullptr, city, queries);
  return rc;
}
