// The plant (arm + surface + Baumgarte drift correction, and the realism options: saturation,
// joint friction, compliant contact), its terms at one state and the KKT solve, and one
// evaluation of plant and controller at a state.
//
// Plant realism (off by default; every effect exists once):
//   * the actuator stage (Plant::saturate): tau clipped to the effort limits before the plant;
//   * joint friction B0 qd + F_c tanh(qd / w) (Plant::friction), subtracted from tau in
//     PlantState::solve, so it acts in both control modes and every integrator;
//   * a compliant penalty contact lambda = max(0, k(-phi) - d phidot) beside the rigid KKT one
//     (PlantState::solve: H qdd = tau - (C qd + g) + J_phi^T lambda, no constraint).
// The sensor (sensor.hpp) and the delays act in the loop's sampled branch (loop.cpp).
#pragma once

#include "arm.hpp"
#include "controller.hpp"
#include "surfaces.hpp"

#include <memory>

namespace sf {
// The plant's options, one struct filled by field name from Python (sliding_force._core.plant:
// baumgarte from the Simulator, the rest from PlantOptions.engine_arguments; tests/test_core_plant.py
// checks that the names agree). baumgarte's initialiser is its one default (the Simulator's
// signature reads it); the others are the neutral "off" values: the realism options' defaults live
// in sliding_force.sim.realism.PlantOptions, whose encoding (names, URDF sources) the crossing converts.
struct PlantConfig {
  double baumgarte = 50.0;  // natural frequency of the Baumgarte drift correction [rad/s]
  // Joint friction tau_f = B0 qd + F_c tanh(qd / coulomb_width) (empty vectors: none).
  Vec viscous, coulomb;
  double coulomb_width = 0.0;  // [rad/s or m/s], > 0 with Coulomb friction
  // Torque saturation |tau_i| <= effort_i (empty: none).
  Vec effort;
  // Compliant contact lambda = max(0, k(-phi) - d phidot) instead of the rigid constraint.
  bool compliant = false;
  double stiffness = 0.0;  // [N/m]
  double damping = 0.0;    // [N s/m]
  // Unilateral rigid contact (contact.hpp): the constraint opens when lambda < 0 and closes at
  // touchdown through the impact law with restitution e in [0, 1]; a rebound slower than
  // capture_velocity [m/s] closes the contact (an inelastic impact: no endless bounces).
  bool unilateral = false;
  double restitution = 0.0;
  double capture_velocity = 1e-3;
};

// The plant: arm + surface, and its options.
struct Plant : PlantConfig {
  Plant(std::shared_ptr<const Arm> arm_, std::shared_ptr<const Surface> surface_, const PlantConfig& config)
      : PlantConfig(config), arm(std::move(arm_)), surface(std::move(surface_)) {}
  std::shared_ptr<const Arm> arm;
  std::shared_ptr<const Surface> surface;

  bool has_friction() const { return viscous.size() > 0 || coulomb.size() > 0; }
  // tau <- clip(tau, -effort, effort).
  void saturate(Vec& tau) const {
    if (effort.size() == 0) return;
    tau = tau.cwiseMax(-effort).cwiseMin(effort);
  }
  // The friction torque at qd (added to by the caller's zero vector): B0 qd + F_c tanh(qd / w).
  void friction(const CRef& v, Vec& out) const;
};

// One evaluation of the plant's terms at (q, v), and the KKT solve (or the compliant
// contact's free solve) for any torque. Friction is subtracted from the torque in solve().
class PlantState : public StateTerms {
 public:
  explicit PlantState(const Plant& plant);
  void terms(const CRef& q, const CRef& v);
  // Also compute R and omega in terms() (for a controller with an orientation channel).
  bool orientation = false;
  void solve(const Vec& tau, Vec& a, Vec& lam);
  ArmData& data() { return data_; }
  // An external wrench on the task frame (a push, sliding_force.sim.session): w = (f [m entries, N],
  // then n [3, N m, world] where the task has an orientation channel); solve() adds
  // tau_ext = J^T f + J_w^T n (the true J) to the torque. Empty: none.
  void set_wrench(const Vec& w);
  const Vec& wrench() const { return wrench_; }
  // Joint friction changed while a run goes on (checked as the constructor checks it).
  void set_friction(const Vec& viscous, const Vec& coulomb, double coulomb_width);
  const Surface& surface() const { return *surface_; }
  // Unilateral contact (contact.hpp): whether the constraint is open (free flight, lambda = 0).
  bool contact_open() const { return open_; }
  void set_contact_open(bool open) { open_ = open; }
  const Plant& plant() const { return plant_; }
  // Terms at the last state: StateTerms' X, Xdot, Jdq, dist, gamma, J, Jphi, and R (the task frame's rotation,
  // 9 entries column-major), omega (its world angular velocity), fric (the joint friction torque).
  Vec R, omega, fric;

 private:
  ArmData data_;
  std::shared_ptr<const Surface> surface_;
  const Plane* plane_ = nullptr;  // the surface when it is a plane (terms' one pass: ArmData::plane_state_terms)
  double w_;
  bool open_ = false;
  Plant plant_;
  Vec lam_c_, tau_eff_, wrench_;
  [[gnu::noinline]] void solve_general(const Vec& tau, Vec& a, Vec& lam);  // friction, a wrench or no KKT
  Mat Jw_;
};


struct Stage {
  Vec a, zdot, tau, lam;
};

// tests/oracle.py's _evaluate after the plant's terms at (q, v): torque (with the previous force) or
// the held torque, the KKT solve, and (continuous) zdot with the consistent force.
void evaluate_at(PlantState& ps, Controller& ctrl, double t, const CRef& q, const CRef& v, const CRef& z,
                 const Vec* tau_hold, const Vec& force_prev, Stage& out);
// evaluate_at under a held torque (which reads neither the state nor the controller): the torque
// saturated, the KKT solve (out.zdot untouched).
void evaluate_held(PlantState& ps, const Vec& tau_hold, Stage& out);


// One evaluation for a checking path driven from Python (scipy's solve_ivp):
// (qdd, zdot, tau, lambda) at (t, q, v, z) with the torque held (hold != nullptr) or computed.
struct Evaluation {
  Vec a, zdot, tau, lam;
};
void evaluate(PlantState& ps, Controller& ctrl, double t, const CRef& q, const CRef& v, const CRef& z,
              const Vec* tau_hold, const Vec& force_prev, Evaluation& out);


}  // namespace sf
