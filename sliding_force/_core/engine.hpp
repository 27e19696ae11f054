// The compiled engine of sliding-force: plant, surfaces, references, the paper's law
// and the closed-loop run, in one place.
//
// Layout (three translation units, to keep the build short):
//   plant.cpp     everything that includes Pinocchio (Arm, ArmData: dynamics terms,
//                 KKT solve, frame Jacobian, integrate/difference on the manifold);
//   law.cpp       surfaces, paths, forces, the sliding PD law (eqs. 9-19) and the
//                 closed loop (continuous / sampled control, RK4 / midpoint, divergence);
//   bindings.cpp  the nanobind module and the Python callbacks (controller, surface,
//                 path, force written in Python).
//
// Conventions are those of the Python package (NOTES.md): task X = f(q) in R^m,
// surface phi(X) = 0 with r scalar constraints, unit normals N = J_phiX (r x m),
// plant H qdd + C qd + g = tau + J_phi^T lambda, lambda > 0 pushes the arm out.
//
// Plant and sensor realism (off by default; every effect exists once, here and in law.cpp):
//   * the actuator stage (Plant::saturate): tau clipped to the effort limits before the plant;
//   * joint friction B0 qd + F_c tanh(qd / w) (Plant::friction), subtracted from tau in
//     PlantState::solve, so it acts in both control modes and every integrator;
//   * a compliant penalty contact lambda = max(0, k(-phi) - d phidot) beside the rigid KKT one
//     (PlantState::solve: H qdd = tau - (C qd + g) + J_phi^T lambda, no constraint);
//   * the sensor (Sensor, law.cpp): force noise / bias / low-pass filter at its own rate, encoder
//     quantisation, velocity by finite difference plus filter, in front of the sampled controller,
//     one draw per force-sensor sample; measurement and actuation delays of whole samples as
//     queues of held samples in Loop::run's sampled branch.
// The orientation channel: SlidingPD's OrientationGains, the tool rotation R and angular
// velocity omega in the Measurement (PlantState computes them), log3 in plant.cpp.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace sf {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Mat3 = Eigen::Matrix3d;
// Read-only views of vectors (a numpy array from Python binds without a copy).
using CRef = Eigen::Ref<const Vec>;

// ------------------------------------------------------------------------------------------
// Callback errors: a Python callback that raised. The payload keeps the Python exception
// (type-erased here; bindings.cpp knows its type) so that the run stops and Python sees it.
struct CallbackAbort : std::exception {
  std::shared_ptr<void> payload;
  explicit CallbackAbort(std::shared_ptr<void> p) : payload(std::move(p)) {}
  const char* what() const noexcept override { return "a Python callback raised"; }
};

// ------------------------------------------------------------------------------------------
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
  Mat H, H_pinocchio, J6, J6_pinocchio;
  Vec nle, nle_pinocchio, acc, acc_pinocchio, pos, pos_pinocchio;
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
  // After dynamics_terms: H a = tau - (C qd + g) + Jphi^T lambda with Jphi a = -gamma.
  void constrained_acceleration(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a, Vec& lam);
  // The same KKT solve in two parts, as Pinocchio's constrained forwardDynamics does it:
  // factorise H = U D U^T and J_phi H^-1 J_phi^T once per state, then solve for any torque
  // (the sampled loop solves twice at a sample: under the held torque and the new one).
  void factorise_constraint(const Mat& Jphi);
  void solve_constrained(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a, Vec& lam);
  // Unconstrained (compliant contact): factorise H = U D U^T once per state, then
  // a = H^-1 (rhs - (C qd + g)) for any rhs.
  void factorise_mass();
  void solve_free(const Vec& rhs, Vec& a);
  // The task Jacobian alone (computeFrameJacobian), for a controller's estimate.
  void jacobian(const CRef& q, Mat& J);
  // Task position alone.
  void position(const CRef& q, Vec& X);
  // After dynamics_terms: the task frame's rotation R (world <- tool, column-major in 9 entries)
  // and its angular velocity omega = J_w v in the world frame (LOCAL_WORLD_ALIGNED angular rows).
  void frame_orientation(const CRef& v, Vec& R9, Vec& omega) const;
  // The task rows (m x n, as jacobian()) and the angular rows J_w (3 x n, LOCAL_WORLD_ALIGNED:
  // omega = J_w v in the world frame), one computeFrameJacobian.
  void jacobian_with_angular(const CRef& q, Mat& J, Mat& Jw);
  void integrate(const CRef& q, const CRef& dq, Vec& out) const;
  void difference(const CRef& q0, const CRef& q1, Vec& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int nq_, nv_, m_;
};

