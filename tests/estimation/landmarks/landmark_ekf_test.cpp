// Landmark EKF: Jacobians against central differences, accuracy and consistency (NEES) on a
// deterministic figure-eight dataset with 8 landmarks, missing measurements, malformed input.

#include "autopilot/estimation/landmark_ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/estimation/landmark_eval.hpp"

namespace autopilot::estimation {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDtS = 0.1;
constexpr int kSteps = 801;  // 80 s: the figure-eight twice.
constexpr double kLidarOffsetM = 0.3;
constexpr double kVVar = 0.01;
constexpr double kOmVar = 0.01;
constexpr double kRVar = 0.01;
constexpr double kBVar = 0.001;
constexpr double kMaxRangeM = 10.0;
constexpr double kDropout = 0.2;
constexpr double kInitVar = 1e-4;

// Box-Muller over mt19937_64, whose output sequence the standard fixes: same data everywhere.
class Gaussian {
 public:
  explicit Gaussian(uint64_t seed) : rng_(seed) {}
  double Uniform() { return (static_cast<double>(rng_() >> 11) + 0.5) * 0x1.0p-53; }
  double Normal(double var) {
    const double u1 = Uniform();
    const double u2 = Uniform();
    return std::sqrt(var) * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::mt19937_64 rng_;
};

const std::vector<LandmarkXy>& Landmarks() {
  static const std::vector<LandmarkXy> l = {{6, 0},  {-6, 0},  {6, 6},   {-6, 6},
                                            {6, -6}, {-6, -6}, {0, 9.5}, {0, -9.5}};
  return l;
}

struct Dataset {
  LandmarkEkf::State init;  // Filter's initial estimate, drawn around the truth.
  std::vector<double> t_s, v, om;
  std::vector<std::vector<double>> r, b;  // [step][landmark], NaN = none.
  std::vector<LandmarkEkf::State> truth;
};

// Two tangent circles of 20 s each at 1 m/s: a figure-eight through the origin.
Dataset MakeFigureEight(uint64_t seed) {
  Gaussian g(seed);
  Dataset d;
  LandmarkEkf::State x = LandmarkEkf::State::Zero();
  d.init = x + Eigen::Vector3d(g.Normal(kInitVar), g.Normal(kInitVar), g.Normal(kInitVar));
  const size_t n = Landmarks().size();
  for (int k = 0; k < kSteps; ++k) {
    const double t = k * kDtS;
    const double v_true = 1.0;
    const double om_true = (std::fmod(t - 1e-9, 40.0) < 20.0 ? 1.0 : -1.0) * 2.0 * kPi / 20.0;
    if (k > 0) x = LandmarkEkf::Motion(x, v_true, om_true, kDtS);
    d.t_s.push_back(t);
    d.v.push_back(v_true + g.Normal(kVVar));
    d.om.push_back(om_true + g.Normal(kOmVar));
    d.truth.push_back(x);
    std::vector<double> r(n, std::nan("")), b(n, std::nan(""));
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d z = LandmarkEkf::Measure(x, Landmarks()[i], kLidarOffsetM);
      const double nr = g.Normal(kRVar);
      const double nb = g.Normal(kBVar);
      if (g.Uniform() < kDropout || z(0) > kMaxRangeM) continue;
      r[i] = z(0) + nr;
      b[i] = LandmarkEkf::WrapAngle(z(1) + nb);
    }
    d.r.push_back(r);
    d.b.push_back(b);
  }
  return d;
}

LandmarkEkf::Options FilterOptions() {
  LandmarkEkf::Options o;
  o.lidar_offset_m = kLidarOffsetM;
  o.v_var = kVVar;
  o.om_var = kOmVar;
  o.r_var = kRVar;
  o.b_var = kBVar;
  return o;
}

struct RunStats {
  std::vector<double> nees;
  double rmse_pos_m = 0.0;
  double rmse_th_rad = 0.0;
};

RunStats RunFilter(const Dataset& d) {
  LandmarkEkf ekf(FilterOptions(), Landmarks(), d.init,
                  Eigen::Vector3d(kInitVar, kInitVar, kInitVar).asDiagonal());
  RunStats s;
  for (size_t k = 0; k < d.t_s.size(); ++k) {
    if (k > 0) {
      EXPECT_TRUE(ekf.Predict(d.v[k], d.om[k], d.t_s[k] - d.t_s[k - 1]));
    }
    for (size_t i = 0; i < Landmarks().size(); ++i) {
      ekf.UpdateRangeBearing(static_cast<int>(i), d.r[k][i], d.b[k][i]);
    }
    Eigen::Vector3d e = ekf.state() - d.truth[k];
    e(2) = LandmarkEkf::WrapAngle(e(2));
    s.nees.push_back(e.dot(ekf.covariance().ldlt().solve(e)));
    s.rmse_pos_m += e(0) * e(0) + e(1) * e(1);
    s.rmse_th_rad += e(2) * e(2);
  }
  s.rmse_pos_m = std::sqrt(s.rmse_pos_m / static_cast<double>(d.t_s.size()));
  s.rmse_th_rad = std::sqrt(s.rmse_th_rad / static_cast<double>(d.t_s.size()));
  return s;
}

std::string Num(double v) {
  if (std::isnan(v)) return "";  // Exercises the empty-field form of "no measurement".
  std::ostringstream o;
  o << std::setprecision(17) << v;
  return o.str();
}

void WriteFile(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

// Writes the layout; every other missing range is written as "NaN", others empty.
std::filesystem::path WriteDataset(const Dataset& d, const std::string& name, bool with_truth) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / name;
  std::filesystem::create_directories(dir);
  std::ostringstream p;
  p << std::setprecision(17) << "name,value\nx_init," << d.init(0) << "\ny_init," << d.init(1)
    << "\nth_init," << d.init(2) << "\nd," << kLidarOffsetM << "\nv_var," << kVVar << "\nom_var,"
    << kOmVar << "\nr_var," << kRVar << "\nb_var," << kBVar << "\nx_init_var," << kInitVar
    << "\ny_init_var," << kInitVar << "\nth_init_var," << kInitVar << "\n";
  WriteFile(dir / "params.csv", p.str());
  std::ostringstream l;
  l << "id,x_m,y_m\n";
  for (size_t i = 0; i < Landmarks().size(); ++i) {
    l << i << ',' << Num(Landmarks()[i].x_m) << ',' << Num(Landmarks()[i].y_m) << '\n';
  }
  WriteFile(dir / "landmarks.csv", l.str());
  const size_t n = Landmarks().size();
  std::ostringstream m;
  m << "t_s,v_mps,om_radps";
  for (size_t i = 0; i < n; ++i) m << ",r" << i << "_m";
  for (size_t i = 0; i < n; ++i) m << ",b" << i << "_rad";
  m << '\n';
  int missing = 0;
  for (size_t k = 0; k < d.t_s.size(); ++k) {
    m << Num(d.t_s[k]) << ',' << Num(d.v[k]) << ',' << Num(d.om[k]);
    for (size_t i = 0; i < n; ++i) {
      const bool nan_word = std::isnan(d.r[k][i]) && (++missing % 2 == 0);
      m << ',' << (nan_word ? "NaN" : Num(d.r[k][i]));
    }
    for (size_t i = 0; i < n; ++i) m << ',' << Num(d.b[k][i]);
    m << '\n';
  }
  WriteFile(dir / "inputs_measurements.csv", m.str());
  std::filesystem::remove(dir / "ground_truth.csv");
  if (with_truth) {
    std::ostringstream g;
    g << "t_s,x_m,y_m,theta_rad\n";
    for (size_t k = 0; k < d.t_s.size(); ++k) {
      g << Num(d.t_s[k]) << ',' << Num(d.truth[k](0)) << ',' << Num(d.truth[k](1)) << ','
        << Num(d.truth[k](2)) << '\n';
    }
    WriteFile(dir / "ground_truth.csv", g.str());
  }
  return dir;
}

TEST(LandmarkEkfTest, OptionsValidate) {
  EXPECT_TRUE(LandmarkEkf::Options().Validate().ok());
  LandmarkEkf::Options o;
  o.r_var = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = LandmarkEkf::Options();
  o.lidar_offset_m = std::nan("");
  EXPECT_FALSE(o.Validate().ok());
}

TEST(LandmarkEkfTest, JacobiansMatchCentralDifferences) {
  const double h = 1e-6;
  const LandmarkXy lm{4.0, -2.5};
  const double v = 1.3;
  const double om = -0.4;
  const double dt = 0.1;
  for (double th : {0.0, 0.7, -2.9, 3.1}) {
    const LandmarkEkf::State s(0.5, 1.2, th);
    const Eigen::Matrix3d f = LandmarkEkf::MotionJacobianState(s, v, dt);
    const Eigen::Matrix<double, 3, 2> fu = LandmarkEkf::MotionJacobianInput(s, dt);
    const Eigen::Matrix<double, 2, 3> hm = LandmarkEkf::MeasureJacobian(s, lm, 0.35);
    for (int j = 0; j < 3; ++j) {
      LandmarkEkf::State sp = s, sm = s;
      sp(j) += h;
      sm(j) -= h;
      Eigen::Vector3d df = LandmarkEkf::Motion(sp, v, om, dt) - LandmarkEkf::Motion(sm, v, om, dt);
      df(2) = LandmarkEkf::WrapAngle(df(2));
      Eigen::Vector2d dz = LandmarkEkf::Measure(sp, lm, 0.35) - LandmarkEkf::Measure(sm, lm, 0.35);
      dz(1) = LandmarkEkf::WrapAngle(dz(1));
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(f(i, j), df(i) / (2 * h), 1e-7) << i << j << th;
      for (int i = 0; i < 2; ++i) EXPECT_NEAR(hm(i, j), dz(i) / (2 * h), 1e-7) << i << j << th;
    }
    for (int j = 0; j < 2; ++j) {
      const double vp = v + (j == 0 ? h : 0), vm = v - (j == 0 ? h : 0);
      const double op = om + (j == 1 ? h : 0), omm = om - (j == 1 ? h : 0);
      Eigen::Vector3d df = LandmarkEkf::Motion(s, vp, op, dt) - LandmarkEkf::Motion(s, vm, omm, dt);
      df(2) = LandmarkEkf::WrapAngle(df(2));
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(fu(i, j), df(i) / (2 * h), 1e-7) << i << j << th;
    }
  }
}

TEST(LandmarkEkfTest, BadInputsAreSkippedAndCounted) {
  LandmarkEkf ekf(FilterOptions(), Landmarks(), LandmarkEkf::State::Zero(),
                  Eigen::Matrix3d::Identity() * 0.01);
  EXPECT_FALSE(ekf.Predict(std::nan(""), 0.0, 0.1));
  EXPECT_FALSE(ekf.Predict(1.0, 0.0, -0.1));
  EXPECT_FALSE(ekf.UpdateRangeBearing(8, 1.0, 0.0));   // Unknown landmark.
  EXPECT_FALSE(ekf.UpdateRangeBearing(0, -1.0, 0.0));  // Negative range.
  EXPECT_FALSE(ekf.UpdateRangeBearing(0, 5.7, std::nan("")));
  EXPECT_EQ(ekf.counters().predictions_skipped, 2);
  EXPECT_EQ(ekf.counters().updates_skipped, 3);
  EXPECT_EQ(ekf.state(), LandmarkEkf::State::Zero());
  // Lidar exactly on a landmark: bearing undefined, skipped rather than NaN.
  LandmarkEkf on(FilterOptions(), {{kLidarOffsetM, 0.0}}, LandmarkEkf::State::Zero(),
                 Eigen::Matrix3d::Identity() * 0.01);
  EXPECT_FALSE(on.UpdateRangeBearing(0, 0.1, 0.0));
  EXPECT_TRUE(on.state().allFinite());
}

// Accuracy and consistency over 20 Monte Carlo runs (Bar-Shalom's NEES test). For N = 20 runs
// the run-averaged NEES at each step is chi2(3N)/N: 95 % bounds [40.48, 83.30] / 20 =
// [2.024, 4.165]. The time average of one run is checked against chi2(3) 95 % bounds
// [0.216, 9.348].
TEST(LandmarkEkfTest, FigureEightAccurateAndConsistent) {
  constexpr int kRuns = 20;
  std::vector<double> avg_nees(kSteps, 0.0);
  double max_rmse_pos_m = 0.0;
  double max_rmse_th_rad = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    const RunStats s = RunFilter(MakeFigureEight(1000 + static_cast<uint64_t>(run)));
    double mean = 0.0;
    for (int k = 0; k < kSteps; ++k) {
      avg_nees[static_cast<size_t>(k)] += s.nees[static_cast<size_t>(k)] / kRuns;
      mean += s.nees[static_cast<size_t>(k)] / kSteps;
    }
    EXPECT_GT(mean, 0.216) << run;
    EXPECT_LT(mean, 9.348) << run;
    max_rmse_pos_m = std::max(max_rmse_pos_m, s.rmse_pos_m);
    max_rmse_th_rad = std::max(max_rmse_th_rad, s.rmse_th_rad);
  }
  int inside = 0;
  double anees = 0.0;
  for (double a : avg_nees) {
    inside += (a >= 2.024 && a <= 4.165) ? 1 : 0;
    anees += a / kSteps;
  }
  const double inside_fraction = static_cast<double>(inside) / kSteps;
  std::printf("max rmse_pos_m=%.4f max rmse_th_rad=%.4f ANEES=%.3f inside=%.3f\n", max_rmse_pos_m,
              max_rmse_th_rad, anees, inside_fraction);
  EXPECT_LT(max_rmse_pos_m, 0.06);
  EXPECT_LT(max_rmse_th_rad, 0.025);
  EXPECT_GT(anees, 2.024);
  EXPECT_LT(anees, 4.165);
  EXPECT_GT(inside_fraction, 0.85);
}

