#include "campaign.hpp"

#include <json/json.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>

#include "autopilot/config/app_config.hpp"
#include "autopilot/sim/campaign.hpp"
#include "autopilot/sim/faults.hpp"
#include "autopilot/sim/site.hpp"
#include "task_table.hpp"

namespace autopilot::app {
namespace {

// A shell word: bare when it is safe, else single-quoted.
std::string Quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789@%+=:,./_-") == std::string::npos) {
    return s;
  }
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The command that runs mission `index` alone, as it ran here.
std::string RerunCommand(const LaunchOptions& base, const CampaignRun& run, int index) {
  std::string c = "autopilot sim --config " + Quote(base.config_path);
  if (!base.site_path.empty()) c += " --site " + Quote(base.site_path);
  c += " --seed " + std::to_string(base.seed) + " --campaign " + std::to_string(run.count) +
       " --campaign-only " + std::to_string(index) + " --fault " + run.fault +
       " --speed 0 --lcm-url ''";
  return c;
}

}  // namespace

std::string FaultTableMarkdown() {
  std::string out = "| fault | injects | expected |\n|---|---|---|\n";
  for (const sim::FaultKindInfo& f : sim::FaultKinds()) {
    out += std::string("| `") + f.name + "` | " + f.injects + " | " +
           sim::ExpectedName(f.expected) + " |\n";
  }
  return out;
}

