// The adapter to MRPT's CKalmanFilterCapable: the state in and out, and the callbacks through
// which MRPT's iteration runs the models, the noise, the gate and the update of one Update.

#include <Eigen/Cholesky>
#include <limits>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation::ekf_internal {

MrptFilter::MrptFilter() {
  KF_options.method = mrpt::bayes::kfEKFNaive;
  KF_options.use_analytic_transition_jacobian = true;
  KF_options.use_analytic_observation_jacobian = true;
  m_xkk.resize(kN);
  m_pkk.setSize(kN, kN);
  setMinLoggingLevel(mrpt::system::LVL_ERROR);
}

void MrptFilter::Load(const Vector8& x, const Matrix8& p) {
  for (int i = 0; i < kN; ++i) {
    m_xkk[Z(i)] = x(i);
    for (int j = 0; j < kN; ++j) m_pkk(Z(i), Z(j)) = p(i, j);
  }
}

void MrptFilter::Store(Vector8& x, Matrix8& p) const {
  for (int i = 0; i < kN; ++i) {
    x(i) = m_xkk[Z(i)];
    for (int j = 0; j < kN; ++j) p(i, j) = m_pkk(Z(i), Z(j));
  }
  p = 0.5 * (p + p.transpose()).eval();
}

void MrptFilter::Predict(double dt_s, bool with_gyro, double gyro_radps, const Matrix6& q_extra,
                         double gyro_var) {
  predict_ = true;
  with_gyro_ = with_gyro;
  dt_s_ = dt_s;
  gyro_ = gyro_radps;
  q_extra_ = q_extra;
  gyro_var_ = gyro_var;
  update_ = nullptr;
  runOneKalmanIteration();
}

void MrptFilter::Correct(Update& u) {
  predict_ = false;
  update_ = &u;
  runOneKalmanIteration();
  update_ = nullptr;
}

void MrptFilter::OnGetAction(KFArray_ACT& u) const {
  u[0] = dt_s_;
  u[1] = gyro_;
}

void MrptFilter::OnTransitionModel(const KFArray_ACT& u, KFArray_VEH& x, bool& skip) const {
  if (!predict_) {
    skip = true;
    return;
  }
  Vector6 s;
  for (int i = 0; i < 6; ++i) s(i) = x[i];
  const Vector6 n =
      with_gyro_ ? RobotEkf::Motion(s, u[1], u[0]) : RobotEkf::MotionWithoutGyro(s, u[0]);
  for (int i = 0; i < 6; ++i) x[i] = n(i);
}

void MrptFilter::OnTransitionJacobian(KFMatrix_VxV& f) const {
  const Matrix6 j = with_gyro_ ? RobotEkf::MotionJacobian(Current(), gyro_, dt_s_)
                               : RobotEkf::MotionWithoutGyroJacobian(Current(), dt_s_);
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) f(r, c) = j(r, c);
  }
}

void MrptFilter::OnTransitionNoise(KFMatrix_VxV& q) const {
  // Gyro noise enters through d f / d g; the rest is additive random walk.
  const Vector6 s = Current();
  const double w = gyro_ - s(kB);
  const double th = s(kYaw) + 0.5 * w * dt_s_;
  Vector6 g;
  g << -s(kV) * dt_s_ * std::sin(th) * 0.5 * dt_s_, s(kV) * dt_s_ * std::cos(th) * 0.5 * dt_s_,
      dt_s_, 0.0, 1.0, 0.0;
  const Matrix6 qq = with_gyro_ ? Matrix6(g * g.transpose() * gyro_var_ + q_extra_) : q_extra_;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) q(r, c) = qq(r, c);
  }
}

void MrptFilter::OnGetObservationNoise(KFMatrix_OxO& r) const {
  r.setIdentity();
  if (update_ == nullptr) return;
  for (int i = 0; i < update_->dim; ++i) {
    for (int j = 0; j < update_->dim; ++j) r(i, j) = update_->r(i, j);
  }
}