TEST(LandmarkEvalTest, FigureEightFromFiles) {
  const Dataset d = MakeFigureEight(7);
  const std::filesystem::path dir = WriteDataset(d, "landmarks_eight", true);
  const std::string est = (dir / "est.csv").string();
  std::ostringstream out;
  ASSERT_EQ(EvalLandmarks(dir.string(), est, out), 0) << out.str();
  std::printf("%s", out.str().c_str());
  auto r = RunLandmarkEval(dir.string(), "");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->rows, kSteps);
  EXPECT_GT(r->missing, 0);  // Dropouts and out-of-range landmarks, written as NaN and empty.
  EXPECT_EQ(r->updates + r->missing, static_cast<long long>(kSteps) * 8);
  EXPECT_EQ(r->updates_skipped, 0);
  EXPECT_LT(r->rmse_pos_m, 0.06);
  EXPECT_LT(r->rmse_th_rad, 0.025);
  EXPECT_GT(r->mean_nees, 0.216);
  EXPECT_LT(r->mean_nees, 9.348);
  // Same numbers as driving the core directly.
  const RunStats s = RunFilter(d);
  EXPECT_NEAR(r->rmse_pos_m, s.rmse_pos_m, 1e-9);
  const std::string text = out.str();
  const size_t last = text.rfind("rmse_pos_m=");
  ASSERT_NE(last, std::string::npos);
  EXPECT_EQ(text.find('\n', last), text.size() - 1);  // The last line.
  std::ifstream e(est);
  std::string header;
  std::getline(e, header);
  EXPECT_EQ(header, "t_s,x_m,y_m,theta_rad,var_x_m2,var_y_m2,var_theta_rad2");
  int lines = 0;
  for (std::string line; std::getline(e, line);) ++lines;
  EXPECT_EQ(lines, kSteps);
}

