// Constrained computed torque with a force integrator (McClamroch & Wang 1988; Yoshikawa 1987):
// sliding_force.controllers.ConstrainedComputedTorque, its equations there.
#pragma once

#include "baseline.hpp"

#include <memory>

namespace sf {
// Its gains, filled by field name from the Python controller; the initialisers are the defaults.
struct ComputedTorqueGains {
  double Kp = 400.0;      // [1/s^2]
  double Kv = 40.0;       // [1/s]
  double KI = 10.0;       // [1/s]
  double damping = 1e-6;  // [m], damped pseudo-inverse of a non-square J
};

class ComputedTorque final : public Baseline {
 public:
  // model: the controller's model (H, C qd + g, J, Jdot qdot: its own, not the plant's); premultiply:
  // (I + Delta) of J-hat = (I + Delta) J (and so J-hat-dot qdot = (I + Delta) Jdot qdot, Delta being
  // constant), empty for none. No callback: J-hat-dot qdot could not follow it.
  ComputedTorque(std::shared_ptr<const Arm> model, Mat premultiply, std::shared_ptr<const Surface> surface,
                 std::shared_ptr<const Reference> reference, ComputedTorqueGains gains);
  // z = dF (r).
  int n_states() const override { return r_; }
  std::unique_ptr<Controller> clone() const override;
  void reset(double t0, const Measurement& y0, Vec& z0) override;
  void torque(double t, const CRef& z, const Measurement& y, Vec& tau) override;
  void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) override;
  // a_X (task_acceleration), qdd (q-ddot*), lambda_c (force_command), tau.
  void pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) override;

 private:
  // a_X = Q_X (Xdd_d - Kv dXdot - Kp dX) - N^T (N N^T)^-1 Ndot Xdot, after the model's terms at y.
  void task_acceleration(double t, const Measurement& y);

  ComputedTorqueGains g_;
  Mat J_, H_, N_, QX_, Jphi_;
  Vec Xm_, Jdq_, Jdq_raw_, b_, zero_m_, dist_, drift_, a_X_, rhs_, qdd_, lam_c_;
};

}  // namespace sf