// pinocchio::log3 (the rotation vector of R, |.| <= pi), for the law's orientation error.
Eigen::Vector3d log3(const Mat3& R);

// Raw Pinocchio cost of one plant evaluation (computeAllTerms + frame terms + constrained
// forwardDynamics) [s per call], for the benchmark.
double time_raw_plant(const Arm& arm, const Vec& q, const Vec& v, const Vec& tau, const Mat& Jphi,
                      const Vec& gamma, int repeats);
// Raw Pinocchio cost of the law's one Pinocchio call, J-hat = computeFrameJacobian [s per call].
double time_raw_jacobian(const Arm& arm, const Vec& q, int repeats);

// ------------------------------------------------------------------------------------------
// Surfaces phi(X) = 0. Immutable: shared between runs (a Python surface takes the GIL).
class Surface {
 public:
  virtual ~Surface() = default;
  int dim = 0;
  int r = 1;
  // Unit normals J_phiX (r x m).
  virtual void normal(const Vec& X, Mat& N) const = 0;
  // Signed distance phi/|grad phi| (r).
  virtual void distance(const Vec& X, Vec& d) const = 0;
  // Joint-space constraint terms: d, J_phi = N J, drift = N Jdq + Ndot Xdot (r).
  virtual void constraint_terms(const Vec& X, const Vec& Xdot, const Mat& J, const Vec& Jdq, Vec& d,
                                Mat& Jphi, Vec& drift) const = 0;
  // Q_X = I - N^T (N N^T)^-1 N (m x m).
  virtual void tangent_projector(const Vec& X, Mat& Q) const;
  // Closest-point motion (X, Xdot, Xddot) of project(Y(t)); false if not available in C++.
  virtual bool project_motion(const Vec& Y, const Vec& Yd, const Vec& Ydd, Vec& X, Vec& Xd, Vec& Xdd) const {
    (void)Y, (void)Yd, (void)Ydd, (void)X, (void)Xd, (void)Xdd;
    return false;
  }
};

class Plane final : public Surface {
 public:
  Plane(const Vec& point, const Vec& normal);
  void normal(const Vec& X, Mat& N) const override;
  void distance(const Vec& X, Vec& d) const override;
  void constraint_terms(const Vec& X, const Vec& Xdot, const Mat& J, const Vec& Jdq, Vec& d, Mat& Jphi,
                        Vec& drift) const override;
  void tangent_projector(const Vec& X, Mat& Q) const override;
  bool project_motion(const Vec& Y, const Vec& Yd, const Vec& Ydd, Vec& X, Vec& Xd, Vec& Xdd) const override;

 private:
  Vec p_, n_;
  Mat N_, Q_;
  double offset_;
};

// Sphere (a circle in 2-D) and circular cylinder (3-D): phi = s(|P(X - c)| - R), P = I for
// the sphere, I - a a^T for the cylinder; s = +1 outside, -1 inside.
class Round final : public Surface {
 public:
  Round(const Vec& center, const Vec& axis, double radius, double side, bool cylinder);
  void normal(const Vec& X, Mat& N) const override;
  void distance(const Vec& X, Vec& d) const override;
  void constraint_terms(const Vec& X, const Vec& Xdot, const Mat& J, const Vec& Jdq, Vec& d, Mat& Jphi,
                        Vec& drift) const override;
  bool project_motion(const Vec& Y, const Vec& Yd, const Vec& Ydd, Vec& X, Vec& Xd, Vec& Xdd) const override;

 private:
  Vec w_of(const Vec& X) const;
  Vec c_, a_;
  Mat P_;
  double R_, s_;
  bool cylinder_;
};

// ------------------------------------------------------------------------------------------
// Desired paths t -> (X_d, Xdot_d, Xddot_d) and forces t -> lambda_d. Immutable.
class Path {
 public:
  virtual ~Path() = default;
  virtual void sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const = 0;
};

class SinusoidalPath final : public Path {
 public:
  SinusoidalPath(const Vec& center, const Vec& direction, double amplitude, double omega, double phase)
      : c_(center), d_(direction), a_(amplitude), w_(omega), ph_(phase) {}
  void sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const override;

 private:
  Vec c_, d_;
  double a_, w_, ph_;
};

