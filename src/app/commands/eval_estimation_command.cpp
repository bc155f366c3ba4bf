// `autopilot eval landmarks` and `autopilot eval icp`: estimators on datasets, error figures.

#include <iostream>
#include <memory>
#include <string>

#include "autopilot/estimation/carmen_eval.hpp"
#include "autopilot/estimation/landmark_eval.hpp"
#include "commands.hpp"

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
    int max_scans = 0;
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
  icp->add_option("--max-scans", icp_args->max_scans, "Use only the first N scans; 0 = all")
      ->check(CLI::NonNegativeNumber);
  OnRun(icp, ctx, [icp_args] {
    return estimation::EvalIcpCarmen(icp_args->log, icp_args->relations, std::cout,
                                     icp_args->max_scans);
  });
}

}  // namespace autopilot::app
