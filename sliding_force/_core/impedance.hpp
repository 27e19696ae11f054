// Cartesian impedance control with gravity compensation (Hogan 1985):
// sliding_force.controllers.ImpedanceControl, its equations there.
#pragma once

#include "baseline.hpp"

#include <memory>

namespace sf {
// Its gains, filled by field name from the Python controller (the matrices have no default here:
// Python's are scalars times I).
struct ImpedanceGains {
  Mat stiffness;  // K (m, m) [N/m], SPD
  Mat damping;    // D (m, m) [N s/m]
  bool gravity_compensation = true;
};

class Impedance final : public Baseline {
 public:
  // estimate: J-hat and g-hat; jacobian: where J-hat comes from (baseline.hpp).
  Impedance(std::shared_ptr<const Arm> estimate, JacobianSource jacobian, std::shared_ptr<const Surface> surface,
            std::shared_ptr<const Reference> reference, ImpedanceGains gains);
  int n_states() const override { return 0; }
  std::unique_ptr<Controller> clone() const override;
  void reset(double t0, const Measurement& y0, Vec& z0) override;
  void torque(double t, const CRef& z, const Measurement& y, Vec& tau) override;
  void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) override;
  // X0, Xdot0 (virtual_target), F, tau.
  void pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) override;

 private:
  ImpedanceGains g_;
  Eigen::PartialPivLU<Mat> K_lu_;
  Mat N_, Jh_;
  Vec X0_, F_, tmp_, grav_;
};

}  // namespace sf
