// Constrained computed torque, line by line as tests/oracle_baselines.py (its numpy statement).
#include "computed_torque.hpp"

#include <stdexcept>

namespace sf {

ComputedTorque::ComputedTorque(std::shared_ptr<const Arm> model, Mat premultiply, std::shared_ptr<const Surface> surface,
                               std::shared_ptr<const Reference> reference, ComputedTorqueGains gains)
    : Baseline(std::move(model), JacobianSource{std::move(premultiply), nullptr}, std::move(surface),
               std::move(reference)),
      g_(gains) {
  J_.resize(m_, n_);
  Xm_.resize(m_);
  Jdq_.resize(m_);
  zero_m_ = Vec::Zero(m_);
}

std::unique_ptr<Controller> ComputedTorque::clone() const {
  return std::make_unique<ComputedTorque>(arm_, jacobian_.premultiply, surface_, reference_, g_);
}

void ComputedTorque::reset(double, const Measurement&, Vec& z0) {
  desired_.valid = false;
  z0 = Vec::Zero(r_);
}

void ComputedTorque::task_acceleration(double t, const Measurement& y) {
  const Desired& d = reference_->sample_cached(t, desired_);
  surface_->tangent_projector(y.X, QX_);
  surface_->normal(y.X, N_);
  rhs_ = d.Xdd - g_.Kv * (y.Xdot - d.Xd) - g_.Kp * (y.X - d.X);
  a_X_.noalias() = QX_ * rhs_;
  // Ndot Xdot: the surface's drift with J-dot qdot = 0 (and J_phi = N J with it).
  surface_->constraint_terms(y.X, y.Xdot, J_, zero_m_, dist_, Jphi_, drift_);
  const Mat NNt = N_ * N_.transpose();
  const Vec w = NNt.partialPivLu().solve(drift_);
  a_X_.noalias() -= N_.transpose() * w;
}

void ComputedTorque::torque(double t, const CRef& z, const Measurement& y, Vec& tau) {
  data_->dynamics_terms(y.q, y.v, Xm_, J_, Jdq_);
  data_->mass_and_bias(H_, b_);
  if (premultiplied()) {  // J-hat = (I + Delta) J, J-hat-dot qdot = (I + Delta) Jdot qdot
    Jraw_ = J_;
    J_.noalias() = jacobian_.premultiply * Jraw_;
    Jdq_raw_ = Jdq_;
    Jdq_.noalias() = jacobian_.premultiply * Jdq_raw_;
  }
  task_acceleration(t, y);
  rhs_ = a_X_ - Jdq_;
  solve_or_pinv(J_, rhs_, g_.damping, qdd_);
  const Desired& d = reference_->sample_cached(t, desired_);
  lam_c_ = d.force - g_.KI * z;
  tau.noalias() = H_ * qdd_;
  tau += b_;
  tau.noalias() -= Jphi_.transpose() * lam_c_;
}

void ComputedTorque::state_derivative(double t, const CRef&, const Measurement& y, Vec& zdot) {
  zdot = y.force - reference_->sample_cached(t, desired_).force;
}

void ComputedTorque::pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) {
  Vec tau;
  torque(t, z, y, tau);
  out.add("a_X", a_X_);
  out.add("qdd", qdd_);
  out.add("lambda_c", lam_c_);
  out.add("tau", tau);
}

}  // namespace sf
