// The arm (plant.cpp, the only translation unit that includes Pinocchio). Arm is immutable
// and shared between runs and threads; ArmData is the per-run workspace (one pinocchio::Data).
#pragma once

#include "types.hpp"

#include <memory>
#include <string>
#include <vector>

namespace sf {
// The arm (plant.cpp). Arm is immutable and shared between runs and threads; ArmData is the
// per-run workspace (one pinocchio::Data).
class Arm;
std::shared_ptr<const Arm> make_arm(const std::string& serialized_model, int frame_id,
                                    const std::vector<int>& rows);

struct ArmInfo {
  int nq, nv, m;
};
ArmInfo arm_info(const Arm& arm);

// The plant's terms at one state two ways: the engine's own world-frame pass and Pinocchio's
// algorithms (for tests). H is filled in both triangles.
struct DynamicsCheck {
  bool one_dof_joints = false;  // false: the engine uses Pinocchio's algorithms (the second set is theirs too)
  bool planar = false;          // the engine's planar-chain pass (chain.hpp, PlanarChain)
  Mat H, H_pinocchio, J6, J6_pinocchio, R, R_pinocchio;  // R: the task frame's rotation
  Vec nle, nle_pinocchio, acc, acc_pinocchio, pos, pos_pinocchio;
};

// The plant's terms at one state that the arm's one-pass writes (ArmData::plane_state_terms; PlantState holds
// them): the task frame's X, J (m x n), Jdq, Xdot = J v, and one constraint's d, J_phi (1 x n), gamma.
struct StateTerms {
  Vec X, Xdot, Jdq, dist, gamma;
  Mat J, Jphi;
};

class ArmData {
 public:
  explicit ArmData(std::shared_ptr<const Arm> arm);
  ~ArmData();
  ArmData(const ArmData&) = delete;
  ArmData& operator=(const ArmData&) = delete;

  int nq() const { return nq_; }
  int nv() const { return nv_; }
  int m() const { return m_; }

