#include "autopilot/estimation/landmark_eval.hpp"

#include <Eigen/Cholesky>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "autopilot/estimation/landmark_ekf.hpp"

namespace autopilot::estimation {
namespace {

constexpr size_t kMaxLandmarks = 10000;
constexpr size_t kMaxRows = 10000000;

struct Table {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line_numbers;
};

std::string Trim(const std::string& s) {
  size_t b = 0;
  size_t e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) out.push_back(Trim(field));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

core::Status Error(const std::string& path, int line, const std::string& reason) {
  if (line <= 0) return core::InvalidArgumentError(path + ": " + reason);
  return core::InvalidArgumentError(path + ":" + std::to_string(line) + ": " + reason);
}

core::StatusOr<Table> ReadTable(const std::string& path, size_t expected_columns) {
  std::ifstream in(path);
  if (!in) return core::NotFoundError(path + ": cannot open");
  Table t;
  t.path = path;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (Trim(line).empty()) continue;
    std::vector<std::string> fields = Split(line);
    if (t.header.empty()) {
      t.header = std::move(fields);
      if (expected_columns != 0 && t.header.size() != expected_columns) {
        return Error(path, line_number,
                     "expected " + std::to_string(expected_columns) + " columns in the header");
      }
      continue;
    }
    if (fields.size() != t.header.size()) {
      return Error(path, line_number,
                   "expected " + std::to_string(t.header.size()) + " fields, got " +
                       std::to_string(fields.size()));
    }
    if (t.rows.size() >= kMaxRows) return Error(path, line_number, "too many rows");
    t.rows.push_back(std::move(fields));
    t.line_numbers.push_back(line_number);
  }
  if (t.header.empty()) return Error(path, line_number, "empty file (no header)");
  return t;
}

// Parses a number; empty or NaN gives NaN when allow_missing, else an error.
core::StatusOr<double> ParseNumber(const Table& t, size_t row, size_t col, bool allow_missing) {
  const std::string& s = t.rows[row][col];
  const int line = t.line_numbers[row];
  if (s.empty()) {
    if (allow_missing) return std::nan("");
    return Error(t.path, line, "empty field '" + t.header[col] + "'");
  }
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE) {
    return Error(t.path, line, "field '" + t.header[col] + "' is not a number: '" + s + "'");
  }
  if (std::isnan(v) && allow_missing) return v;
  if (!std::isfinite(v)) {
    return Error(t.path, line, "field '" + t.header[col] + "' is not finite: '" + s + "'");
  }
  return v;
}

core::Status CheckHeader(const Table& t, const std::vector<std::string>& names) {
  for (size_t i = 0; i < names.size(); ++i) {
    if (i >= t.header.size() || t.header[i] != names[i]) {
      return Error(t.path, 1,
                   "header column " + std::to_string(i + 1) + " must be '" + names[i] + "'");
    }
  }
  return core::Status::Ok();
}

struct Params {
  LandmarkEkf::Options options;
  LandmarkEkf::State initial = LandmarkEkf::State::Zero();
  LandmarkEkf::Covariance initial_covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal();
};

core::StatusOr<Params> ReadParams(const std::string& path) {
  auto table = ReadTable(path, 2);
  if (!table.ok()) return table.status();
  AUTOPILOT_RETURN_IF_ERROR(CheckHeader(*table, {"name", "value"}));
  std::map<std::string, double> values;
  for (size_t i = 0; i < table->rows.size(); ++i) {
    const std::string& name = table->rows[i][0];
    auto v = ParseNumber(*table, i, 1, false);
    if (!v.ok()) return v.status();
    if (!values.emplace(name, *v).second) {
      return Error(path, table->line_numbers[i], "repeated name '" + name + "'");
    }
  }
  static const char* const kRequired[] = {"x_init", "y_init", "th_init", "d",
                                          "v_var",  "om_var", "r_var",   "b_var"};
  static const char* const kOptional[] = {"x_init_var", "y_init_var", "th_init_var"};
  std::set<std::string> known;
  for (const char* n : kRequired) {
    known.insert(n);
    if (values.count(n) == 0) return Error(path, 0, std::string("missing name '") + n + "'");
  }
  for (const char* n : kOptional) known.insert(n);
  for (const auto& [name, value] : values) {
    if (known.count(name) == 0) return Error(path, 0, "unknown name '" + name + "'");
  }
  Params p;
  p.initial << values["x_init"], values["y_init"], values["th_init"];
  p.options.lidar_offset_m = values["d"];
  p.options.v_var = values["v_var"];
  p.options.om_var = values["om_var"];
  p.options.r_var = values["r_var"];
  p.options.b_var = values["b_var"];
  const char* const var_names[] = {"x_init_var", "y_init_var", "th_init_var"};
  for (int i = 0; i < 3; ++i) {
    auto it = values.find(var_names[i]);
    if (it == values.end()) continue;
    if (!(it->second >= 0.0)) {
      return Error(path, 0, std::string(var_names[i]) + " must be >= 0");
    }
    p.initial_covariance(i, i) = it->second;
  }
  const core::Status valid = p.options.Validate();
  if (!valid.ok()) return Error(path, 0, valid.message());
  return p;
}