int RunCampaign(const LaunchOptions& base, const CampaignRun& run) {
  const std::optional<sim::FaultKind> kind = sim::FaultKindNamed(run.fault);
  if (!kind) {
    std::fprintf(stderr, "autopilot: --fault %s: not a fault (autopilot sim --faults lists them)\n",
                 run.fault.c_str());
    return 2;
  }
  const sim::FaultKindInfo& info = sim::InfoOf(*kind);
  auto config = config::LoadAppConfig(base.config_path, TaskSpecs());
  if (!config.ok()) {
    std::fprintf(stderr, "autopilot: %s\n", config.status().ToString().c_str());
    return 2;
  }
  const std::string site_path = base.site_path.empty() ? config->site_path : base.site_path;
  auto missions = sim::PlanCampaign(site_path, config->campaign, run.count,
                                    static_cast<std::uint64_t>(base.seed), *kind);
  if (!missions.ok()) {
    std::fprintf(stderr, "autopilot: campaign: %s\n", missions.status().ToString().c_str());
    return 2;
  }
  auto site = sim::LoadSite(site_path);  // PlanCampaign read it: it loads
  const std::string site_name = site.ok() ? site->name : site_path;
  std::ofstream results;
  if (!run.result_path.empty()) {
    results.open(run.result_path, std::ios::app);
    if (!results) {
      std::fprintf(stderr, "autopilot: --result %s: cannot open for writing\n",
                   run.result_path.c_str());
      return 2;
    }
  }
  Json::StreamWriterBuilder writer;
  writer["indentation"] = "";
  int as_expected = 0;
  int arrived = 0;
  int collisions = 0;
  int ran = 0;
  for (int i = 0; i < run.count; ++i) {
    if (run.only >= 0 && i != run.only) continue;
    ++ran;
    const sim::CampaignMission& m = (*missions)[static_cast<std::size_t>(i)];
    LaunchOptions launch = base;
    launch.seed = base.seed * 1000 + i;
    launch.goal = m.goal_place;
    launch.start_place = m.start_place;
    launch.placed_boxes = m.boxes;
    if (m.fault.car) launch.placed_boxes.push_back(*m.fault.car);
    launch.gnss_outage_from_s = m.gnss_outage_from_s;
    launch.gnss_outage_for_s = m.gnss_outage_for_s;
    launch.fault = m.fault;
    launch.mission_timeout_s = std::max(config->campaign.mission_timeout_s,
                                        config->campaign.timeout_per_route_m_s * m.route_length_m);
    launch.timeout_per_route_m_s = config->campaign.timeout_per_route_m_s;
    if (!base.log_path.empty()) launch.log_path = base.log_path + "." + std::to_string(i);
    if (!base.mcap_path.empty()) launch.mcap_path = base.mcap_path + "." + std::to_string(i);
    if (!base.report_png.empty())
      launch.report_png = base.report_png + "." + std::to_string(i) + ".png";
    const auto wall_start = std::chrono::steady_clock::now();
    const std::clock_t cpu_start = std::clock();
    auto pilot = Autopilot::Create(launch);
    planning::MissionSummary s;
    std::vector<std::pair<core::TaskSpec, core::TaskStatsSnapshot>> tasks;
    if (!pilot.ok()) {
      s.line = "mission=failed reason=\"" + pilot.status().ToString() + "\"";
      s.reason = pilot.status().ToString();
    } else if (const RunSummary r = (*pilot)->Run(); r.mission) {
      s = *r.mission;
      tasks = r.tasks;
    } else {
      s.line = "mission=failed reason=\"no mission summary\"";
      s.reason = "no mission summary";
    }
    pilot = core::InternalError("done");  // the pilot's threads end before the next starts
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    const double cpu_s = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    sim::MissionOutcome outcome;
    outcome.mission = s.arrived ? "arrived" : s.returned ? "returned" : "failed";
    outcome.reason = s.reason;
    outcome.goal_error_m = s.goal_error_m;
    outcome.collisions = s.collisions;
    const sim::Verdict v = sim::Judge(info.expected, outcome, run.tolerance_m);
    as_expected += v.as_expected ? 1 : 0;
    collisions += s.collisions;
    arrived += s.arrived ? 1 : 0;
    std::string judged;
    if (run.judge_in_line) {
      judged = std::string(" fault=") + info.name +
               (v.as_expected ? " as_expected" : " not_expected=\"" + v.cause + "\"");
    }
    std::printf("%d start=\"%s\" goal=\"%s\" route_m=%.1f boxes=%zu %s%s\n", i,
                m.start_place.c_str(), m.goal_place.c_str(), m.route_length_m, m.boxes.size(),
                s.line.c_str(), judged.c_str());
    std::fflush(stdout);
    if (!results.is_open()) continue;
    Json::Value j;
    j["site"] = site_name;
    j["seed"] = static_cast<Json::Int64>(base.seed);
    j["mission"] = i;
    j["start"] = m.start_place;
    j["goal"] = m.goal_place;
    j["route_m"] = m.route_length_m;
    j["fault"] = info.name;
    j["fault_at_s"] = m.fault.at_s;
    j["expected"] = sim::ExpectedName(info.expected);
    j["outcome"] = outcome.mission;
    j["reason"] = s.reason;
    j["goal_error_m"] = s.goal_error_m;
    j["collisions"] = s.collisions;
    j["time_s"] = s.time_s;
    j["distance_m"] = s.distance_m;
    j["min_clearance_m"] = s.min_clearance_m;
    j["as_expected"] = v.as_expected;
    j["cause"] = v.cause;
    j["cause_class"] = v.cause_class;
    j["position_error_p50_m"] = s.Percentile(0.5);
    j["position_error_p99_m"] = s.Percentile(0.99);
    j["position_error_max_m"] = s.position_error_max_m;
    Json::Value hist(Json::arrayValue);
    for (std::int64_t c : s.position_error_histogram) hist.append(static_cast<Json::Int64>(c));
    j["position_error_histogram"] = hist;
    j["position_error_bin_m"] = planning::MissionSummary::kErrorBinM;
    j["wrong_lock_episodes"] = s.wrong_lock_episodes;
    j["wrong_lock_flagged"] = s.wrong_lock_flagged;
    j["integrity_alarms"] = s.integrity_alarms;
    j["integrity_false_alarms"] = s.integrity_false_alarms;
    j["wall_s"] = wall_s;
    j["cpu_s"] = cpu_s;  // all the pilot's threads, its start-up (the map, the model) too
    Json::Value task_cpu_s(Json::objectValue);
    for (const auto& [spec, t] : tasks) task_cpu_s[spec.name] = t.host_cpu_s;
    j["task_cpu_s"] = task_cpu_s;
    j["log"] = launch.log_path;
    j["rerun"] = RerunCommand(base, run, i);
    if (!launch.log_path.empty()) j["replay"] = "autopilot replay " + Quote(launch.log_path);
    results << Json::writeString(writer, j) << "\n";
    results.flush();
  }
  std::printf("arrived=%d/%d collisions=%d\n", arrived, ran, collisions);
  std::fprintf(stderr, "autopilot: campaign: %d/%d as expected for fault %s (%s)\n", as_expected,
               ran, info.name, sim::ExpectedName(info.expected));
  if (run.judge_in_line) return as_expected == ran ? 0 : 1;
  return arrived == ran && collisions == 0 ? 0 : 1;
}

}  // namespace autopilot::app