class CirclePath final : public Path {
 public:
  CirclePath(const Vec& center, double radius, const Vec& e1, const Vec& e2, double omega, double phase,
             bool has_sweep, double sweep)
      : c_(center), e1_(e1), e2_(e2), r_(radius), w_(omega), ph_(phase), sweep_(sweep), has_sweep_(has_sweep) {}
  void sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const override;

 private:
  Vec c_, e1_, e2_;
  double r_, w_, ph_, sweep_;
  bool has_sweep_;
};

class ProjectedPath final : public Path {
 public:
  ProjectedPath(std::shared_ptr<const Path> path, std::shared_ptr<const Surface> surface)
      : path_(std::move(path)), surface_(std::move(surface)) {}
  void sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const override;

 private:
  std::shared_ptr<const Path> path_;
  std::shared_ptr<const Surface> surface_;
};

class Force {
 public:
  virtual ~Force() = default;
  virtual void sample(double t, Vec& lam) const = 0;
};

class SinusoidalForce final : public Force {
 public:
  SinusoidalForce(double mean, double amplitude, double omega) : mean_(mean), amp_(amplitude), w_(omega) {}
  void sample(double t, Vec& lam) const override;

 private:
  double mean_, amp_, w_;
};

struct Desired {
  double t = 0.0;
  bool valid = false;
  Vec X, Xd, Xdd, force;
};

class Reference {
 public:
  Reference(std::shared_ptr<const Path> path, std::shared_ptr<const Force> force)
      : path_(std::move(path)), force_(std::move(force)) {}
  void sample(double t, Desired& out) const;
  // Cached sample: recomputed only when t changes (controllers ask twice per evaluation).
  const Desired& sample_cached(double t, Desired& cache) const {
    if (!cache.valid || cache.t != t) sample(t, cache);
    return cache;
  }

 private:
  std::shared_ptr<const Path> path_;
  std::shared_ptr<const Force> force_;
};

// ------------------------------------------------------------------------------------------
// What the controller's sensors give at one instant (views into the engine's state).
// R (the task frame's rotation, 9 entries column-major) and omega (its world angular velocity)
// are empty when the caller has none; the orientation channel refuses such a measurement.
struct Measurement {
  double t;
  CRef q;
  CRef v;
  CRef X;
  CRef Xdot;
  CRef force;
  CRef R;
  CRef omega;
};

// A controller: reset gives z(t0); torque and state_derivative are pure functions of their
// arguments plus what reset stored. clone() gives a fresh copy with its own workspace (one per
// run in a batch).
class Controller {
 public:
  virtual ~Controller() = default;
  virtual int n_states() const = 0;
  virtual std::unique_ptr<Controller> clone() const = 0;
  virtual void reset(double t0, const Measurement& y0, Vec& z0) = 0;
  virtual void torque(double t, const CRef& z, const Measurement& y, Vec& tau) = 0;
  virtual void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) = 0;
  // Whether the measurement must carry R and omega (an orientation channel); the plant computes
  // them only then, so that position-only runs cost what they did.
  virtual bool needs_orientation() const { return false; }
};

enum class Switching { Sign = 0, Tanh = 1, Sat = 2 };

// The orientation channel (sliding_force.task.orientation.OrientationTask): the paper's eq. 10
// form on the tool's rotation, stacked under the position rows (docs/theory.md, "Orientation").
enum class OrientationMode { Off = 0, Full = 1, Axis = 2 };
enum class OrientationTarget { Fixed = 0, Surface = 1, Path = 2 };
struct OrientationGains {
  OrientationMode mode = OrientationMode::Off;
  OrientationTarget target = OrientationTarget::Fixed;
  double alpha_o = 20, gamma_o = 5, kappa_o = 10, eps_o = 1e-3;
  int tool_axis = 2;             // the tool axis: column of R (0 x, 1 y, 2 z)
  Mat3 R_fixed = Mat3::Identity();  // fixed target (axis mode: its tool-axis column)
  double tilt = 0.0;             // [rad], about the tangent-plane projection of tilt_axis
  Eigen::Vector3d tilt_axis = Eigen::Vector3d::Zero();
  double fd_step = 1e-5;         // [s], central difference of the target for omega_d
  int rows() const { return mode == OrientationMode::Full ? 3 : mode == OrientationMode::Axis ? 2 : 0; }
};

