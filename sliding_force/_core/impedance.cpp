// Impedance control, line by line as tests/oracle_baselines.py (its numpy statement).
#include "impedance.hpp"

#include <stdexcept>

namespace sf {

Impedance::Impedance(std::shared_ptr<const Arm> estimate, JacobianSource jacobian, std::shared_ptr<const Surface> surface,
                     std::shared_ptr<const Reference> reference, ImpedanceGains gains)
    : Baseline(std::move(estimate), std::move(jacobian), std::move(surface), std::move(reference)),
      g_(std::move(gains)) {
  for (const Mat* K : {&g_.stiffness, &g_.damping})
    if (K->rows() != m_ || K->cols() != m_) throw std::invalid_argument("stiffness and damping must be (m, m)");
  K_lu_.compute(g_.stiffness);
  Jh_.resize(m_, n_);
}

std::unique_ptr<Controller> Impedance::clone() const {
  return std::make_unique<Impedance>(arm_, jacobian_, surface_, reference_, g_);
}

void Impedance::reset(double, const Measurement&, Vec& z0) {
  desired_.valid = false;
  z0.resize(0);
}

// X0 = X_d - K^-1 N^T lambda_d, Xdot0 = Xdot_d; tau = J-hat^T (K (X0 - X) + D (Xdot0 - Xdot)) [+ g-hat].
void Impedance::torque(double t, const CRef&, const Measurement& y, Vec& tau) {
  const Desired& d = reference_->sample_cached(t, desired_);
  surface_->normal(y.X, N_);
  tmp_.noalias() = N_.transpose() * d.force;
  X0_ = d.X - K_lu_.solve(tmp_);
  tmp_ = X0_ - y.X;
  F_.noalias() = g_.stiffness * tmp_;
  tmp_ = d.Xd - y.Xdot;
  F_.noalias() += g_.damping * tmp_;
  estimate_jacobian(y.q, Jh_);
  tau.noalias() = Jh_.transpose() * F_;
  if (g_.gravity_compensation) {
    data_->gravity(y.q, grav_);
    tau += grav_;
  }
}

void Impedance::state_derivative(double, const CRef&, const Measurement&, Vec& zdot) { zdot.resize(0); }

void Impedance::pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) {
  Vec tau;
  torque(t, z, y, tau);
  out.add("X0", X0_);
  out.add("Xdot0", reference_->sample_cached(t, desired_).Xd);
  out.add("F", F_);
  out.add("tau", tau);
}

}  // namespace sf
