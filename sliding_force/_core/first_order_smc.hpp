// First-order (discontinuous) sliding mode on the paper's sliding variable (Utkin 1977; Slotine
// & Li 1991, ch. 7): sliding_force.controllers.FirstOrderSlidingMode, its equations there.
#pragma once

#include "baseline.hpp"

#include <memory>

namespace sf {
// Where -K_s sgn(.) switches: on the tangential task velocity Q_X J-hat S-hat, or on S-hat itself.
enum class SwitchingSpace { Tangent = 0, Joint = 1 };

// Its gains, filled by field name from the Python controller (Kd and Ks have no default here:
// Python's are scalars); the initialisers are the defaults.
struct FirstOrderSMCGains {
  double alpha = 20.0;  // [1/s]
  Mat Kd;               // (n, n) [N m s/rad]
  Vec Ks;               // (m,) [N] (tangent) or (n,) [N m] (joint)
  double eta = 10.0;    // [1/s]
  double beta = 2.0;    // [(rad/s)/(N s)]
  SwitchingSpace switching_space = SwitchingSpace::Tangent;
  bool gravity_compensation = true;
  double damping = 1e-6;  // [m], damped pseudo-inverse of a non-square J-hat
};

class FirstOrderSMC final : public Baseline {
 public:
  // estimate: J-hat (and g-hat); jacobian: where J-hat comes from (baseline.hpp).
  FirstOrderSMC(std::shared_ptr<const Arm> estimate, JacobianSource jacobian, std::shared_ptr<const Surface> surface,
                std::shared_ptr<const Reference> reference, FirstOrderSMCGains gains);
  // z = dF (r).
  int n_states() const override { return r_; }
  std::unique_ptr<Controller> clone() const override;
  void reset(double t0, const Measurement& y0, Vec& z0) override;
  void torque(double t, const CRef& z, const Measurement& y, Vec& tau) override;
  void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) override;
  // S_hat, Jh, Jphi, Q_X (sliding_variable), tau_sw (switching_torque), tau.
  void pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) override;

 private:
  void sliding_variable(double t, const CRef& z, const Measurement& y);

  FirstOrderSMCGains g_;
  Mat QX_, N_, Jh_, Jphi_;
  Vec u_, qdot_r_, S_hat_, tau_sw_, sw_, tmp_m_, tmp_m2_, grav_;
};

}  // namespace sf
