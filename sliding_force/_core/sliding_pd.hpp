// The paper's law (eqs. 9-19) with its orientation channel: sliding_force.controllers.CartesianSlidingPD.
#pragma once

#include "task_law.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

namespace sf {
// Every gain and option of the law crosses from Python as one of these structs, filled by field name
// (sliding_force._core.fill): the names are those of CartesianSlidingPD's keyword arguments and of
// OrientationTask's fields (tests/test_core_law.py checks that they agree). The initialisers below
// are the one statement of each default: the binding does not restate them, and the Python
// signatures read them from a default-constructed struct.

enum class Switching { Sign = 0, Tanh = 1, Sat = 2 };

// sw(x) entry by entry: sign (sign(0) = 0), tanh(x / eps) or clip(x / eps, -1, 1). Always inlined (the
// laws call it on their hot path; the inliner's budget for the engine's unit is no promise).
[[gnu::always_inline]] inline void switching(Switching kind, const Vec& x, double eps, Eigen::Ref<Vec> out) {
  const double inv = 1.0 / eps;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    switch (kind) {
      case Switching::Sign:
        out[i] = (x[i] > 0) - (x[i] < 0);
        break;
      case Switching::Tanh:
        out[i] = std::tanh(x[i] * inv);
        break;
      case Switching::Sat:
        out[i] = std::clamp(x[i] * inv, -1.0, 1.0);
        break;
    }
  }
}

// The two readings of eq. 15 (docs/theory.md, "Readings of eq. 15"): (a) joint, (b) task.
enum class Reading { Joint = 0, Task = 1 };

// The orientation channel (sliding_force.task.orientation.OrientationTask): the paper's eq. 10
// form on the tool's rotation, stacked under the position rows (docs/theory.md, "Orientation").
enum class OrientationMode { Off = 0, Full = 1, Axis = 2 };
enum class OrientationTarget { Fixed = 0, Surface = 1, Path = 2 };
struct OrientationGains {
  OrientationMode task = OrientationMode::Off;
  OrientationTarget target = OrientationTarget::Fixed;
  double alpha_o = 20.0;  // [1/s]
  double gamma_o = 5.0;   // [rad/s^2]
  double kappa_o = 10.0;  // [1/s]
  double eps_o = 1e-3;    // [rad/s]
  int tool_axis = 2;      // the tool axis: column of R (0 x, 1 y, 2 z)
  Mat3 R_fixed = Mat3::Identity();  // fixed target (axis mode: its tool-axis column)
  double tilt = 0.0;      // [rad], about the tangent-plane projection of tilt_axis
  Eigen::Vector3d tilt_axis = Eigen::Vector3d::Zero();
  double fd_step = 1e-5;  // [s], central difference of the target for omega_d
  int rows() const { return task == OrientationMode::Full ? 3 : task == OrientationMode::Axis ? 2 : 0; }
};

// The paper's law, sliding_force.controllers.CartesianSlidingPD, every option (units there).
struct SlidingPDGains {
  double alpha = 20.0;
  Mat Kd;  // (n, n); no default here: Python's is a scalar times I (CartesianSlidingPD)
  double eta = 10.0;
  double gamma_p = 5.0;
  double gamma_F = 4.0;
  double beta = 2.0;
  double kappa_p = 10.0;
  double kappa_f = 10.0;
  double mu = 1.0;
  Switching switching = Switching::Sign;
  double eps_p = 1e-3;
  double eps_f = 1e-3;
  Reading reading = Reading::Joint;
  bool tangent_projection = true;
  double damping = 0.0;
  double null_damping = 10.0;
  double posture_gain = 5.0;
  double integral_limit = 0.0;  // anti-windup bound on each entry of int sw(S_qp) in v_p [s]; 0: none
  Vec posture;  // q_ref (nq); empty: the configuration at reset()
  OrientationGains orientation;
};