// The paper's law, sliding_force.controllers.CartesianSlidingPD, every option.
struct SlidingPDGains {
  double alpha = 20, eta = 10, gamma_p = 5, gamma_F = 4, beta = 2, kappa_p = 10, kappa_f = 10, mu = 1;
  Mat Kd;
  Switching switching = Switching::Sign;
  double eps_p = 1e-3, eps_f = 1e-3;
  bool task_reading = false;  // "task" (b) or "joint" (a) reading of eq. 15
  bool tangent_projection = true;
  double damping = 0.0, null_damping = 10.0, posture_gain = 5.0;
  bool fixed_posture = false;
  Vec posture;
  OrientationGains orientation;
};

class SlidingPD final : public Controller {
 public:
  // estimate: the controller's model (J-hat); premultiply: (I + Delta) of J-hat = (I + Delta) J,
  // empty for none.
  // jacobian: optional J-hat(q) from elsewhere (a Python model that overrides jacobian()).
  using JacobianFn = std::function<void(const CRef& q, Mat& J)>;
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
  int n() const { return n_; }
  int m() const { return m_; }

 private:
  void switch_fn(const Vec& x, double eps, Eigen::Ref<Vec> out) const;
  // S_o = T (omega - omega_d) + alpha_o e_o, S_qo = S_o - S_o(t0) e^{-kappa_o (t - t0)}.
  void orientation_surface(double t, const Measurement& y, Vec& S_o, Vec& S_qo);
  // The target's R_d (3 x 3) or a_d (3 x 1) at t (no derivative).
  void target_value(double t, Mat& out);
  // J-hat^-1 x (square, undamped) or J-hat^T (J-hat J-hat^T + d^2 I)^-1 x, with the factorisation
  // made by factorise() at this evaluation's J-hat.
  void factorise();
  void inverse_jacobian(const CRef& x, Vec& out);
  // (I - J-hat^+ J-hat) x, the null-space projection (redundant arms).
  void null_space_project(const CRef& x, Vec& out);

  std::shared_ptr<const Arm> arm_;
  Mat premultiply_;
  JacobianFn jacobian_fn_;
  std::shared_ptr<const Surface> surface_;
  std::shared_ptr<const Reference> reference_;
  SlidingPDGains g_;
  int n_, m_, r_, k_ = 0, M_;
  bool redundant_;
  // Per-run state
  std::unique_ptr<ArmData> data_;
  double t0_ = 0.0;
  Vec S_p0_, dF0_, posture_, S_o0_;
  Desired desired_;
  // Orientation target cache (at one t) and workspace
  bool target_t_valid_ = false;
  double target_t_ = 0.0;
  Mat target_R_;
  Vec target_w_, e_o_, omega_d_, v_o_, S_o_, S_qo_;
  Mat Jw_, T_;
  // Workspace
  Mat Jraw_, Jh_, N_, Jphi_, QX_, JJt_, JJr_;
  Vec dX_, v_p_, S_qf_, S_vf_, u_, rhs_, qdot_r_, tmp_n_, tmp_n2_, tmp_m_, tmp_m2_, tmp_r_, tmp_r2_, dq_, f_, S_p_,
      S_qp_, S_qf2_;
  Eigen::PartialPivLU<Mat> lu_m_, lu_r_;
};

// ------------------------------------------------------------------------------------------
// The plant: arm + surface + Baumgarte drift correction (omega), and the realism options.
struct Plant {
  std::shared_ptr<const Arm> arm;
  std::shared_ptr<const Surface> surface;
  double baumgarte = 50.0;
  // Joint friction tau_f = B0 qd + F_c tanh(qd / coulomb_width) (empty vectors: none).
  Vec viscous, coulomb;
  double coulomb_width = 0.0;  // [rad/s or m/s], > 0 with Coulomb friction (its default: PlantOptions)
  // Torque saturation |tau_i| <= effort_i (empty: none).
  Vec effort;
  // Compliant contact lambda = max(0, k(-phi) - d phidot) instead of the rigid constraint.
  bool compliant = false;
  double stiffness = 0.0, contact_damping = 0.0;  // [N/m], [N s/m]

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
class PlantState {
 public:
  explicit PlantState(const Plant& plant);
  void terms(const CRef& q, const CRef& v);
  // Also compute R and omega in terms() (for a controller with an orientation channel).
  bool orientation = false;
  void solve(const Vec& tau, Vec& a, Vec& lam);
  ArmData& data() { return data_; }
  const Surface& surface() const { return *surface_; }
  const Plant& plant() const { return plant_; }
  // Terms at the last state (R: the task frame's rotation, 9 entries column-major; omega: its
  // world angular velocity; fric: the joint friction torque)
  Vec X, Xdot, Jdq, dist, gamma, R, omega, fric;
  Mat J, Jphi;

