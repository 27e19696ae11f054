// The regressor baselines the paper argues against: Slotine-Li adaptive control on the constrained
// task with a force PI term and projected gradient adaptation (sliding_force.controllers.
// AdaptiveForcePosition), and its approximate-Jacobian variant (ApproximateJacobianAdaptive:
// q̇_r through J-hat^-1, beta = 0). Equations and sources: docs/baselines.md; the numpy statement
// of every line is the oracle in tests/adaptive_oracle.py.
#pragma once

#include "task_law.hpp"

#include <memory>

namespace sf {

// The two joint reference velocities: Q J-hat^-1 Xdot_r + beta J-hat_phi^T dF (orthogonal, the
// paper's eq. 15 with gamma_F = 0) or J-hat^-1 Xdot_r (inverse_jacobian).
enum class ReferenceVelocity { Orthogonal = 0, InverseJacobian = 1 };

// Every gain and option of the law, filled by field name from the Python controller
// (sliding_force._core.fill); the initialisers are the one statement of each default (the Python
// signatures read them from a default-constructed struct). Units in AdaptiveForcePosition's docstring.
struct AdaptiveGains {
  double alpha = 20.0;
  Mat Kd;  // (n, n); Python's default is a scalar times I
  double eta = 10.0;
  double beta = 0.5;
  double gamma_theta = 10.0;
  double bound = 1.0;
  double bound_floor = 0.05;
  double projection_time = 0.01;
  double fd_step = 1e-6;
  double damping = 1e-6;
  ReferenceVelocity reference_velocity = ReferenceVelocity::Orthogonal;
};

class AdaptiveForce final : public TaskLaw {
 public:
  using JacobianFn = JacobianSource::Fn;
  // estimate: the controller's model (J-hat, the regressor and theta-hat(t0) = its inertial
  // parameters); premultiply: (I + Delta) of J-hat = (I + Delta) J, empty for none; jacobian: an
  // optional J-hat(q) from elsewhere (a Python model that overrides jacobian()).
  AdaptiveForce(std::shared_ptr<const Arm> estimate, Mat premultiply, std::shared_ptr<const Surface> surface,
                std::shared_ptr<const Reference> reference, AdaptiveGains gains, JacobianFn jacobian = nullptr);
  // z = (dF [r], theta-hat [10 N]).
  int n_states() const override { return r_ + p_; }
  std::unique_ptr<Controller> clone() const override;
  void reset(double t0, const Measurement& y0, Vec& z0) override;
  void torque(double t, const CRef& z, const Measurement& y, Vec& tau) override;
  void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) override;

  // Pieces of the law (the Python class's methods; tests check each against the oracle).
  // qdot_r and J-hat_phi at (q, X, dF) with the desired (X_d, Xdot_d).
  void reference_velocity(const CRef& q, const CRef& X, const CRef& dF, const Vec& X_d, const Vec& Xdot_d,
                          Vec& qdot_r, Mat& Jphi);
  struct Pieces {
    Vec qdot_r, qddot_r, S, tau, zdot;
    Mat Jphi, Y;
  };
  void pieces(double t, const CRef& z, const Measurement& y, Pieces& out);
  // The box projection of an adaptation rate (with the pull-back of a state past its bound).
  void projected_rate(const CRef& theta, const Vec& rate, Eigen::Ref<Vec> out) const;
  // Y_r(q, v, qdot_r, qddot_r) of the estimate (three regressor calls, polarisation of C).
  void reference_regressor(const Vec& q, const Vec& v, const Vec& qdot_r, const Vec& qddot_r, Mat& Y);
  const Vec& theta0() const { return theta0_; }
  const Vec& theta_min() const { return theta_min_; }
  const Vec& theta_max() const { return theta_max_; }
  const Vec& Gamma_diag() const { return Gamma_; }
  const AdaptiveGains& gains() const { return g_; }

 private:
  // Everything that does not depend on the measured force (cached for one (t, z, q, v): the loop
  // asks for the torque and then for zdot at the same state with another force): qdot_r_,
  // qddot_base_ (qddot_r without beta J-hat_phi^T dlambda), Jphi_, Y0_, S_.
  void motion_terms(double t, const CRef& z, const Measurement& y);
  // After motion_terms: Y_ at the measured force (Y0 + the H part of beta J-hat_phi^T dlambda,
  // Y(q, 0, delta) - Y(q, 0, 0), the second kept by motion_terms).
  void terms(double t, const CRef& z, const Measurement& y);
  double beta() const { return g_.reference_velocity == ReferenceVelocity::Orthogonal ? g_.beta : 0.0; }

  AdaptiveGains g_;
  int p_;
  Vec theta0_, theta_min_, theta_max_, Gamma_;
  // Cache key of motion_terms
  bool cached_ = false;
  double cache_t_ = 0.0;
  Vec cache_z_, cache_q_, cache_v_;
  // Motion terms and workspace
  Vec qdot_r_, qddot_base_, S_, plus_, minus_, qp_, qm_, Xp_, Xm_, Xdp_, Xdm_, dXp_, dXm_, tmp_n_, zero_n_, delta_,
      Xdot_r_, dX_, qdot_u_, theta_, rate_, dlam_, Xv_, tmp_m_, q_, v_;
  Mat Jphi_, Jphi_tmp_, Y0_, Y_, Yt_, Yg_, J_, N_, QX_, JJt_, G_, Q_;
  Eigen::PartialPivLU<Mat> lu_, lu_r_;
};

}  // namespace sf
