// The plant's terms at one state, the KKT (or compliant) solve, one evaluation of plant and controller.
#include "plant_state.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace sf {
// ---------------------------------------------------------------------------------------
// The plant

PlantState::PlantState(const Plant& plant)
    : data_(plant.arm), surface_(plant.surface), w_(plant.baumgarte), plant_(plant) {
  const int m = data_.m(), n = data_.nv();
  X.resize(m);
  Xdot.resize(m);
  Jdq.resize(m);
  J.resize(m, n);
  if (surface_->dim != m) throw std::invalid_argument("the surface's dimension differs from the task's");
  plane_ = dynamic_cast<const Plane*>(surface_.get());
  for (const Vec* p : {&plant.viscous, &plant.coulomb, &plant.effort})
    if (p->size() != 0 && p->size() != n)
      throw std::invalid_argument("friction and effort vectors need one entry per joint velocity (" +
                                  std::to_string(n) + "); got " + std::to_string(p->size()));
  if (plant.coulomb.size() != 0 && !(plant.coulomb_width > 0))
    throw std::invalid_argument("Coulomb friction needs its smoothing width coulomb_width > 0 [rad/s]");
  if (plant.compliant && !(plant.stiffness > 0 && plant.damping >= 0))
    throw std::invalid_argument("a compliant contact needs stiffness > 0 and damping >= 0");
  if (plant.unilateral && plant.compliant)
    throw std::invalid_argument("a contact is unilateral (rigid) or compliant, not both");
  if (plant.unilateral && !(plant.restitution >= 0 && plant.restitution <= 1 && plant.capture_velocity >= 0))
    throw std::invalid_argument("a unilateral contact needs restitution in [0, 1] and capture_velocity >= 0");
  if (plant.unilateral && surface_->r != 1)
    throw std::invalid_argument("a unilateral contact takes a surface of one constraint (r = 1)");
}

void Plant::friction(const CRef& v, Vec& out) const {
  out = Vec::Zero(v.size());
  if (viscous.size()) out += viscous.cwiseProduct(v);
  if (coulomb.size())
    for (Eigen::Index i = 0; i < v.size(); ++i) out[i] += coulomb[i] * std::tanh(v[i] / coulomb_width);
}

// d, J_phi and gamma = Jdot_phi qd + 2 w J_phi qd + w^2 d (tests/oracle.py's _terms); compliant:
// lambda = max(0, k(-d) - c J_phi qd) at this state (d = phi/|grad phi|, so J_phi qd = d-dot).
void PlantState::terms(const CRef& q, const CRef& v) {
  // A plane and the rigid contact closed: the arm's terms, Xdot, the constraint row, gamma and the
  // factorisation in one call at the arm's sizes (the same arithmetic as below).
  if (plane_ != nullptr && !open_ && !plant_.compliant &&
      data_.plane_state_terms(q, v, plane_->unit_normal(), plane_->offset(), w_, *this)) {
    if (orientation) data_.frame_orientation(v, R, omega);
    if (plant_.has_friction()) plant_.friction(v, fric);
    if (wrench_.size() > X.size()) data_.angular_jacobian(Jw_);
    return;
  }
  data_.dynamics_terms(q, v, X, J, Jdq);
  // Small sizes: coefficient loops (Eigen's dynamic-size products cost more than the arithmetic here).
  const Eigen::Index m = J.rows(), n = J.cols();
  for (Eigen::Index i = 0; i < m; ++i) {
    double s = 0.0;
    for (Eigen::Index k = 0; k < n; ++k) s += J(i, k) * v[k];
    Xdot[i] = s;
  }
  if (orientation) data_.frame_orientation(v, R, omega);
  surface_->constraint_terms(X, Xdot, J, Jdq, dist, Jphi, gamma);
  if (open_) {
    data_.factorise_mass();
    lam_c_ = Vec::Zero(dist.size());
  } else if (!plant_.compliant) {
    for (Eigen::Index i = 0; i < Jphi.rows(); ++i) {  // gamma += 2 w J_phi qd + w^2 d
      double s = 0.0;
      for (Eigen::Index k = 0; k < n; ++k) s += Jphi(i, k) * v[k];
      gamma[i] += (2.0 * w_) * s + (w_ * w_) * dist[i];
    }
    data_.factorise_constraint(Jphi);
  } else {
    data_.factorise_mass();
    lam_c_.noalias() = -plant_.damping * (Jphi * v);
    lam_c_ -= plant_.stiffness * dist;
    lam_c_ = lam_c_.cwiseMax(0.0);
  }
  if (plant_.has_friction()) plant_.friction(v, fric);
  if (wrench_.size() > X.size()) data_.angular_jacobian(Jw_);
}