  // The plant's terms at (q, v): H and C qd + g (left in the data), then the task frame's X,
  // J (LOCAL_WORLD_ALIGNED rows) and classical acceleration at qdd = 0 (Jdot qdot).
  void dynamics_terms(const CRef& q, const CRef& v, Vec& X, Mat& J, Vec& Jdq);
  DynamicsCheck check_dynamics(const CRef& q, const CRef& v);
  // After dynamics_terms: H a = tau - (C qd + g) + Jphi^T lambda with Jphi a = -gamma, in two
  // parts, as Pinocchio's constrained forwardDynamics does it:
  // factorise H = U D U^T and J_phi H^-1 J_phi^T once per state, then solve for any torque
  // (the sampled loop solves twice at a sample: under the held torque and the new one).
  void factorise_constraint(const Mat& Jphi);
  // The rigid contact with one plane c . X = offset (c: its unit normal, m entries) closed: dynamics_terms
  // (out.X, out.J, out.Jdq), then Xdot = J v, d = c . X - offset, J_phi = c^T J,
  // gamma = c . Jdq + 2 w J_phi v + w^2 d and factorise_constraint(J_phi), in one call at the arm's sizes as
  // compile-time constants (the arithmetic of PlantState::terms, Plane::constraint_terms and
  // factorise_constraint, value for value). False, with nothing done, where there is no such pass (nv > 7 or
  // m > 3).
  bool plane_state_terms(const CRef& q, const CRef& v, const Vec& c, double offset, double w, StateTerms& out);
  void solve_constrained(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a, Vec& lam);
  // Unconstrained (compliant contact): factorise H = U D U^T once per state, then
  // a = H^-1 (rhs - (C qd + g)) for any rhs.
  void factorise_mass();
  void solve_free(const Vec& rhs, Vec& a);
  // After dynamics_terms and a factorisation (factorise_mass or factorise_constraint): X <- H^-1 X
  // (the impact law, contact.cpp), and the kinetic energy 1/2 v^T H v at that state [J].
  void mass_solve(Mat& X) const;
  double kinetic_energy(const CRef& v) const;
  // After dynamics_terms: H (both triangles) and C qd + g, for a model-based controller's estimate.
  void mass_and_bias(Mat& H, Vec& b) const;
  // The gravity torque g(q) alone (computeGeneralizedGravity), for a controller's estimate.
  void gravity(const CRef& q, Vec& g);
  // The task Jacobian alone (computeFrameJacobian), for a controller's estimate.
  void jacobian(const CRef& q, Mat& J);
  // Task position alone.
  void position(const CRef& q, Vec& X);
  // After dynamics_terms: the task frame's rotation R (world <- tool, column-major in 9 entries)
  // and its angular velocity omega = J_w v in the world frame (LOCAL_WORLD_ALIGNED angular rows).
  void frame_orientation(const CRef& v, Vec& R9, Vec& omega) const;
  // After dynamics_terms: the task frame's angular rows J_w (3 x n, LOCAL_WORLD_ALIGNED), for a
  // torque on the task frame (tau = J_w^T n).
  void angular_jacobian(Mat& Jw) const;
  // The task rows (m x n, as jacobian()) and the angular rows J_w (3 x n, LOCAL_WORLD_ALIGNED:
  // omega = J_w v in the world frame), one computeFrameJacobian.
  void jacobian_with_angular(const CRef& q, Mat& J, Mat& Jw);
  // Pinocchio's joint-torque regressor Y(q, v, a) of the model (n x 10 N): Y theta = rnea(q, v, a)
  // with theta = dynamic_parameters() (computeJointTorqueRegressor; the arguments are Vec so that
  // the instantiation libpinocchio_default ships is the one called).
  void torque_regressor(const Vec& q, const Vec& v, const Vec& a, Mat& Y);
  // theta = (pi_1, ..., pi_N), pi_i = inertias[i].toDynamicParameters() (10 per body: m, m c,
  // I about the joint frame's origin), Pinocchio's order.
  Vec dynamic_parameters() const;
  void integrate(const CRef& q, const CRef& dq, Vec& out) const;
  // out = integrate(q, h v) without the temporary h v where configurations form a vector space
  // (q + h v in one loop, the same arithmetic; inline: the loop calls it at every RK4 stage).
  void integrate(const Vec& q, double h, const Vec& v, Vec& out) const {
    if (!vector_space_) {
      integrate_scaled(q, h, v, out);
      return;
    }
    out.resize(nq_);
    for (int i = 0; i < nq_; ++i) out[i] = q[i] + h * v[i];
  }
  // out = integrate(q, dq) for plain vectors (the loop's RK4 step): q + dq in one loop where configurations form
  // a vector space, without the two Ref views.
  void integrate_plain(const Vec& q, const Vec& dq, Vec& out) const {
    if (!vector_space_) {
      integrate(CRef(q), CRef(dq), out);
      return;
    }
    if (out.size() != nq_) out.resize(nq_);
    for (int i = 0; i < nq_; ++i) out[i] = q[i] + dq[i];
  }
  void difference(const CRef& q0, const CRef& q1, Vec& out) const;

 private:
  struct Impl;
  [[gnu::noinline]] void solve_constrained_general(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a,
                                                   Vec& lam);
  void integrate_scaled(const Vec& q, double h, const Vec& v, Vec& out) const;  // Pinocchio's integrate
  std::unique_ptr<Impl> impl_;
  int nq_, nv_, m_;
  bool vector_space_;  // Arm::vector_space
};

// pinocchio::log3 (the rotation vector of R, |.| <= pi), for the law's orientation error.
Eigen::Vector3d log3(const Mat3& R);

// The arm of a model that differs from base's only in its joint and frame placements (an estimate with
// link-length or joint-frame errors, model/uncertainty.py), without serialising and parsing it: stacked 4 x 4
// homogeneous matrices, (4 njoints, 4) with the universe first and (4 nframes, 4). Raises
// std::invalid_argument for other shapes.
std::shared_ptr<const Arm> arm_with_placements(const Arm& base, const Mat& joint_placements,
                                               const Mat& frame_placements);

}  // namespace sf
