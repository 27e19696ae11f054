// Hybrid position/force control, line by line as tests/oracle_baselines.py (its numpy statement).
#include "hybrid.hpp"

#include <stdexcept>

namespace sf {

Hybrid::Hybrid(std::shared_ptr<const Arm> estimate, JacobianSource jacobian, std::shared_ptr<const Surface> surface,
               std::shared_ptr<const Reference> reference, HybridGains gains)
    : Baseline(std::move(estimate), std::move(jacobian), std::move(surface), std::move(reference)),
      g_(std::move(gains)) {
  for (const Mat* K : {&g_.Kp, &g_.Kv, &g_.Ki})
    if (K->rows() != m_ || K->cols() != m_) throw std::invalid_argument("Kp, Kv and Ki must be (m, m)");
  Jh_.resize(m_, n_);
}

std::unique_ptr<Controller> Hybrid::clone() const {
  return std::make_unique<Hybrid>(arm_, jacobian_, surface_, reference_, g_);
}

void Hybrid::reset(double, const Measurement&, Vec& z0) {
  desired_.valid = false;
  z0 = Vec::Zero(m_ + r_);
}

// S = I - Q_X, P = I - S; F_p = P (Kp P (X_d - X) + Kv P (Xdot_d - Xdot) + Ki int e_X),
// F_f = S (-N^T (lambda_d - KF dF)).
void Hybrid::task_force(double t, const CRef& z, const Measurement& y) {
  const Desired& d = reference_->sample_cached(t, desired_);
  surface_->tangent_projector(y.X, QX_);
  S_ = Mat::Identity(m_, m_) - QX_;
  P_ = Mat::Identity(m_, m_) - S_;
  surface_->normal(y.X, N_);
  const auto I_e = z.head(m_);
  const auto dF = z.tail(r_);
  e_.noalias() = P_ * (d.X - y.X);
  tmp_.noalias() = g_.Kp * e_;
  e_.noalias() = P_ * (d.Xd - y.Xdot);
  tmp_.noalias() += g_.Kv * e_;
  tmp_.noalias() += g_.Ki * I_e;
  F_p_.noalias() = P_ * tmp_;
  e_.noalias() = -(N_.transpose() * (d.force - g_.KF * dF));
  F_f_.noalias() = S_ * e_;
  F_ = F_p_ + F_f_;
}

void Hybrid::torque(double t, const CRef& z, const Measurement& y, Vec& tau) {
  task_force(t, z, y);
  estimate_jacobian(y.q, Jh_);
  tau.noalias() = Jh_.transpose() * F_;
  if (g_.gravity_compensation) {
    data_->gravity(y.q, grav_);
    tau += grav_;
  }
}

void Hybrid::state_derivative(double t, const CRef&, const Measurement& y, Vec& zdot) {
  const Desired& d = reference_->sample_cached(t, desired_);
  surface_->tangent_projector(y.X, QX_);
  zdot.resize(m_ + r_);
  zdot.head(m_).noalias() = QX_ * (d.X - y.X);
  zdot.tail(r_) = y.force - d.force;
}

void Hybrid::pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) {
  Vec tau;
  torque(t, z, y, tau);
  out.add_matrix("S", S_);
  out.add("F", F_);
  out.add("tau", tau);
}

}  // namespace sf
