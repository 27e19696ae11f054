// Joint-space orthogonalized sliding PID force-position control (Parra-Vega & Arimoto 1996) with
// q_d(t) from inverse kinematics: sliding_force.controllers.JointSlidingPID, its equations there.
#pragma once

#include "baseline.hpp"

#include <atomic>
#include <memory>
#include <stdexcept>
#include <string>

namespace sf {
// Its gains, filled by field name from the Python controller (Kd has no default here: Python's is
// a scalar times I); the initialisers are the defaults (the paper's gains).
struct JointSlidingPIDGains {
  double alpha = 20.0;   // [1/s]
  Mat Kd;                // (n, n) [N m s/rad]
  double eta = 10.0;     // [1/s]
  double gamma_p = 5.0;  // [rad/s^2]
  double gamma_F = 4.0;  // [N]
  double beta = 2.0;     // [(rad/s)/(N s)]
  double kappa_p = 10.0;  // [1/s]
  double kappa_f = 10.0;  // [1/s]
  double mu = 1.0;        // [1/(N s)]
  Switching switching = Switching::Sign;
  double eps_p = 1e-3;    // [rad/s]
  double eps_f = 1e-3;    // [N s]
  double ik_tol = 1e-12;  // [m]
  double damping = 1e-6;  // [m], damped pseudo-inverse of a non-square J-hat
  // RobotModel.inverse_kinematics' damping [m] and iteration limit (its defaults, read there).
  double ik_damping = 1e-6;
  int ik_max_iter = 200;
};

// The inverse kinematics found no configuration within ik_tol of X_d(t).
struct UnreachableTarget : std::runtime_error {
  double residual;  // the smallest task-space distance reached [m]
  UnreachableTarget(const std::string& what, double res) : std::runtime_error(what), residual(res) {}
};

// The cost of the inverse kinematics since the last reset, shared by a law and its clones.
struct IKCount {
  std::atomic<long> solves{0}, iterations{0};
  std::atomic<long long> nanoseconds{0};
};

class JointSlidingPID final : public Baseline {
 public:
  // model: the kinematic model (f-hat for the IK, J-hat); jacobian: where J-hat comes from (baseline.hpp).
  JointSlidingPID(std::shared_ptr<const Arm> model, JacobianSource jacobian, std::shared_ptr<const Surface> surface,
                  std::shared_ptr<const Reference> reference, JointSlidingPIDGains gains,
                  std::shared_ptr<IKCount> count = nullptr);
  // z = (int sw(S_qp) [n], dF [r], int sw(S_qf) [r]).
  int n_states() const override { return n_ + 2 * r_; }
  std::unique_ptr<Controller> clone() const override;
  void reset(double t0, const Measurement& y0, Vec& z0) override;
  void torque(double t, const CRef& z, const Measurement& y, Vec& tau) override;
  void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) override;
  // qdot_r, Jphi, S_qf (nominal_reference), Q, S_p, S_dp, tau.
  void pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) override;
  // (q_d, qdot_d) at t, from the cache or a new IK solve warm-started from the last solution.
  void desired_joint(double t, Vec& q_d, Vec& qdot_d);
  // qddot_d = J-hat(q_d)^-1 (Xddot_d - Jdot qdot_d) (not used by the law; for desired_joint()).
  void desired_acceleration(double t, Vec& qddot_d);
  const IKCount& count() const { return *count_; }
  double ik_residual() const { return residual_; }

 private:
  void errors(double t, const Measurement& y);
  void inverse_kinematics(const Vec& X_target, Vec& q);

  JointSlidingPIDGains g_;
  std::shared_ptr<IKCount> count_;
  double t0_ = 0.0, residual_ = 0.0;
  Vec S_p0_, dF0_;
  // IK cache: the solution at cache_t_ and the next guess
  bool have_guess_ = false, cache_valid_ = false;
  double cache_t_ = 0.0;
  Vec q_guess_, q_d_, qdot_d_;
  // Workspace
  Mat N_, Jh_, Jphi_, Q_, A_m_;
  Vec Xk_, e_, dq_step_, q_next_, dq_, S_p_, S_dp_, S_qf_, S_vf_, qdot_r_, tmp_n_, f_, Jdq_;
};

}  // namespace sf
