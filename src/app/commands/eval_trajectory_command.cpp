// `autopilot eval trajectory --log FILE`: the state estimate of a simulation log against its
// ground truth (ATE, RPE) and the raw GNSS error as the baseline.

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/estimation/trajectory_metrics.hpp"
#include "commands.hpp"

namespace autopilot::app {
using namespace autopilot::estimation;

namespace {

struct Args {
  std::string log;
  std::string csv;
  TrajectoryMetricsOptions options;
};

void PrintStats(const char* name, const ErrorStats& s, double scale, const char* unit) {
  std::printf("%-22s n=%-6lld rmse=%.3f mean=%.3f p50=%.3f p95=%.3f max=%.3f %s\n", name,
              static_cast<long long>(s.count), s.rmse * scale, s.mean * scale, s.p50 * scale,
              s.p95 * scale, s.max * scale, unit);
}

int Run(const Args& args) {
  auto logged = ReadLoggedTrajectories(args.log);
  if (!logged.ok()) {
    std::fprintf(stderr, "autopilot: %s\n", logged.status().ToString().c_str());
    return 2;
  }
  const LoggedTrajectories& t = logged.value();
  if (t.truth.empty()) {
    std::fprintf(stderr, "autopilot: %s has no SIM_TRUTH: only simulation logs have truth\n",
                 args.log.c_str());
    return 2;
  }
  if (t.estimate.empty()) {
    std::fprintf(stderr, "autopilot: %s has no POSE_ESTIMATE\n", args.log.c_str());
    return 2;
  }
  if (!args.csv.empty()) {
    std::FILE* f = std::fopen(args.csv.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "autopilot: cannot write %s\n", args.csv.c_str());
      return 2;
    }
    std::fprintf(f, "t_s,kind,x_m,y_m,yaw_rad,valid\n");
    const std::pair<const char*, const std::vector<PoseSample>*> tracks[] = {
        {"truth", &t.truth}, {"estimate", &t.estimate}, {"gnss", &t.fixes}};
    for (const auto& [kind, track] : tracks) {
      for (const PoseSample& p : *track) {
        std::fprintf(f, "%.6f,%s,%.4f,%.4f,%.5f,%d\n", core::ToSeconds(p.t_us), kind, p.x_m, p.y_m,
                     p.yaw_rad, p.valid ? 1 : 0);
      }
    }
    std::fclose(f);
  }
  const TrajectoryMetrics m = CompareTrajectories(t.estimate, t.truth, args.options);
  const ErrorStats gnss = CompareFixes(t.fixes, t.truth, args.options);
  const double deg = 180.0 / M_PI;
  std::printf("truth samples %lld, estimate not converged at %lld of them\n",
              static_cast<long long>(m.truth_samples), static_cast<long long>(m.invalid_estimates));
  PrintStats("ate position", m.ate_m, 1.0, "m");
  PrintStats("ate heading", m.ate_yaw_rad, deg, "deg");
  PrintStats("rpe translation", m.rpe_trans_m, 1.0, "m");
  PrintStats("rpe rotation", m.rpe_yaw_rad, deg, "deg");
  PrintStats("gnss fix position", gnss, 1.0, "m");
  std::printf("ate_m=%.4f ate_yaw_deg=%.4f rpe_trans_m=%.4f rpe_yaw_deg=%.4f gnss_m=%.4f\n",
              m.ate_m.rmse, m.ate_yaw_rad.rmse * deg, m.rpe_trans_m.rmse, m.rpe_yaw_rad.rmse * deg,
              gnss.rmse);
  return m.ate_m.count > 0 ? 0 : 1;
}

}  // namespace

void AddEvalTrajectoryCommand(const CommandContext& ctx) {
  auto args = std::make_shared<Args>();
  CLI::App* cmd = ctx.eval->add_subcommand(
      "trajectory",
      "The state estimate of a sim log against its ground truth: ATE, RPE and the raw GNSS error");
  cmd->add_option("--log", args->log, "LCM log of `autopilot sim` (POSE_ESTIMATE, SIM_TRUTH)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--csv", args->csv, "Also write the three trajectories to this CSV");
  cmd->add_option("--from", args->options.from_s, "Score from this sim time, s")
      ->capture_default_str();
  cmd->add_option("--to", args->options.to_s, "Score up to this sim time, s");
  cmd->add_option("--rpe-delta", args->options.rpe_delta_s, "RPE time step, s")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  OnRun(cmd, ctx, [args] { return Run(*args); });
}

}  // namespace autopilot::app
