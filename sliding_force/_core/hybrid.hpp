// Raibert-Craig hybrid position/force control with a selection matrix (1981):
// sliding_force.controllers.HybridPositionForce, its equations there.
#pragma once

#include "baseline.hpp"

#include <memory>

namespace sf {
// Its gains, filled by field name from the Python controller (the matrices have no default here:
// Python's are scalars times I); the initialisers are the defaults.
struct HybridGains {
  Mat Kp, Kv, Ki;  // (m, m) [N/m], [N s/m], [N/(m s)]
  double KF = 10.0;  // [1/s]
  bool gravity_compensation = false;
};

class Hybrid final : public Baseline {
 public:
  // estimate: J-hat (and g-hat); jacobian: where J-hat comes from (baseline.hpp).
  Hybrid(std::shared_ptr<const Arm> estimate, JacobianSource jacobian, std::shared_ptr<const Surface> surface,
         std::shared_ptr<const Reference> reference, HybridGains gains);
  // z = (int e_X [m], dF [r]).
  int n_states() const override { return m_ + r_; }
  std::unique_ptr<Controller> clone() const override;
  void reset(double t0, const Measurement& y0, Vec& z0) override;
  void torque(double t, const CRef& z, const Measurement& y, Vec& tau) override;
  void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) override;
  // S (selection_matrix), F (task_force = F_p + F_f), tau.
  void pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) override;

 private:
  void task_force(double t, const CRef& z, const Measurement& y);

  HybridGains g_;
  Mat QX_, S_, P_, N_, Jh_;
  Vec e_, tmp_, F_p_, F_f_, F_, grav_;
};

}  // namespace sf
