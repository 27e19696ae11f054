// The regressor baselines (adaptive_force.hpp), line by line as the numpy oracle in
// tests/adaptive_oracle.py; tests/test_adaptive_baselines.py checks that the two agree to rounding.
#include "adaptive_force.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace sf {

AdaptiveForce::AdaptiveForce(std::shared_ptr<const Arm> estimate, Mat premultiply, std::shared_ptr<const Surface> surface,
                             std::shared_ptr<const Reference> reference, AdaptiveGains gains, JacobianFn jacobian)
    : TaskLaw(std::move(estimate), JacobianSource{std::move(premultiply), std::move(jacobian)}, std::move(surface),
              std::move(reference)),
      g_(std::move(gains)) {
  check_Kd(g_.Kd);
  if (!(g_.fd_step > 0)) throw std::invalid_argument("fd_step must be positive; got " + std::to_string(g_.fd_step));
  if (!(g_.projection_time > 0))
    throw std::invalid_argument("projection_time must be positive; got " + std::to_string(g_.projection_time));
  const std::pair<const char*, double> non_negative[] = {
      {"alpha", g_.alpha}, {"eta", g_.eta}, {"beta", g_.beta}, {"gamma_theta", g_.gamma_theta},
      {"bound", g_.bound}, {"bound_floor", g_.bound_floor}, {"damping", g_.damping}};
  for (const auto& [name, value] : non_negative)
    if (!(value >= 0)) throw std::invalid_argument(std::string(name) + " must be non-negative; got " + std::to_string(value));
  // theta-hat(t0) = the estimate's inertial parameters; the box theta0 +- bound w, w = |theta0| + floor;
  // Gamma = gamma_theta diag(w^2).
  theta0_ = data_->dynamic_parameters();
  p_ = static_cast<int>(theta0_.size());
  const Vec w = theta0_.cwiseAbs().array() + g_.bound_floor;
  theta_min_ = theta0_ - g_.bound * w;
  theta_max_ = theta0_ + g_.bound * w;
  Gamma_ = g_.gamma_theta * w.cwiseProduct(w);
  zero_n_ = Vec::Zero(n_);
  J_.resize(m_, n_);
}

std::unique_ptr<Controller> AdaptiveForce::clone() const {
  return std::make_unique<AdaptiveForce>(arm_, jacobian_.premultiply, surface_, reference_, g_, jacobian_.callback);
}

// Xdot_r = Xdot_d - alpha Q_X (X - X_d); qdot = J-hat^-1 Xdot_r (square) or
// J-hat^T (J-hat J-hat^T + d^2 I)^-1 Xdot_r; orthogonal: qdot_r = Q qdot + beta J-hat_phi^T dF with
// Q = I - J-hat_phi^T (J-hat_phi J-hat_phi^T)^-1 J-hat_phi.
void AdaptiveForce::reference_velocity(const CRef& q, const CRef& X, const CRef& dF, const Vec& X_d, const Vec& Xdot_d,
                                       Vec& qdot_r, Mat& Jphi) {
  estimate_jacobian(q, J_);
  Xv_ = X;
  surface_->normal(Xv_, N_);
  Jphi.noalias() = N_ * J_;
  surface_->tangent_projector(Xv_, QX_);
  dX_ = X - X_d;
  Xdot_r_ = Xdot_d;
  Xdot_r_.noalias() -= g_.alpha * (QX_ * dX_);
  if (m_ == n_) {
    lu_.compute(J_);
    qdot_u_ = lu_.solve(Xdot_r_);
  } else {
    JJt_.noalias() = J_ * J_.transpose();
    JJt_.diagonal().array() += g_.damping * g_.damping;
    lu_.compute(JJt_);
    tmp_m_ = lu_.solve(Xdot_r_);
    qdot_u_.noalias() = J_.transpose() * tmp_m_;
  }
  if (g_.reference_velocity == ReferenceVelocity::InverseJacobian) {
    qdot_r = qdot_u_;
    return;
  }
  G_.noalias() = Jphi * Jphi.transpose();
  Q_ = Mat::Identity(n_, n_);
  if (r_ == 1) {
    Q_.noalias() -= Jphi.transpose() * Jphi / G_(0, 0);
  } else {
    lu_r_.compute(G_);
    Q_.noalias() -= Jphi.transpose() * lu_r_.solve(Jphi);
  }
  qdot_r.noalias() = Q_ * qdot_u_;
  qdot_r.noalias() += g_.beta * (Jphi.transpose() * dF);
}

void AdaptiveForce::reference_regressor(const Vec& q, const Vec& v, const Vec& qdot_r, const Vec& qddot_r, Mat& Y) {
  data_->torque_regressor(q, zero_n_, qddot_r, Y);
  tmp_n_ = v + qdot_r;
  data_->torque_regressor(q, tmp_n_, zero_n_, Yt_);
  Y += 0.25 * Yt_;
  tmp_n_ = v - qdot_r;
  data_->torque_regressor(q, tmp_n_, zero_n_, Yt_);
  Y -= 0.25 * Yt_;
}

