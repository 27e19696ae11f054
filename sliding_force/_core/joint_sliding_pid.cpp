// The joint-space sliding PID, line by line as tests/oracle_baselines.py (its numpy statement);
// the inverse kinematics as sliding_force.model.robot.RobotModel.inverse_kinematics.
#include "joint_sliding_pid.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace sf {

JointSlidingPID::JointSlidingPID(std::shared_ptr<const Arm> model, JacobianSource jacobian,
                                 std::shared_ptr<const Surface> surface, std::shared_ptr<const Reference> reference,
                                 JointSlidingPIDGains gains, std::shared_ptr<IKCount> count)
    : Baseline(std::move(model), std::move(jacobian), std::move(surface), std::move(reference)),
      g_(std::move(gains)),
      count_(count ? std::move(count) : std::make_shared<IKCount>()) {
  if (nq_ != n_) throw std::invalid_argument("the joint-space sliding PID needs nq == nv (q - q_d is a plain difference)");
  check_Kd(g_.Kd);
  S_p0_ = Vec::Zero(n_);
  dF0_ = Vec::Zero(r_);
  Jh_.resize(m_, n_);
  Xk_.resize(m_);
}

std::unique_ptr<Controller> JointSlidingPID::clone() const {
  return std::make_unique<JointSlidingPID>(arm_, jacobian_, surface_, reference_, g_, count_);
}

// Damped Newton from q (the last solution): q <- q (+) J-hat^T (J-hat J-hat^T + d^2 I)^-1 (X - f(q)),
// the step limited to 0.5; stops at |X - f(q)| <= ik_tol.
void JointSlidingPID::inverse_kinematics(const Vec& X_target, Vec& q) {
  double err = 0.0;
  for (int k = 0; k < g_.ik_max_iter; ++k) {
    data_->position(q, Xk_);
    e_ = X_target - Xk_;
    err = e_.norm();
    if (err <= g_.ik_tol) {
      count_->iterations += k;
      residual_ = err;
      return;
    }
    estimate_jacobian(q, Jh_);
    A_m_.noalias() = Jh_ * Jh_.transpose();
    A_m_.diagonal().array() += g_.ik_damping * g_.ik_damping;
    const Vec w = A_m_.partialPivLu().solve(e_);
    dq_step_.noalias() = Jh_.transpose() * w;
    const double step = dq_step_.norm();
    if (step > 0.5) dq_step_ *= 0.5 / step;
    data_->integrate(q, dq_step_, q_next_);
    q = q_next_;
  }
  residual_ = err;
  std::ostringstream msg;
  msg.precision(17);
  msg << "the task frame cannot reach X = [";
  for (int i = 0; i < X_target.size(); ++i) msg << (i ? ", " : "") << X_target[i];
  char tail[160];
  std::snprintf(tail, sizeof tail, "] from the given guess: the closest it got is %.3g m away after %d iterations. ",
                err, g_.ik_max_iter);
  msg << tail << "Move the target into the workspace or give a better q_guess.";
  throw UnreachableTarget(msg.str(), err);
}

void JointSlidingPID::desired_joint(double t, Vec& q_d, Vec& qdot_d) {
  if (cache_valid_ && cache_t_ == t) {
    q_d = q_d_;
    qdot_d = qdot_d_;
    return;
  }
  const Desired& d = reference_->sample_cached(t, desired_);
  const auto start = std::chrono::steady_clock::now();
  Vec q = q_guess_;
  inverse_kinematics(d.X, q);
  count_->solves += 1;
  estimate_jacobian(q, Jh_);
  solve_or_pinv(Jh_, d.Xd, g_.damping, qdot_d_);
  count_->nanoseconds +=
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count();
  q_d_ = q;
  q_guess_ = q;
  cache_t_ = t;
  cache_valid_ = true;
  q_d = q_d_;
  qdot_d = qdot_d_;
}

void JointSlidingPID::desired_acceleration(double t, Vec& qddot_d) {
  Vec q_d, qdot_d, X(m_);
  desired_joint(t, q_d, qdot_d);
  const Desired& d = reference_->sample_cached(t, desired_);
  Mat J(m_, n_);
  Jdq_.resize(m_);
  data_->dynamics_terms(q_d, qdot_d, X, J, Jdq_);  // the model's own J and Jdot qdot_d (no (I + Delta))
  const Vec rhs = d.Xdd - Jdq_;
  solve_or_pinv(J, rhs, g_.damping, qddot_d);
}