 private:
  ArmData data_;
  std::shared_ptr<const Surface> surface_;
  double w_;
  Plant plant_;
  Vec lam_c_, tau_eff_;
};

// The sensor in front of the sampled controller (all zero: the plant's values, unchanged).
struct SensorConfig {
  double force_noise = 0.0;       // std of additive Gaussian noise on lambda [N], one draw per sample
  double force_bias = 0.0;        // [N]
  int force_filter = 0;           // 0 none, 1 first-order, 2 second-order Butterworth low-pass
  double force_cutoff = 0.0;      // [Hz]
  int force_every = 1;            // the force sensor samples every this many control samples (held between)
  double encoder_resolution = 0;  // q quantised to multiples of this [rad or m]; 0: exact
  bool velocity_difference = false;  // qd by backward difference of the (quantised) q
  double velocity_cutoff = 0.0;   // first-order low-pass of that qd [Hz]; 0: none
  int measurement_delay = 0;      // samples
  int actuation_delay = 0;        // samples
  std::uint64_t seed = 0;
  bool active() const {
    return force_noise != 0 || force_bias != 0 || force_filter != 0 || force_every != 1 || encoder_resolution != 0 ||
           velocity_difference || measurement_delay != 0 || actuation_delay != 0;
  }
};

struct RunConfig {
  bool sampled = false;
  int steps_per_sample = 1;
  double period = 1e-3;
  double dt = 1e-4;
  int steps_per_output = 10;
  long n_steps = 0;
  double t0 = 0.0;
  int integrator = 0;  // 0: rk4, 1: midpoint
  double max_velocity = 1e3, max_constraint_error = 1e-3, contact_tolerance = 0.0;
  bool log_normal = true;
  SensorConfig sensor;
};

// Observer at output instants: (t, q, lambda, X).
using Observer = std::function<void(double, const Vec&, const Vec&, const Vec&)>;

enum class Status { Ok = 0, Diverged = 1, NumericalFailure = 2, CallbackError = 3, Interrupted = 4 };

// Asked every few thousand steps whether to stop (Ctrl-C, SIGTERM): the binding takes the GIL
// and runs Python's signal handlers. True stops the run with Status::Interrupted, its log kept.
using InterruptCheck = std::function<bool()>;

struct RunLog {
  int nq = 0, nv = 0, m = 0, r = 0, nz = 0;
  long n = 0;  // rows written
  std::vector<double> t, q, v, X, Xdot, X_d, Xdot_d, lam, lam_d, tau, phi, z, normal;
  Status status = Status::Ok;
  double t_end = 0.0;  // time at which the run stopped
  // Divergence: the values divergence_cause() turns into the message.
  bool finite = true;
  double vmax = 0, dmax = 0, lmin = 0;
  std::string error;                // numerical failure message
  std::shared_ptr<void> callback_error;  // the Python exception
};

// The closed loop (sliding_force.simulator.Simulator.run from a consistent start).
void run(const Plant& plant, Controller& ctrl, const Reference& log_reference, const Vec& q0, const Vec& v0,
         const RunConfig& cfg, RunLog& log, const Observer* observer = nullptr,
         const InterruptCheck* interrupted = nullptr);

struct RunSpec {
  Plant plant;
  std::shared_ptr<const Controller> controller;  // cloned for the run
  std::shared_ptr<const Reference> reference;
  Vec q0, v0;
  RunConfig cfg;
};

// B runs on `threads` threads; each run owns its workspace, so a result does not depend on
// the batch or the thread count.
void run_batch(const std::vector<RunSpec>& specs, std::vector<RunLog>& logs, int threads);

// One evaluation for a checking path driven from Python (scipy's solve_ivp):
// (qdd, zdot, tau, lambda) at (t, q, v, z) with the torque held (hold != nullptr) or computed.
struct Evaluation {
  Vec a, zdot, tau, lam;
};
void evaluate(PlantState& ps, Controller& ctrl, double t, const CRef& q, const CRef& v, const CRef& z,
              const Vec* tau_hold, const Vec& force_prev, Evaluation& out);

// Q = I - J^T (J J^T)^-1 J (eq. 6), the projector on the constraint's null space.
Mat constraint_projector(const Mat& J);

// Cost of the law inside the engine [s per call] (torque + state_derivative).
double time_law(Controller& ctrl, double t, const CRef& z, const Measurement& y, int repeats);

}  // namespace sf