core::StatusOr<std::vector<LandmarkXy>> ReadLandmarks(const std::string& path) {
  auto table = ReadTable(path, 3);
  if (!table.ok()) return table.status();
  AUTOPILOT_RETURN_IF_ERROR(CheckHeader(*table, {"id", "x_m", "y_m"}));
  std::map<long, LandmarkXy> by_id;
  for (size_t i = 0; i < table->rows.size(); ++i) {
    auto id = ParseNumber(*table, i, 0, false);
    auto x = ParseNumber(*table, i, 1, false);
    auto y = ParseNumber(*table, i, 2, false);
    if (!id.ok()) return id.status();
    if (!x.ok()) return x.status();
    if (!y.ok()) return y.status();
    const int line = table->line_numbers[i];
    if (*id < 0.0 || *id >= static_cast<double>(kMaxLandmarks) || std::floor(*id) != *id) {
      return Error(path, line,
                   "id must be an integer in [0, " + std::to_string(kMaxLandmarks) + ")");
    }
    if (!by_id.emplace(static_cast<long>(*id), LandmarkXy{*x, *y}).second) {
      return Error(path, line, "repeated id");
    }
  }
  if (by_id.empty()) return Error(path, 0, "no landmarks");
  // Dense by id so that column k maps to index k; ids with no row are marked unusable.
  std::vector<LandmarkXy> out(static_cast<size_t>(by_id.rbegin()->first) + 1,
                              LandmarkXy{std::nan(""), std::nan("")});
  for (const auto& [id, lm] : by_id) out[static_cast<size_t>(id)] = lm;
  return out;
}

}  // namespace

