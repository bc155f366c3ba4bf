// `autopilot eval landmarks` and `autopilot eval icp`: estimators on datasets, error figures;
// `autopilot map build`: a lidar map from a logged drive.

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "autopilot/config/app_config.hpp"
#include "autopilot/estimation/carmen_eval.hpp"
#include "autopilot/estimation/landmark_eval.hpp"
#include "autopilot/estimation/log_map.hpp"
#include "commands.hpp"
#include "data_paths.hpp"
#include "task_table.hpp"

namespace autopilot::app {

void AddEvalEstimationCommands(const CommandContext& ctx) {
  struct LandmarkArgs {
    std::string dir;
    std::string out;
  };
  auto lm = std::make_shared<LandmarkArgs>();
  CLI::App* landmarks = ctx.eval->add_subcommand(
      "landmarks",
      "The thesis's landmark EKF on a dataset folder (range/bearing to known landmarks)");
  landmarks
      ->add_option("--dir", lm->dir,
                   "Dataset folder (inputs_measurements.csv, landmarks.csv, params.csv)")
      ->required()
      ->check(CLI::ExistingDirectory);
  landmarks->add_option("--out", lm->out, "Write the estimate to this CSV");
  OnRun(landmarks, ctx, [lm] { return estimation::EvalLandmarks(lm->dir, lm->out, std::cout); });

  struct IcpArgs {
    std::string log;
    std::string relations;
    estimation::EvalIcpOptions options;
  };
  auto icp_args = std::make_shared<IcpArgs>();
  CLI::App* icp = ctx.eval->add_subcommand(
      "icp", "ICP odometry on a CARMEN log against its relation file (Kuemmerle 2009)");
  icp->add_option("--carmen", icp_args->log, "CARMEN log (FLASER lines)")
      ->required()
      ->check(CLI::ExistingFile);
  icp->add_option("--relations", icp_args->relations, "Relations file (t1 t2 x y z roll pitch yaw)")
      ->required()
      ->check(CLI::ExistingFile);
  icp->add_option("--max-scans", icp_args->options.max_scans, "Use only the first N scans; 0 = all")
      ->check(CLI::NonNegativeNumber);
  icp->add_option("--mode", icp_args->options.mode,
                  "odometry: scan-to-map; slam: that with loop closures and a pose graph; "
                  "scan-to-scan: each scan to the previous (baseline)")
      ->check(CLI::IsMember({"odometry", "slam", "scan-to-scan"}));
  icp->add_option("--trajectory", icp_args->options.trajectory_out,
                  "Write the estimated laser poses here (t x y yaw per line)");
  OnRun(icp, ctx, [icp_args] {
    return estimation::EvalIcpCarmen(icp_args->log, icp_args->relations, std::cout,
                                     icp_args->options);
  });

  struct MapArgs {
    std::string log;
    std::string lcm_log;
    std::string config = DataPath("config/robot.toml");
    std::string out;
    estimation::CarmenMapOptions options;
  };
  auto map_args = std::make_shared<MapArgs>();
  CLI::App* map = ctx.app->add_subcommand("map", "Build a site's lidar map from a logged drive");
  map->require_subcommand(1);
  CLI::App* build = map->add_subcommand(
      "build",
      "Lidar SLAM over a log; write an occupancy grid (map.pgm + map.yaml, map_server layout) "
      "and the trajectory");
  CLI::Option* carmen = build->add_option("--carmen", map_args->log, "CARMEN log (FLASER lines)")
                            ->check(CLI::ExistingFile);
  CLI::Option* lcm_log =
      build->add_option("--log", map_args->lcm_log,
                        "The robot's LCM log (SCAN, POSE_ESTIMATE): a map in the site's ENU frame")
          ->check(CLI::ExistingFile);
  carmen->excludes(lcm_log);
  lcm_log->excludes(carmen);
  build->add_option("--out", map_args->out, "Folder to write (made if missing)")->required();
  build->add_option("--config", map_args->config,
                    "With --log: the robot's config, for its [vehicle] lidar_x_m")
      ->capture_default_str();
  build->add_option("--resolution", map_args->options.resolution_m, "Cell edge, m")
      ->check(CLI::Range(0.005, 10.0));
  build->add_option("--mode", map_args->options.mode,
                    "slam: optimised poses; odometry: the odometry's own (no loop closure)")
      ->check(CLI::IsMember({"slam", "odometry"}));
  OnRun(build, ctx, [map_args] {
    std::error_code ec;
    std::filesystem::create_directories(map_args->out, ec);
    if (ec) {
      std::fprintf(stderr, "autopilot: map build: cannot make %s: %s\n", map_args->out.c_str(),
                   ec.message().c_str());
      return 1;
    }
    if (!map_args->lcm_log.empty()) {
      auto config = config::LoadAppConfig(map_args->config, TaskSpecs());
      if (!config.ok()) {
        std::fprintf(stderr, "autopilot: map build: %s\n", config.status().ToString().c_str());
        return 2;
      }
      estimation::LogMapOptions o;
      o.resolution_m = map_args->options.resolution_m;
      o.lidar_x_m = config->vehicle.lidar_x_m;
      return estimation::BuildLogMap(map_args->lcm_log, map_args->out, std::cout, o);
    }
    if (map_args->log.empty()) {
      std::fprintf(stderr, "autopilot: map build: give --carmen LOG.clf or --log LOG.lcm\n");
      return 2;
    }
    return estimation::BuildCarmenMap(map_args->log, map_args->out, std::cout, map_args->options);
  });
}

}  // namespace autopilot::app