// Q = I - J-hat_phi^T (J-hat_phi J-hat_phi^T)^-1 J-hat_phi, S_p = Q (dqdot + alpha dq),
// S_dp = S_p(t0) e^{-kappa_p (t - t0)}; leaves q_d_, qdot_d_, dq_, Jphi_, Q_.
void JointSlidingPID::errors(double t, const Measurement& y) {
  Vec q_d, qdot_d;
  desired_joint(t, q_d, qdot_d);
  surface_->normal(y.X, N_);
  estimate_jacobian(y.q, Jh_);
  Jphi_.noalias() = N_ * Jh_;
  const Mat JJt = Jphi_ * Jphi_.transpose();
  Q_ = Mat::Identity(n_, n_);
  Q_.noalias() -= Jphi_.transpose() * JJt.partialPivLu().solve(Jphi_);
  dq_ = y.q - q_d_;
  tmp_n_ = (y.v - qdot_d_) + g_.alpha * dq_;
  S_p_.noalias() = Q_ * tmp_n_;
  S_dp_ = S_p0_ * std::exp(-g_.kappa_p * (t - t0_));
}

void JointSlidingPID::reset(double t0, const Measurement& y0, Vec& z0) {
  t0_ = t0;
  desired_.valid = false;
  q_guess_ = y0.q;
  cache_valid_ = false;
  count_->solves = 0;
  count_->iterations = 0;
  count_->nanoseconds = 0;
  S_p0_.setZero();
  dF0_.setZero();
  errors(t0, y0);
  S_p0_ = S_p_;
  z0 = Vec::Zero(n_states());
}

// qdot_r = Q (qdot_d - alpha dq + S_dp - gamma_p int sw(S_qp)) + beta J-hat_phi^T S_vf;
// tau = -Kd (qdot - qdot_r) + J-hat_phi^T (-lambda_d + eta dF + gamma_F (tanh(mu S_qf) + eta I_f)).
void JointSlidingPID::torque(double t, const CRef& z, const Measurement& y, Vec& tau) {
  const auto I_p = z.head(n_);
  const auto dF = z.segment(n_, r_);
  const auto I_f = z.tail(r_);
  errors(t, y);
  S_qf_ = dF - dF0_ * std::exp(-g_.kappa_f * (t - t0_));
  S_vf_ = S_qf_ + g_.gamma_F * I_f;
  tmp_n_ = qdot_d_ - g_.alpha * dq_ + S_dp_ - g_.gamma_p * I_p;
  qdot_r_.noalias() = Q_ * tmp_n_;
  qdot_r_.noalias() += g_.beta * (Jphi_.transpose() * S_vf_);
  const Desired& d = reference_->sample_cached(t, desired_);
  f_.resize(r_);
  for (int i = 0; i < r_; ++i)
    f_[i] = -d.force[i] + g_.eta * dF[i] + g_.gamma_F * (std::tanh(g_.mu * S_qf_[i]) + g_.eta * I_f[i]);
  tmp_n_ = y.v - qdot_r_;
  tau.noalias() = -(g_.Kd * tmp_n_);
  tau.noalias() += Jphi_.transpose() * f_;
}

// zdot = (sw(S_p - S_dp), lambda - lambda_d, sw(S_qf)).
void JointSlidingPID::state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) {
  errors(t, y);
  S_qf_ = z.segment(n_, r_) - dF0_ * std::exp(-g_.kappa_f * (t - t0_));
  const Desired& d = reference_->sample_cached(t, desired_);
  zdot.resize(n_states());
  const Vec S_qp = S_p_ - S_dp_;
  switching(g_.switching, S_qp, g_.eps_p, zdot.head(n_));
  zdot.segment(n_, r_) = y.force - d.force;
  switching(g_.switching, S_qf_, g_.eps_f, zdot.tail(r_));
}

void JointSlidingPID::pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) {
  Vec tau;
  torque(t, z, y, tau);
  out.add("qdot_r", qdot_r_);
  out.add_matrix("Jphi", Jphi_);
  out.add("S_qf", S_qf_);
  out.add_matrix("Q", Q_);
  out.add("S_p", S_p_);
  out.add("S_dp", S_dp_);
  out.add("tau", tau);
}

}  // namespace sf
