#pragma once
// `autopilot sim --campaign N [--fault KIND] [--result F]`: the campaign's missions, one after
// the other, each a fresh pilot on its own virtual clock, each judged by the truth against its
// fault's expected outcome (sim::Judge). One text line per mission on stdout and, with --result,
// one JSON object per line in F (what tools/campaign.py reads).

#include <string>

#include "autopilot.hpp"

namespace autopilot::app {

struct CampaignRun {
  int count = 0;       // missions planned
  int only = -1;       // >= 0: run this one alone (the same world, seed, obstacles and fault)
  std::string fault = "none";  // a sim::FaultKinds() name
  std::string result_path;     // "" = none; appended to
  double tolerance_m = 1.0;    // arrived / returned within this of the place, by the truth
  // Each line ends with the fault and the verdict, and the exit status is the verdicts' (else
  // 0 only when every mission arrived without a collision).
  bool judge_in_line = false;
};

// 0: every mission as expected; 1: some not; 2: bad arguments or a campaign that cannot be
// planned.
int RunCampaign(const LaunchOptions& base, const CampaignRun& run);

// The fault table, as `autopilot sim --faults` prints it (Markdown).
std::string FaultTableMarkdown();

}  // namespace autopilot::app
