// First-order sliding mode, line by line as tests/oracle_baselines.py (its numpy statement).
#include "first_order_smc.hpp"

#include <stdexcept>

namespace sf {

FirstOrderSMC::FirstOrderSMC(std::shared_ptr<const Arm> estimate, JacobianSource jacobian,
                             std::shared_ptr<const Surface> surface, std::shared_ptr<const Reference> reference,
                             FirstOrderSMCGains gains)
    : Baseline(std::move(estimate), std::move(jacobian), std::move(surface), std::move(reference)),
      g_(std::move(gains)) {
  check_Kd(g_.Kd);
  const int size = g_.switching_space == SwitchingSpace::Joint ? n_ : m_;
  if (g_.Ks.size() != size) throw std::invalid_argument("Ks must have n (joint) or m (tangent) entries");
  Jh_.resize(m_, n_);
}

std::unique_ptr<Controller> FirstOrderSMC::clone() const {
  return std::make_unique<FirstOrderSMC>(arm_, jacobian_, surface_, reference_, g_);
}

void FirstOrderSMC::reset(double, const Measurement&, Vec& z0) {
  desired_.valid = false;
  z0 = Vec::Zero(r_);
}

// qdot_r = J-hat^-1 Q_X (Xdot_d - alpha dX) + beta J-hat_phi^T dF, S-hat = qdot - qdot_r.
void FirstOrderSMC::sliding_variable(double t, const CRef& z, const Measurement& y) {
  const Desired& d = reference_->sample_cached(t, desired_);
  surface_->tangent_projector(y.X, QX_);
  surface_->normal(y.X, N_);
  estimate_jacobian(y.q, Jh_);
  Jphi_.noalias() = N_ * Jh_;
  tmp_m_ = d.Xd - g_.alpha * (y.X - d.X);
  tmp_m2_.noalias() = QX_ * tmp_m_;
  solve_or_pinv(Jh_, tmp_m2_, g_.damping, u_);
  qdot_r_ = u_;
  qdot_r_.noalias() += g_.beta * (Jphi_.transpose() * z);
  S_hat_ = y.v - qdot_r_;
}

// tau = -Kd S-hat + tau_sw + J-hat_phi^T (-lambda_d + eta dF) [+ g-hat], with
// tau_sw = -J-hat^T Q_X (K_s sgn(Q_X J-hat S-hat)) (tangent) or -K_s sgn(S-hat) (joint).
void FirstOrderSMC::torque(double t, const CRef& z, const Measurement& y, Vec& tau) {
  sliding_variable(t, z, y);
  const Desired& d = reference_->sample_cached(t, desired_);
  if (g_.switching_space == SwitchingSpace::Joint) {
    sw_.resize(n_);
    switching(Switching::Sign, S_hat_, 1.0, sw_);
    tau_sw_ = -(g_.Ks.cwiseProduct(sw_));
  } else {
    tmp_m_.noalias() = Jh_ * S_hat_;
    tmp_m2_.noalias() = QX_ * tmp_m_;
    sw_.resize(m_);
    switching(Switching::Sign, tmp_m2_, 1.0, sw_);
    tmp_m_ = g_.Ks.cwiseProduct(sw_);
    tmp_m2_.noalias() = QX_ * tmp_m_;
    tau_sw_.noalias() = -(Jh_.transpose() * tmp_m2_);
  }
  tau.noalias() = -(g_.Kd * S_hat_);
  tau += tau_sw_;
  tau.noalias() += Jphi_.transpose() * (g_.eta * z - d.force);
  if (g_.gravity_compensation) {
    data_->gravity(y.q, grav_);
    tau += grav_;
  }
}

void FirstOrderSMC::state_derivative(double t, const CRef&, const Measurement& y, Vec& zdot) {
  zdot = y.force - reference_->sample_cached(t, desired_).force;
}

void FirstOrderSMC::pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) {
  Vec tau;
  torque(t, z, y, tau);
  out.add("S_hat", S_hat_);
  out.add_matrix("Jh", Jh_);
  out.add_matrix("Jphi", Jphi_);
  out.add_matrix("Q_X", QX_);
  out.add("tau_sw", tau_sw_);
  out.add("tau", tau);
}

}  // namespace sf