TEST(LandmarkEvalTest, AllMeasurementsMissingDriftsButRuns) {
  Dataset d = MakeFigureEight(8);
  for (auto& row : d.r) row.assign(row.size(), std::nan(""));
  const std::filesystem::path dir = WriteDataset(d, "landmarks_blind", true);
  auto r = RunLandmarkEval(dir.string(), "");
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->updates, 0);
  EXPECT_EQ(r->missing, static_cast<long long>(kSteps) * 8);
  EXPECT_GT(r->rmse_pos_m, 0.10);  // Dead reckoning only: worse than with landmarks.
}

TEST(LandmarkEvalTest, NoGroundTruthPrintsNoRmse) {
  const std::filesystem::path dir = WriteDataset(MakeFigureEight(9), "landmarks_nogt", false);
  std::ostringstream out;
  ASSERT_EQ(EvalLandmarks(dir.string(), "", out), 0) << out.str();
  EXPECT_EQ(out.str().find("rmse_pos_m="), std::string::npos);
}

TEST(LandmarkEvalTest, MalformedInputRejectedWithReason) {
  const Dataset d = MakeFigureEight(10);
  struct Case {
    std::string file;
    std::string text;
    std::string reason;
  };
  const std::vector<Case> cases = {
      {"params.csv", "name,value\nx_init,0\n", "missing name 'y_init'"},
      {"params.csv", "name,value\nx_init,abc\n", "not a number"},
      {"landmarks.csv", "id,x_m,y_m\n0,1\n", "expected 3 fields"},
      {"landmarks.csv", "id,x_m,y_m\n0,1,1\n", "landmark id 1 not in landmarks.csv"},
      {"inputs_measurements.csv", "t_s,v_mps,om_radps,r0_m\n", "expected 3 + 2N columns"},
      {"inputs_measurements.csv", "t_s,v_mps,om_radps\n0,1,0\n0,1,0\n", "increase strictly"},
      {"inputs_measurements.csv", "t_s,v_mps,om_radps\n0,,0\n", "empty field 'v_mps'"},
      {"ground_truth.csv", "t_s,x_m,y_m,theta_rad\n0,0,0,0\n", "rows"},
  };
  for (const Case& c : cases) {
    const std::filesystem::path dir = WriteDataset(d, "landmarks_bad", true);
    WriteFile(dir / c.file, c.text);
    // Short inputs files would first trip the ground-truth row count; test them alone.
    if (c.file == "inputs_measurements.csv") std::filesystem::remove(dir / "ground_truth.csv");
    std::ostringstream out;
    EXPECT_EQ(EvalLandmarks(dir.string(), "", out), 1) << c.file << ": " << c.text;
    EXPECT_NE(out.str().find("error: "), std::string::npos) << out.str();
    EXPECT_NE(out.str().find(c.reason), std::string::npos) << out.str();
    EXPECT_NE(out.str().find(c.file), std::string::npos) << out.str();
  }
  std::ostringstream out;
  EXPECT_EQ(EvalLandmarks("/nonexistent_landmarks_dir", "", out), 1);
  EXPECT_NE(out.str().find("cannot open"), std::string::npos) << out.str();
}

}  // namespace
}  // namespace autopilot::estimation
