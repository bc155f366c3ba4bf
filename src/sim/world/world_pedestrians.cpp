// Pedestrians walk the graph of the drivable ways: along an edge at a fixed fraction of its half
// width on their side, and at each node they may cross the way to its other side, pause, and
// then take a random edge onward (back only at a dead end). Every choice comes from the walker's
// own generator when a leg ends, so the path does not depend on how time was stepped.

#include <algorithm>
#include <cmath>

#include "world_static.hpp"

namespace autopilot::sim {
namespace {

constexpr double kMinLegS = 1e-3;           // no zero-length legs: time always advances
constexpr double kPauseProbability = 0.15;  // after arriving at a node
constexpr int kMaxLegsPerStep = 1'000'000;  // bounds one Step whatever dt and the map

Point2 Offset(const World::Static& s, const World::Walker& w, int vertex, Point2 dir) {
  const WalkEdge& e = s.walk_edges[static_cast<std::size_t>(w.edge)];
  const Point2 normal{-dir.y_m, dir.x_m};
  return Add(s.walk_vertices[static_cast<std::size_t>(vertex)].p,
             Scale(normal, w.side * w.lateral_fraction * e.half_width_m));
}

Point2 Direction(const World::Static& s, int from, int to) {
  const Point2 d = Sub(s.walk_vertices[static_cast<std::size_t>(to)].p,
                       s.walk_vertices[static_cast<std::size_t>(from)].p);
  const double n = Norm(d);
  return n > 0.0 ? Scale(d, 1.0 / n) : Point2{1.0, 0.0};
}

void StartLeg(World::Walker* w, Point2 from, Point2 to, double duration_s) {
  w->leg_start = from;
  w->leg_end = to;
  w->leg_duration_s = std::max(duration_s, kMinLegS);
}

void StartWalk(const World::Static& s, World::Walker* w, Point2 here) {
  const WalkVertex& v = s.walk_vertices[static_cast<std::size_t>(w->to_vertex)];
  int next = w->edge;
  if (v.edges.size() > 1) {
    const auto pick = static_cast<std::size_t>(w->rng.Next() % (v.edges.size() - 1));
    std::size_t seen = 0;
    for (int e : v.edges) {
      if (e == w->edge) continue;
      if (seen++ == pick) next = e;
    }
  }
  const WalkEdge& e = s.walk_edges[static_cast<std::size_t>(next)];
  w->edge = next;
  w->from_vertex = w->to_vertex;
  w->to_vertex = e.v0 == w->from_vertex ? e.v1 : e.v0;
  const Point2 target = Offset(s, *w, w->to_vertex, Direction(s, w->from_vertex, w->to_vertex));
  w->phase = World::Walker::Phase::kWalk;
  StartLeg(w, here, target, Norm(Sub(target, here)) / w->speed_mps);
}

void NextLeg(const World::Static& s, World::Walker* w) {
  const Point2 here = w->leg_end;
  const World::Options& o = s.options;
  if (w->phase == World::Walker::Phase::kDetour) {
    // Beside the circle, past it, then the rest of the interrupted leg (still a detour, so that
    // the pass radius holds while it leaves); at its end the leg's own phase decides what next.
    if (w->detour_left > 0) {
      const Point2 to = w->detour_left == 2 ? w->detour_to : w->resume_to;
      --w->detour_left;
      StartLeg(w, here, to, Norm(Sub(to, here)) / w->speed_mps);
      return;
    }
    w->phase = w->resume_phase;
  }
  if (w->phase == World::Walker::Phase::kWalk) {
    const WalkEdge& e = s.walk_edges[static_cast<std::size_t>(w->edge)];
    if (2.0 * e.half_width_m >= o.pedestrian_cross_min_width_m &&
        w->rng.Bernoulli(o.pedestrian_cross_probability)) {
      w->side = -w->side;
      const Point2 target = Offset(s, *w, w->to_vertex, Direction(s, w->from_vertex, w->to_vertex));
      w->phase = World::Walker::Phase::kCross;
      StartLeg(w, here, target, Norm(Sub(target, here)) / w->speed_mps);
      return;
    }
  }
  if (w->phase != World::Walker::Phase::kPause && o.pedestrian_max_pause_s > 0.0 &&
      w->rng.Bernoulli(kPauseProbability)) {
    w->phase = World::Walker::Phase::kPause;
    StartLeg(w, here, here, w->rng.Uniform(0.0, o.pedestrian_max_pause_s));
    return;
  }
  StartWalk(s, w, here);
}

}  // namespace

Point2 World::Walker::Position() const {
  const double f = std::clamp(leg_elapsed_s / leg_duration_s, 0.0, 1.0);
  return Add(leg_start, Scale(Sub(leg_end, leg_start), f));
}

std::vector<World::Walker> SpawnWalkers(const World::Static& s) {
  std::vector<World::Walker> walkers;
  if (s.walk_edges.empty()) return walkers;
  const World::Options& o = s.options;
  Rng spawn(o.seed ^ 0x7065646573747269ULL);
  const double total_m = s.walk_edge_cumulative_m.back();
  for (int i = 0; i < o.pedestrians; ++i) {
    World::Walker w;
    w.rng = Rng(spawn.Next());
    w.speed_mps = w.rng.Uniform(o.pedestrian_min_speed_mps, o.pedestrian_max_speed_mps);
    w.lateral_fraction = w.rng.Uniform(0.2, 0.9);
    w.side = w.rng.Bernoulli(0.5) ? 1 : -1;
    const double at_m = w.rng.Uniform() * total_m;
    const auto it =
        std::upper_bound(s.walk_edge_cumulative_m.begin(), s.walk_edge_cumulative_m.end(), at_m);
    w.edge = static_cast<int>(std::min(
        static_cast<std::size_t>(it - s.walk_edge_cumulative_m.begin()), s.walk_edges.size() - 1));
    const WalkEdge& e = s.walk_edges[static_cast<std::size_t>(w.edge)];
    const bool forward = w.rng.Bernoulli(0.5);
    w.from_vertex = forward ? e.v0 : e.v1;
    w.to_vertex = forward ? e.v1 : e.v0;
    const Point2 dir = Direction(s, w.from_vertex, w.to_vertex);
    const Point2 a = s.walk_vertices[static_cast<std::size_t>(w.from_vertex)].p;
    const Point2 normal{-dir.y_m, dir.x_m};
    const Point2 here = Add(Add(a, Scale(dir, w.rng.Uniform() * e.length_m)),
                            Scale(normal, w.side * w.lateral_fraction * e.half_width_m));
    const Point2 target = Offset(s, w, w.to_vertex, dir);
    w.phase = World::Walker::Phase::kWalk;
    StartLeg(&w, here, target, Norm(Sub(target, here)) / w.speed_mps);
    walkers.push_back(w);
  }
  return walkers;
}

// Two waypoints abreast of the circle's near and far sides, kWide x its radius out on the
// walker's side: the legs here -> near -> far -> on clear the circle as long as the walker starts
// at least ~1.2 radii from its centre (the keep-out's yield radius is wider than the pass one).
void StartDetour(Point2 centre, double radius_m, World::Walker* w) {
  constexpr double kWide = 1.15;
  const Point2 here = w->Position();
  if (w->phase != World::Walker::Phase::kDetour) {
    w->resume_to = w->leg_end;
    w->resume_phase = w->phase;
  }
  Point2 u = Sub(w->resume_to, here);
  if (Norm(u) < 1e-6) u = Sub(centre, here);
  const double nu = Norm(u);
  u = nu > 1e-9 ? Scale(u, 1.0 / nu) : Point2{1.0, 0.0};
  const Point2 n{-u.y_m, u.x_m};
  const Point2 rel = Sub(here, centre);
  const double b = rel.x_m * n.x_m + rel.y_m * n.y_m;
  const double side = std::abs(b) > 0.05 ? (b > 0 ? 1.0 : -1.0) : static_cast<double>(w->side);
  const double out = kWide * radius_m;
  const Point2 abreast = Add(centre, Scale(n, side * out));
  const Point2 near = Add(abreast, Scale(u, -0.5 * out));
  w->detour_to = Add(abreast, Scale(u, 0.5 * out));
  // Going to where the circle stands (the robot waits on the walker's node or at its door):
  // that leg ends past it instead, or the walker would circle it for as long as it stays.
  if (Norm(Sub(w->resume_to, centre)) < out) w->resume_to = w->detour_to;
  w->detour_left = 2;
  w->phase = World::Walker::Phase::kDetour;
  w->leg_elapsed_s = 0.0;
  StartLeg(w, here, near, Norm(Sub(near, here)) / w->speed_mps);
}

void AdvanceWalker(const World::Static& s, double dt_s, World::Walker* w) {
  w->leg_elapsed_s += dt_s;
  int legs = 0;
  while (w->leg_elapsed_s >= w->leg_duration_s && legs++ < kMaxLegsPerStep) {
    w->leg_elapsed_s -= w->leg_duration_s;
    NextLeg(s, w);
  }
  w->leg_elapsed_s = std::min(w->leg_elapsed_s, w->leg_duration_s);
}

}  // namespace autopilot::sim