core::StatusOr<LandmarkEvalResult> RunLandmarkEval(const std::string& dir,
                                                   const std::string& out_csv) {
  auto params = ReadParams(dir + "/params.csv");
  if (!params.ok()) return params.status();
  auto landmarks = ReadLandmarks(dir + "/landmarks.csv");
  if (!landmarks.ok()) return landmarks.status();
  const std::string inputs_path = dir + "/inputs_measurements.csv";
  auto inputs = ReadTable(inputs_path, 0);
  if (!inputs.ok()) return inputs.status();
  AUTOPILOT_RETURN_IF_ERROR(CheckHeader(*inputs, {"t_s", "v_mps", "om_radps"}));
  const size_t extra = inputs->header.size() - 3;
  if (extra % 2 != 0 || extra / 2 > kMaxLandmarks) {
    return Error(inputs_path, 1, "expected 3 + 2N columns (r0_m..rN_m, b0_rad..bN_rad)");
  }
  const size_t n = extra / 2;
  for (size_t k = 0; k < n; ++k) {
    if (inputs->header[3 + k] != "r" + std::to_string(k) + "_m" ||
        inputs->header[3 + n + k] != "b" + std::to_string(k) + "_rad") {
      return Error(inputs_path, 1,
                   "columns must be r0_m..r" + std::to_string(n - 1) + "_m then b0_rad..b" +
                       std::to_string(n - 1) + "_rad");
    }
    if (k >= landmarks->size() || !std::isfinite((*landmarks)[k].x_m)) {
      return Error(inputs_path, 1, "landmark id " + std::to_string(k) + " not in landmarks.csv");
    }
  }
  if (inputs->rows.empty()) return Error(inputs_path, 0, "no rows");

  std::optional<Table> truth;
  {
    const std::string gt_path = dir + "/ground_truth.csv";
    std::ifstream probe(gt_path);
    if (probe) {
      auto gt = ReadTable(gt_path, 4);
      if (!gt.ok()) return gt.status();
      AUTOPILOT_RETURN_IF_ERROR(CheckHeader(*gt, {"t_s", "x_m", "y_m", "theta_rad"}));
      if (gt->rows.size() != inputs->rows.size()) {
        return Error(gt_path, 0,
                     "has " + std::to_string(gt->rows.size()) +
                         " rows, inputs_measurements.csv has " +
                         std::to_string(inputs->rows.size()));
      }
      truth = std::move(*gt);
    }
  }

  std::ofstream est;
  if (!out_csv.empty()) {
    est.open(out_csv);
    if (!est) return core::UnavailableError(out_csv + ": cannot write");
    est << "t_s,x_m,y_m,theta_rad,var_x_m2,var_y_m2,var_theta_rad2\n" << std::setprecision(10);
  }

  LandmarkEkf ekf(params->options, *landmarks, params->initial, params->initial_covariance);
  LandmarkEvalResult result;
  double sum_pos2 = 0.0;
  double sum_th2 = 0.0;
  double sum_nees = 0.0;
  double prev_t = 0.0;
  for (size_t i = 0; i < inputs->rows.size(); ++i) {
    const int line = inputs->line_numbers[i];
    auto t = ParseNumber(*inputs, i, 0, false);
    auto v = ParseNumber(*inputs, i, 1, false);
    auto om = ParseNumber(*inputs, i, 2, false);
    if (!t.ok()) return t.status();
    if (!v.ok()) return v.status();
    if (!om.ok()) return om.status();
    if (i > 0) {
      if (!(*t > prev_t)) return Error(inputs_path, line, "t_s must increase strictly");
      if (!ekf.Predict(*v, *om, *t - prev_t)) {
        return Error(inputs_path, line, "step rejected (dt beyond max_dt_s)");
      }
    }
    prev_t = *t;
    for (size_t k = 0; k < n; ++k) {
      auto r = ParseNumber(*inputs, i, 3 + k, true);
      auto b = ParseNumber(*inputs, i, 3 + n + k, true);
      if (!r.ok()) return r.status();
      if (!b.ok()) return b.status();
      if (std::isnan(*r) || std::isnan(*b)) {
        ++result.missing;
        continue;
      }
      if (ekf.UpdateRangeBearing(static_cast<int>(k), *r, *b)) {
        ++result.updates;
      } else {
        ++result.updates_skipped;
      }
    }
    const LandmarkEkf::State& s = ekf.state();
    const LandmarkEkf::Covariance& p = ekf.covariance();
    if (est.is_open()) {
      est << *t << ',' << s(0) << ',' << s(1) << ',' << s(2) << ',' << p(0, 0) << ',' << p(1, 1)
          << ',' << p(2, 2) << '\n';
    }
    if (truth) {
      LandmarkEkf::State g;
      for (int c = 0; c < 4; ++c) {
        auto f = ParseNumber(*truth, i, static_cast<size_t>(c), false);
        if (!f.ok()) return f.status();
        if (c == 0) {
          if (std::abs(*f - *t) > 1e-6) {
            return Error(truth->path, truth->line_numbers[i], "t_s differs from inputs row");
          }
        } else {
          g(c - 1) = *f;
        }
      }
      Eigen::Vector3d e = s - g;
      e(2) = LandmarkEkf::WrapAngle(e(2));
      sum_pos2 += e(0) * e(0) + e(1) * e(1);
      sum_th2 += e(2) * e(2);
      sum_nees += e.dot(p.ldlt().solve(e));
    }
    ++result.rows;
  }
  if (est.is_open()) {
    est.flush();
    if (!est) return core::UnavailableError(out_csv + ": write failed");
  }
  if (truth) {
    const double rows = static_cast<double>(result.rows);
    result.has_ground_truth = true;
    result.rmse_pos_m = std::sqrt(sum_pos2 / rows);
    result.rmse_th_rad = std::sqrt(sum_th2 / rows);
    result.mean_nees = sum_nees / rows;
  }
  return result;
}

int EvalLandmarks(const std::string& dir, const std::string& out_csv, std::ostream& out) {
  auto result = RunLandmarkEval(dir, out_csv);
  if (!result.ok()) {
    out << "error: " << result.status().message() << "\n";
    return 1;
  }
  const LandmarkEvalResult& r = *result;
  out << "landmarks: rows=" << r.rows << " updates=" << r.updates << " missing=" << r.missing
      << " skipped=" << r.updates_skipped << "\n";
  if (r.has_ground_truth) {
    out << std::setprecision(6) << "position RMSE: " << r.rmse_pos_m << " m\n"
        << "heading RMSE: " << r.rmse_th_rad << " rad\n"
        << "mean NEES (3 DoF): " << r.mean_nees << "\n"
        << "rmse_pos_m=" << r.rmse_pos_m << " rmse_th_rad=" << r.rmse_th_rad << "\n";
  }
  return 0;
}

}  // namespace autopilot::estimation