// q̈_r by the central difference of qdot_r along the measured motion, at fixed dF: (q ⊕ ±h v,
// X ± h Xdot), the desired X_d, Xdot_d at t ± h by their Taylor series to Xddot_d.
void AdaptiveForce::motion_terms(double t, const CRef& z, const Measurement& y) {
  if (cached_ && cache_t_ == t && cache_z_ == z && cache_q_ == y.q && cache_v_ == y.v) return;
  const Desired& d = reference_->sample_cached(t, desired_);
  const auto dF = z.head(r_);
  const double h = g_.fd_step;
  reference_velocity(y.q, y.X, dF, d.X, d.Xd, qdot_r_, Jphi_);
  // plus: X_d + h Xdot_d + h^2/2 Xddot_d, Xdot_d + h Xddot_d; minus: the same with -h.
  dXp_ = d.X + (h * d.Xd + 0.5 * h * h * d.Xdd);
  Xdp_ = d.Xd + h * d.Xdd;
  dXm_ = d.X - h * d.Xd + 0.5 * h * h * d.Xdd;
  Xdm_ = d.Xd - h * d.Xdd;
  tmp_n_ = h * y.v;
  data_->integrate(y.q, tmp_n_, qp_);
  tmp_n_ = -h * y.v;
  data_->integrate(y.q, tmp_n_, qm_);
  Xp_ = y.X + h * y.Xdot;
  Xm_ = y.X - h * y.Xdot;
  reference_velocity(qp_, Xp_, dF, dXp_, Xdp_, plus_, Jphi_tmp_);
  reference_velocity(qm_, Xm_, dF, dXm_, Xdm_, minus_, Jphi_tmp_);
  qddot_base_ = (plus_ - minus_) / (2.0 * h);
  q_ = y.q;
  v_ = y.v;
  reference_regressor(q_, v_, qdot_r_, qddot_base_, Y0_);
  if (beta() != 0.0) data_->torque_regressor(q_, zero_n_, zero_n_, Yg_);  // Y(q, 0, 0), for terms()
  S_ = y.v - qdot_r_;
  cached_ = true;
  cache_t_ = t;
  cache_z_ = z;
  cache_q_ = y.q;
  cache_v_ = y.v;
}

// Y_r is affine in q̈_r: the exact beta J-hat_phi^T dlambda part of q̈_r enters as
// Y(q, 0, delta) - Y(q, 0, 0).
void AdaptiveForce::terms(double t, const CRef& z, const Measurement& y) {
  motion_terms(t, z, y);
  const double b = beta();
  if (b == 0.0) {
    Y_ = Y0_;
    return;
  }
  const Desired& d = reference_->sample_cached(t, desired_);
  dlam_ = y.force - d.force;
  delta_.noalias() = b * (Jphi_.transpose() * dlam_);
  data_->torque_regressor(q_, zero_n_, delta_, Yt_);
  Y_ = Y0_ + Yt_ - Yg_;
}

void AdaptiveForce::projected_rate(const CRef& theta, const Vec& rate, Eigen::Ref<Vec> out) const {
  for (int i = 0; i < p_; ++i) {
    const bool hi = theta[i] >= theta_max_[i], lo = theta[i] <= theta_min_[i];
    const bool stop = (hi && rate[i] > 0) || (lo && rate[i] < 0);
    const double back = (std::min(theta_max_[i] - theta[i], 0.0) + std::max(theta_min_[i] - theta[i], 0.0)) /
                        g_.projection_time;
    out[i] = (stop ? 0.0 : rate[i]) + back;
  }
}

void AdaptiveForce::reset(double t0, const Measurement& y0, Vec& z0) {
  (void)t0, (void)y0;
  cached_ = false;
  desired_.valid = false;
  z0.resize(n_states());
  z0.head(r_).setZero();
  z0.tail(p_) = theta0_;
}

// tau = -K_d S + Y_r clip(theta-hat) + J-hat_phi^T (-lambda_d + eta dF).
void AdaptiveForce::torque(double t, const CRef& z, const Measurement& y, Vec& tau) {
  terms(t, z, y);
  const Desired& d = reference_->sample_cached(t, desired_);
  theta_ = z.tail(p_).cwiseMax(theta_min_).cwiseMin(theta_max_);
  dlam_ = g_.eta * z.head(r_) - d.force;
  tau.noalias() = -(g_.Kd * S_);
  tau.noalias() += Y_ * theta_;
  tau.noalias() += Jphi_.transpose() * dlam_;
}

// zdot = (lambda - lambda_d, Proj(-Gamma Y_r^T S)).
void AdaptiveForce::state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) {
  terms(t, z, y);
  const Desired& d = reference_->sample_cached(t, desired_);
  rate_.noalias() = Y_.transpose() * S_;
  rate_ = -Gamma_.cwiseProduct(rate_);
  zdot.resize(n_states());
  zdot.head(r_) = y.force - d.force;
  projected_rate(z.tail(p_), rate_, zdot.tail(p_));
}

void AdaptiveForce::pieces(double t, const CRef& z, const Measurement& y, Pieces& out) {
  torque(t, z, y, out.tau);
  state_derivative(t, z, y, out.zdot);
  const Desired& d = reference_->sample_cached(t, desired_);
  out.qdot_r = qdot_r_;
  out.qddot_r = qddot_base_ + beta() * (Jphi_.transpose() * (y.force - d.force));
  out.S = S_;
  out.Jphi = Jphi_;
  out.Y = Y_;
}

}  // namespace sf