void MrptFilter::OnGetObservationsAndDataAssociation(vector_KFArray_OBS& out_z,
                                                     std::vector<int>& da,
                                                     const vector_KFArray_OBS& predictions,
                                                     const KFMatrix& s, const std::vector<size_t>&,
                                                     const KFMatrix_OxO&) {
  out_z.clear();
  da.clear();
  if (update_ == nullptr || predictions.size() != 1) return;
  Update& u = *update_;
  const int n = u.dim;
  Eigen::Vector3d nu = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) nu(i) = u.z(i) - predictions[0][i];
  if (u.model == Model::kHeading) nu(0) = WrapAngleRad(nu(0));
  if (u.model == Model::kRelative || u.model == Model::kPose) nu(2) = WrapAngleRad(nu(2));
  Eigen::MatrixXd sn(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) sn(i, j) = s(Z(i), Z(j));
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(sn);
  if (llt.info() != Eigen::Success) {
    u.gated = true;
    u.nis = std::numeric_limits<double>::infinity();
    return;
  }
  const Eigen::VectorXd nun = nu.head(n);
  u.nis = nun.dot(llt.solve(nun));
  if (u.model == Model::kRelative) {
    Eigen::MatrixXd reported = sn;
    if (u.scaled) reported += (u.r_reported - u.r).topLeftCorner(n, n);
    const Eigen::LLT<Eigen::MatrixXd> llt_reported(reported);
    if (llt_reported.info() == Eigen::Success) {
      const Eigen::VectorXd white = llt_reported.matrixL().solve(nun);
      u.white_reported.head(n) = white;
      u.nis_reported = white.squaredNorm();
    } else {
      u.nis_reported = std::numeric_limits<double>::infinity();
    }
  }
  u.innovation = nu;
  u.gated = u.gate > 0.0 && !(u.nis <= u.gate);
  if (u.gated) return;
  KFArray_OBS z;
  // z = prediction + wrapped innovation, so the default subtraction gives the wrapped value.
  for (int i = 0; i < 3; ++i) z[i] = predictions[0][i] + nu(i);
  out_z.push_back(z);
  da.push_back(0);  // The one feature: the GNSS bias (its Jacobian is zero but for GNSS fixes).
}

void MrptFilter::OnObservationModel(const std::vector<size_t>&, vector_KFArray_OBS& out) const {
  out.resize(1);
  KFArray_OBS h;
  h.setZero();
  if (update_ != nullptr) {
    const Vector6 s = Current();
    const Update& u = *update_;
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    switch (u.model) {
      case Model::kGnssPosition:
        // The receiver reports the antenna's position plus its bias.
        v.head<2>() = RobotEkf::GnssPositionModel(s, u.antenna_x_m, u.antenna_y_m) +
                      Eigen::Vector2d(m_xkk[Z(kGe)], m_xkk[Z(kGn)]);
        break;
      case Model::kGnssVelocity:
        v.head<2>() = RobotEkf::VelocityModel(s);
        break;
      case Model::kRelative:
        v = RobotEkf::RelativeModel(s, u.interval_s);
        break;
      case Model::kSpeed:
        v(0) = s(kV);
        break;
      case Model::kHeading:
        v(0) = s(kYaw);
        break;
      case Model::kPose:
        v << s(kX), s(kY), s(kYaw);
        break;
      case Model::kNone:
        break;
    }
    for (int i = 0; i < 3; ++i) h[i] = v(i);
  }
  out[0] = h;
}

void MrptFilter::OnObservationJacobians(size_t, KFMatrix_OxV& hx, KFMatrix_OxF& hy) const {
  hx.setZero();
  hy.setZero();
  if (update_ == nullptr) return;
  const Vector6 s = Current();
  const Update& u = *update_;
  Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
  switch (u.model) {
    case Model::kGnssPosition:
      j.topRows<2>() = RobotEkf::GnssPositionJacobian(s, u.antenna_x_m, u.antenna_y_m);
      break;
    case Model::kGnssVelocity:
      j.topRows<2>() = RobotEkf::VelocityJacobian(s);
      break;
    case Model::kRelative:
      j = RobotEkf::RelativeJacobian(s, u.interval_s);
      break;
    case Model::kSpeed:
      j(0, kV) = 1.0;
      break;
    case Model::kHeading:
      j(0, kYaw) = 1.0;
      break;
    case Model::kPose:
      j(0, kX) = j(1, kY) = j(2, kYaw) = 1.0;
      break;
    case Model::kNone:
      break;
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 6; ++c) hx(r, c) = j(r, c);
  }
  if (u.model == Model::kGnssPosition) hy(0, 0) = hy(1, 1) = 1.0;
}

void MrptFilter::OnNormalizeStateVector() { m_xkk[kYaw] = WrapAngleRad(m_xkk[kYaw]); }

Vector6 MrptFilter::Current() const {
  Vector6 s;
  for (int i = 0; i < 6; ++i) s(i) = m_xkk[Z(i)];
  return s;
}

}  // namespace autopilot::estimation::ekf_internal