class SlidingPD final : public TaskLaw {
 public:
  // estimate: the controller's model (J-hat); premultiply: (I + Delta) of J-hat = (I + Delta) J,
  // empty for none.
  // jacobian: optional J-hat(q) from elsewhere (a Python model that overrides jacobian()).
  using JacobianFn = JacobianSource::Fn;
  SlidingPD(std::shared_ptr<const Arm> estimate, Mat premultiply, std::shared_ptr<const Surface> surface,
            std::shared_ptr<const Reference> reference, SlidingPDGains gains, JacobianFn jacobian = nullptr);
  // z = (int sw(S_qp) [m], dF [r], int sw(S_qf) [r], int sw(S_qo) [k]).
  int n_states() const override { return m_ + 2 * r_ + k_; }
  std::unique_ptr<Controller> clone() const override;
  void reset(double t0, const Measurement& y0, Vec& z0) override;
  void torque(double t, const CRef& z, const Measurement& y, Vec& tau) override;
  void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) override;
  bool needs_orientation() const override { return k_ > 0; }

  // Pieces of the law (tests check each against the numpy oracle).
  void position_surface(double t, const Measurement& y, Vec& S_p, Vec& S_qp);
  void nominal_reference(double t, const CRef& z, const Measurement& y, Vec& qdot_r);
  // Every intermediate quantity of eqs. 9-19 at one state (for tests and the Python face).
  struct Pieces {
    Vec S_p, S_dp, S_qp, dX, S_qf, S_vf, qdot_r, tau, zdot;
    Mat Q_X, Jh, Jphi;
    // Orientation channel (empty when off): e_o, S_o, S_do, S_qo (k), omega_d (3, world), the
    // desired rotation R_d (full) or axis a_d (axis mode, 3 x 1), T (k x 3, rows of the channel).
    Vec e_o, S_o, S_do, S_qo, omega_d;
    Mat R_d, T;
  };
  void pieces(double t, const CRef& z, const Measurement& y, Pieces& out);
  // What reset() stores, set directly (a rebuilt law keeps a run's start).
  void restore(double t0, const Vec& S_p0, const Vec& posture, const Vec& S_o0) {
    t0_ = t0;
    S_p0_ = S_p0;
    posture_ = posture;
    S_o0_ = S_o0;
    desired_.valid = false;
    target_t_valid_ = false;
    decay_valid_ = false;
  }
  const Vec& S_p0() const { return S_p0_; }
  const Vec& S_o0() const { return S_o0_; }
  int k() const { return k_; }
  // The desired orientation at t: R_d (full) or the tool axis a_d as a 3 x 1 matrix (axis), and
  // omega_d (world) [rad/s].
  void orientation_target(double t, Mat& R_d, Vec& omega_d);
  // (e_o, T, omega_d) at a measurement: the error on the group (world frame) in the channel's rows.
  void orientation_error(double t, const Measurement& y, Vec& e_o, Mat& T, Vec& omega_d);
  double t0() const { return t0_; }
  const Vec& posture() const { return posture_; }
  const SlidingPDGains& gains() const { return g_; }
  // Another desired path and force while a run goes on (what reset() stored stays).
  void set_reference(std::shared_ptr<const Reference> reference) {
    if (!reference) throw std::invalid_argument("no reference");
    reference_ = std::move(reference);
    desired_.valid = false;
    target_t_valid_ = false;
  }
  // One scalar gain changed in place, by its SlidingPDGains field name (orientation gains: alpha_o,
  // gamma_o, kappa_o, eps_o); false if there is no such scalar gain. What reset() stored stays.
  bool set_scalar_gain(const std::string& name, double value);
  // The law's switching function sw(x) (sign, tanh(x / eps) or sat(x / eps), by gains().switching),
  // entry by entry into out.
  [[gnu::always_inline]] void switch_fn(const Vec& x, double eps, Eigen::Ref<Vec> out) const {
    sf::switching(g_.switching, x, eps, out);
  }

 private:
  // S_o = T (omega - omega_d) + alpha_o e_o, S_qo = S_o - S_o(t0) e^{-kappa_o (t - t0)}.
  void orientation_surface(double t, const Measurement& y, Vec& S_o, Vec& S_qo);
  // The target's R_d (3 x 3) or a_d (3 x 1) at t (no derivative).
  void target_value(double t, Mat& out);
  // J-hat^-1 x (square, undamped) or J-hat^T (J-hat J-hat^T + d^2 I)^-1 x, with the factorisation
  // made by factorise() at this evaluation's J-hat.
  // (1x1..3x3: the closed-form inverse; larger: partial-pivoting LU).
  void factorise();
  void solve_m(const CRef& x, Vec& out);
  void inverse_jacobian(const CRef& x, Vec& out);
  // (I - J-hat^+ J-hat) x, the null-space projection (redundant arms).
  void null_space_project(const CRef& x, Vec& out);
  // e^{-kappa_p (t - t0)} and e^{-kappa_f (t - t0)} into decay_p_, decay_f_: once per t (the
  // torque and zdot of one instant share them).
  void decays(double t);

  SlidingPDGains g_;
  int k_ = 0, M_;
  bool redundant_;
  // Per-run state
  double t0_ = 0.0;
  Vec S_p0_, dF0_, posture_, S_o0_;
  // Orientation target cache (at one t) and workspace
  bool target_t_valid_ = false;
  double target_t_ = 0.0;
  Mat target_R_;
  Vec target_w_, e_o_, omega_d_, v_o_, S_o_, S_qo_;
  Mat Jw_, T_;
  // Workspace
  Mat Jh_, N_, Jphi_, QX_, JJt_, JJr_;
  Vec I_p_, dX_, v_p_, S_qf_, S_vf_, u_, rhs_, qdot_r_, tmp_n_, tmp_n2_, tmp_m_, tmp_m2_, tmp_r_, tmp_r2_, dq_, f_, S_p_,
      S_qp_, S_qf2_;
  Eigen::PartialPivLU<Mat> lu_m_, lu_r_;
  bool small_m_ = false;  // factorise() left the closed-form inverse in inv_m_ (not lu_m_)
  Mat inv_m_;
  Vec X_;  // the measured X as a Vec (for the surface)
  bool decay_valid_ = false;  // decays(): at decay_t_
  double decay_t_ = 0.0, decay_p_ = 1.0, decay_f_ = 1.0;
  Vec S_tmp_;
};

// Q = I - J^T (J J^T)^-1 J (eq. 6), the projector on the constraint's null space.
Mat constraint_projector(const Mat& J);


}  // namespace sf