void PlantState::set_wrench(const Vec& w) {
  const Eigen::Index m = data_.m();
  if (w.size() != 0 && w.size() != m && w.size() != m + 3)
    throw std::invalid_argument("a wrench on the task frame has " + std::to_string(m) + " force components (" +
                                std::to_string(m + 3) + " with 3 torques); got " + std::to_string(w.size()));
  if (!w.allFinite()) throw std::invalid_argument("the wrench has a non-finite component");
  wrench_ = w;
}

void PlantState::set_friction(const Vec& viscous, const Vec& coulomb, double coulomb_width) {
  const int n = data_.nv();
  for (const Vec* p : {&viscous, &coulomb})
    if (p->size() != 0 && p->size() != n)
      throw std::invalid_argument("friction vectors need one entry per joint velocity (" + std::to_string(n) +
                                  "); got " + std::to_string(p->size()));
  if (coulomb.size() != 0 && !(coulomb_width > 0))
    throw std::invalid_argument("Coulomb friction needs its smoothing width coulomb_width > 0 [rad/s]");
  plant_.viscous = viscous;
  plant_.coulomb = coulomb;
  plant_.coulomb_width = coulomb_width;
  if (!plant_.has_friction()) fric.resize(0);
}

void PlantState::solve(const Vec& tau, Vec& a, Vec& lam) {
  if (!plant_.compliant && !open_ && wrench_.size() == 0 && !plant_.has_friction()) {  // as below, tau as it is
    data_.solve_constrained(tau, Jphi, gamma, a, lam);
    return;
  }
  solve_general(tau, a, lam);
}

void PlantState::solve_general(const Vec& tau, Vec& a, Vec& lam) {
  const Vec* t = &tau;
  if (plant_.has_friction()) {
    tau_eff_ = tau - fric;
    t = &tau_eff_;
  }
  if (wrench_.size() != 0) {
    if (t != &tau_eff_) tau_eff_ = tau;
    const Eigen::Index m = X.size();
    tau_eff_.noalias() += J.transpose() * wrench_.head(m);
    if (wrench_.size() > m) tau_eff_.noalias() += Jw_.transpose() * wrench_.tail(3);
    t = &tau_eff_;
  }
  if (!plant_.compliant && !open_) {
    data_.solve_constrained(*t, Jphi, gamma, a, lam);
    return;
  }
  if (t != &tau_eff_) tau_eff_ = tau;
  tau_eff_.noalias() += Jphi.transpose() * lam_c_;
  data_.solve_free(tau_eff_, a);
  lam = lam_c_;
}



// tests/oracle.py's _evaluate after the plant's terms at (q, v): torque (with the previous force) or
// the held torque, the KKT solve, and (continuous) zdot with the consistent force.
void evaluate_at(PlantState& ps, Controller& ctrl, double t, const CRef& q, const CRef& v, const CRef& z,
                 const Vec* tau_hold, const Vec& force_prev, Stage& out) {
  if (tau_hold == nullptr) {
    const Measurement y{t, q, v, ps.X, ps.Xdot, force_prev, ps.R, ps.omega};
    ctrl.torque(t, z, y, out.tau);
    ps.plant().saturate(out.tau);
    ps.solve(out.tau, out.a, out.lam);
    const Measurement y2{t, q, v, ps.X, ps.Xdot, out.lam, ps.R, ps.omega};
    ctrl.state_derivative(t, z, y2, out.zdot);
  } else {
    evaluate_held(ps, *tau_hold, out);
  }
}

void evaluate_held(PlantState& ps, const Vec& tau_hold, Stage& out) {
  assign_few(out.tau, tau_hold);
  ps.plant().saturate(out.tau);  // a no-op for the engine's own holds, which are saturated already
  ps.solve(out.tau, out.a, out.lam);
}

void evaluate(PlantState& ps, Controller& ctrl, double t, const CRef& q, const CRef& v, const CRef& z,
              const Vec* tau_hold, const Vec& force_prev, Evaluation& out) {
  ps.orientation = ps.orientation || ctrl.needs_orientation();
  ps.terms(q, v);
  Stage s;
  evaluate_at(ps, ctrl, t, q, v, z, tau_hold, force_prev, s);
  out.a = s.a;
  out.tau = s.tau;
  out.lam = s.lam;
  out.zdot = tau_hold == nullptr ? s.zdot : Vec::Zero(z.size());
}


}  // namespace sf
