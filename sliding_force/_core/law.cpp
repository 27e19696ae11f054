// Surfaces, references, the paper's law (eqs. 9-19) and the closed loop. No Pinocchio here:
// the arm is reached through ArmData (plant.cpp).
//
// Every formula follows its Python statement line by line (sliding_force/surfaces.py,
// paths.py, scenarios.py, controllers/sliding_pd.py, simulator.py), so that the two agree
// to rounding; tests/test_core_*.py check that.
#include "engine.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include <Eigen/Geometry>

namespace sf {

namespace {
Mat eye(int n) { return Mat::Identity(n, n); }
}  // namespace

// ---------------------------------------------------------------------------------------
// Surfaces

void Surface::tangent_projector(const Vec& X, Mat& Q) const {
  Mat N;
  normal(X, N);
  const Mat NNt = N * N.transpose();
  Q = eye(dim) - N.transpose() * NNt.partialPivLu().solve(N);
}

Plane::Plane(const Vec& point, const Vec& normal) : p_(point) {
  if (point.size() != normal.size()) throw std::invalid_argument("plane point and normal differ in size");
  const double nn = normal.norm();
  if (!(nn > 0)) throw std::invalid_argument("plane normal is zero");
  n_ = normal / nn;
  dim = static_cast<int>(point.size());
  N_ = n_.transpose();
  Q_ = eye(dim) - n_ * n_.transpose();
  offset_ = n_.dot(p_);
}

void Plane::normal(const Vec&, Mat& N) const { N = N_; }

void Plane::distance(const Vec& X, Vec& d) const {
  d.resize(1);
  d[0] = N_.row(0).dot(X) - offset_;
}

void Plane::constraint_terms(const Vec& X, const Vec&, const Mat& J, const Vec& Jdq, Vec& d, Mat& Jphi,
                             Vec& drift) const {
  d.resize(1);
  d[0] = N_.row(0).dot(X) - offset_;
  Jphi.noalias() = N_ * J;
  drift.resize(1);
  drift[0] = N_.row(0).dot(Jdq);
}

void Plane::tangent_projector(const Vec&, Mat& Q) const { Q = Q_; }

bool Plane::project_motion(const Vec& Y, const Vec& Yd, const Vec& Ydd, Vec& X, Vec& Xd, Vec& Xdd) const {
  X = Y - n_ * n_.dot(Y - p_);
  Xd = Q_ * Yd;
  Xdd = Q_ * Ydd;
  return true;
}

Round::Round(const Vec& center, const Vec& axis, double radius, double side, bool cylinder)
    : c_(center), a_(axis), R_(radius), s_(side), cylinder_(cylinder) {
  dim = static_cast<int>(center.size());
  if (!(radius > 0)) throw std::invalid_argument("radius must be positive");
  if (cylinder) {
    if (dim != 3 || axis.size() != 3) throw std::invalid_argument("a cylinder lives in 3-D");
    a_ = axis / axis.norm();
    P_ = eye(3) - a_ * a_.transpose();
  } else {
    P_ = eye(dim);
  }
}

Vec Round::w_of(const Vec& X) const {
  if (cylinder_) return P_ * (X - c_);
  return X - c_;
}

// gradient G = (s/|w|) w, N = G/|G|, as the Python classes.
void Round::normal(const Vec& X, Mat& N) const {
  const Vec w = w_of(X);
  const Vec G = (s_ / w.norm()) * w;
  N = (G / G.norm()).transpose();
}

void Round::distance(const Vec& X, Vec& d) const {
  const Vec w = w_of(X);
  const double value = s_ * (w.norm() - R_);
  const Vec G = (s_ / w.norm()) * w;
  d.resize(1);
  d[0] = value / G.norm();
}

void Round::constraint_terms(const Vec& X, const Vec& Xdot, const Mat& J, const Vec& Jdq, Vec& d, Mat& Jphi,
                             Vec& drift) const {
  const Vec w = w_of(X);
  const double rho = w.norm();
  const Vec G = (s_ / rho) * w;
  const double Gn = G.norm();
  const Vec n = G / Gn;
  d.resize(1);
  d[0] = s_ * (rho - R_) / Gn;
  Jphi.noalias() = n.transpose() * J;
  // Hessian s/rho (P - u u^T), u = w/rho; Ndot = (dG - n (n.dG)) / |G|, dG = Hs Xdot.
  const Vec u = w / rho;
  const Mat Hs = (s_ / rho) * (P_ - u * u.transpose());
  const Vec dG = Hs * Xdot;
  const Vec Ndot = (dG - n * n.dot(dG)) / Gn;
  drift.resize(1);
  drift[0] = n.dot(Jdq) + Ndot.dot(Xdot);
}

namespace {
// (u, udot, uddot) of u = w/|w| along w(t) (surfaces._radial_motion).
void radial_motion(const Vec& w, const Vec& wd, const Vec& wdd, Vec& u, Vec& ud, Vec& udd) {
  const double rho = w.norm();
  if (!(rho > 0)) throw std::runtime_error("the point is on the centre (or axis) of the surface");
  u = w / rho;
  const double rho_d = u.dot(wd);
  const Vec t1 = wd - u * rho_d;
  ud = t1 / rho;
  const Vec t1_d = wdd - ud * rho_d - u * (ud.dot(wd) + u.dot(wdd));
  udd = t1_d / rho - t1 * rho_d / (rho * rho);
}
}  // namespace

bool Round::project_motion(const Vec& Y, const Vec& Yd, const Vec& Ydd, Vec& X, Vec& Xd, Vec& Xdd) const {
  Vec u, ud, udd;
  if (!cylinder_) {
    radial_motion(Y - c_, Yd, Ydd, u, ud, udd);
    X = c_ + R_ * u;
    Xd = R_ * ud;
    Xdd = R_ * udd;
    return true;
  }
  const Vec d = Y - c_;
  radial_motion(P_ * d, P_ * Yd, P_ * Ydd, u, ud, udd);
  X = c_ + a_ * a_.dot(d) + R_ * u;
  Xd = a_ * a_.dot(Yd) + R_ * ud;
  Xdd = a_ * a_.dot(Ydd) + R_ * udd;
  return true;
}

// ---------------------------------------------------------------------------------------
// References

void SinusoidalPath::sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const {
  const double s = std::sin(w_ * t + ph_);
  const double c = std::cos(w_ * t + ph_);
  X = c_ + (a_ * s) * d_;
  Xd = (a_ * w_ * c) * d_;
  Xdd = (-a_ * w_ * w_ * s) * d_;
}

void CirclePath::sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const {
  double th, thd, thdd;
  if (!has_sweep_) {
    th = ph_ + w_ * t;
    thd = w_;
    thdd = 0.0;
  } else {
    th = ph_ + sweep_ * std::sin(w_ * t);
    thd = sweep_ * w_ * std::cos(w_ * t);
    thdd = -sweep_ * w_ * w_ * std::sin(w_ * t);
  }
  const double c = std::cos(th), s = std::sin(th);
  const Vec radial = c * e1_ + s * e2_;
  const Vec tangent = -s * e1_ + c * e2_;
  X = c_ + r_ * radial;
  Xd = (r_ * thd) * tangent;
  Xdd = (r_ * thdd) * tangent - (r_ * thd * thd) * radial;
}

void ProjectedPath::sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const {
  Vec Y, Yd, Ydd;
  path_->sample(t, Y, Yd, Ydd);
  if (!surface_->project_motion(Y, Yd, Ydd, X, Xd, Xdd))
    throw std::runtime_error("ProjectedPath: the surface has no closed-form projection in the engine");
}

void SinusoidalForce::sample(double t, Vec& lam) const {
  lam.resize(1);
  lam[0] = mean_ + amp_ * std::sin(w_ * t);
}

void Reference::sample(double t, Desired& out) const {
  path_->sample(t, out.X, out.Xd, out.Xdd);
  force_->sample(t, out.force);
  out.t = t;
  out.valid = true;
}

// ---------------------------------------------------------------------------------------
// The paper's law

SlidingPD::SlidingPD(std::shared_ptr<const Arm> estimate, Mat premultiply, std::shared_ptr<const Surface> surface,
                     std::shared_ptr<const Reference> reference, SlidingPDGains gains, JacobianFn jacobian)
    : arm_(std::move(estimate)),
      premultiply_(std::move(premultiply)),
      jacobian_fn_(std::move(jacobian)),
      surface_(std::move(surface)),
      reference_(std::move(reference)),
      g_(std::move(gains)) {
  const ArmInfo info = arm_info(*arm_);
  n_ = info.nv;
  m_ = info.m;
  r_ = surface_->r;
  if (surface_->dim != m_) throw std::invalid_argument("the surface's dimension differs from the task's");
  if (g_.Kd.rows() != n_ || g_.Kd.cols() != n_) throw std::invalid_argument("Kd must be (n, n)");
  if (premultiply_.size() != 0 && (premultiply_.rows() != m_ || premultiply_.cols() != m_))
    throw std::invalid_argument("the Jacobian premultiplier must be (m, m)");
  if (g_.fixed_posture && g_.posture.size() != info.nq) throw std::invalid_argument("posture must have nq entries");
  const OrientationGains& o = g_.orientation;
  k_ = o.rows();
  M_ = m_ + k_;
  if (k_ > 0) {
    if (M_ > n_)
      throw std::invalid_argument("the orientation channel adds " + std::to_string(k_) + " rows to the " +
                                  std::to_string(m_) + " position rows, but the arm has " + std::to_string(n_) +
                                  " joints: the task may have at most as many rows as joints");
    if (o.tool_axis < 0 || o.tool_axis > 2) throw std::invalid_argument("tool axis index must be 0, 1 or 2");
    if (o.target != OrientationTarget::Fixed && (m_ != 3 || r_ != 1))
      throw std::invalid_argument("an orientation target from the surface or the path needs a 3-D task (xyz) and "
                                  "one constraint");
    if (o.target == OrientationTarget::Surface && o.mode == OrientationMode::Full)
      throw std::invalid_argument("the 'surface' target sets the tool axis only; use the 'axis' task, or the "
                                  "'path' target for a whole frame");
    if (!(o.fd_step > 0)) throw std::invalid_argument("the orientation target's difference step must be > 0");
  }
  redundant_ = n_ > M_;
  data_ = std::make_unique<ArmData>(arm_);
  S_p0_ = Vec::Zero(m_);
  S_o0_ = Vec::Zero(k_);
  dF0_ = Vec::Zero(r_);
  posture_ = g_.fixed_posture ? g_.posture : Vec::Zero(info.nq);
  Jraw_.resize(m_, n_);
  Jh_.resize(M_, n_);
  Jw_.resize(3, n_);
  dX_.resize(m_);
  v_p_.resize(m_);
  qdot_r_.resize(n_);
  tmp_n_.resize(n_);
  dq_.resize(n_);
}

std::unique_ptr<Controller> SlidingPD::clone() const {
  return std::make_unique<SlidingPD>(arm_, premultiply_, surface_, reference_, g_, jacobian_fn_);
}

void SlidingPD::switch_fn(const Vec& x, double eps, Eigen::Ref<Vec> out) const {
  const double inv = 1.0 / eps;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    switch (g_.switching) {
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

// S_p = Q_X (dXdot + alpha dX) (projected if asked), S_qp = S_p - S_dp (eq. 10).
void SlidingPD::position_surface(double t, const Measurement& y, Vec& S_p, Vec& S_qp) {
  const Desired& d = reference_->sample_cached(t, desired_);
  dX_ = y.X - d.X;
  S_p = (y.Xdot - d.Xd) + g_.alpha * dX_;
  if (g_.tangent_projection) {
    surface_->tangent_projector(y.X, QX_);
    tmp_m_.noalias() = QX_ * S_p;
    S_p = tmp_m_;
  }
  S_qp = S_p - S_p0_ * std::exp(-g_.kappa_p * (t - t0_));
}


// ---------------------------------------------------------------------------------------
// The orientation channel (docs/theory.md, "Orientation"). Errors and omega are in the world
// frame; the channel's rows T are I (full SO(3)) or the tool's two axes normal to its tool axis
// (axis mode: the spin about the tool axis is left free).

namespace {
Mat3 rotation_about(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}
}  // namespace

void SlidingPD::target_value(double t, Mat& out) {
  const OrientationGains& o = g_.orientation;
  const int k = o.tool_axis;
  if (o.target == OrientationTarget::Fixed) {
    if (o.mode == OrientationMode::Full)
      out = o.R_fixed;
    else
      out = o.R_fixed.col(k);
    return;
  }
  Desired d;
  reference_->sample(t, d);
  Mat N;
  surface_->normal(d.X, N);
  Eigen::Vector3d a = -N.row(0).transpose();  // into the surface: -grad phi / |grad phi|
  if (o.tilt != 0.0) {
    Mat Q;
    surface_->tangent_projector(d.X, Q);
    Eigen::Vector3d b = Q * o.tilt_axis;
    const double nb = b.norm();
    if (!(nb > 1e-9 * o.tilt_axis.norm()))
      throw std::runtime_error("the tilt axis is normal to the surface at the desired point (parallel to the "
                               "untilted tool axis): give a tilt_axis with a part in the tangent plane, e.g. the "
                               "path's direction");
    a = rotation_about(b / nb, o.tilt) * a;
  }
  if (o.target == OrientationTarget::Surface) {
    out = a;
    return;
  }
  // Path: the tool axis a, the next tool axis along the path's velocity (made normal to a).
  Eigen::Vector3d u = d.Xd.head<3>() - a * a.dot(d.Xd.head<3>());
  const double nu = u.norm();
  if (!(nu > 1e-12))
    throw std::runtime_error("the 'path' orientation target needs a moving path: the desired velocity is zero or "
                             "along the tool axis at t = " + std::to_string(t));
  u /= nu;
  Mat3 R;
  R.col(k) = a;
  R.col((k + 1) % 3) = u;
  R.col((k + 2) % 3) = a.cross(u);
  if (o.mode == OrientationMode::Axis)
    out = R.col(k);  // the axis task reads the tool axis only (the path's frame then adds nothing)
  else
    out = R;
}

void SlidingPD::orientation_target(double t, Mat& R_d, Vec& omega_d) {
  if (target_t_valid_ && target_t_ == t) {
    R_d = target_R_;
    omega_d = target_w_;
    return;
  }
  const OrientationGains& o = g_.orientation;
  target_value(t, target_R_);
  if (o.target == OrientationTarget::Fixed) {
    target_w_ = Vec::Zero(3);
  } else {
    const double h = o.fd_step;
    Mat Rp, Rm;
    target_value(t + h, Rp);
    target_value(t - h, Rm);
    if (o.mode == OrientationMode::Full) {
      const Mat3 D = Rp * Rm.transpose();  // world-frame increment over 2h
      target_w_ = log3(D) / (2.0 * h);
    } else {
      const Eigen::Vector3d a = target_R_.col(0);
      const Eigen::Vector3d adot = (Rp.col(0) - Rm.col(0)) / (2.0 * h);
      target_w_ = a.cross(adot);  // the axis' angular velocity with no spin about it
    }
  }
  target_t_ = t;
  target_t_valid_ = true;
  R_d = target_R_;
  omega_d = target_w_;
}

void SlidingPD::orientation_error(double t, const Measurement& y, Vec& e_o, Mat& T, Vec& omega_d) {
  if (y.R.size() != 9 || y.omega.size() != 3)
    throw std::invalid_argument("the orientation channel needs the tool rotation R (3 x 3) and angular velocity "
                                "omega (3) in the measurement");
  const OrientationGains& o = g_.orientation;
  const Eigen::Map<const Mat3> R(y.R.data());
  Mat Rd;
  orientation_target(t, Rd, omega_d);
  if (o.mode == OrientationMode::Full) {
    // e_o = log3(R R_d^T): the world-frame rotation vector taking R_d to R (R = exp(e_o) R_d).
    const Mat3 E = R * Rd.transpose();
    e_o = log3(E);
    T = Mat::Identity(3, 3);
    return;
  }
  // Axis: the rotation vector of the shortest rotation taking a_d to a = R e_k, theta u with
  // u = (a_d x a)/|a_d x a|, theta = atan2(|a_d x a|, a_d . a); normal to a, so it lies in the
  // span of the tool's other two axes, the rows T of the channel.
  const int k = o.tool_axis;
  const Eigen::Vector3d a = R.col(k);
  const Eigen::Vector3d ad = Rd.col(0);
  const Eigen::Vector3d c = ad.cross(a);
  const double s = c.norm(), co = ad.dot(a);
  const double theta = std::atan2(s, co);
  const double f = s > 1e-12 ? theta / s : 1.0 / std::max(co, 1e-300);
  const Eigen::Vector3d e = f * c;
  T.resize(2, 3);
  T.row(0) = R.col((k + 1) % 3).transpose();
  T.row(1) = R.col((k + 2) % 3).transpose();
  e_o = T * e;
}

void SlidingPD::orientation_surface(double t, const Measurement& y, Vec& S_o, Vec& S_qo) {
  orientation_error(t, y, e_o_, T_, omega_d_);
  tmp_m_ = Eigen::Map<const Eigen::Vector3d>(y.omega.data()) - omega_d_;
  S_o.noalias() = T_ * tmp_m_;
  S_o += g_.orientation.alpha_o * e_o_;
  S_qo = S_o - S_o0_ * std::exp(-g_.orientation.kappa_o * (t - t0_));
}

void SlidingPD::factorise() {
  if (!redundant_ && g_.damping == 0.0) {
    lu_m_.compute(Jh_);
    return;
  }
  JJt_.noalias() = Jh_ * Jh_.transpose();
  JJt_.diagonal().array() += g_.damping * g_.damping;
  lu_m_.compute(JJt_);
}

void SlidingPD::inverse_jacobian(const CRef& x, Vec& out) {
  if (!redundant_ && g_.damping == 0.0) {
    out = lu_m_.solve(x);
    return;
  }
  tmp_m2_ = lu_m_.solve(x);
  out.noalias() = Jh_.transpose() * tmp_m2_;
}

void SlidingPD::null_space_project(const CRef& x, Vec& out) {
  tmp_m_.noalias() = Jh_ * x;
  tmp_m2_ = lu_m_.solve(tmp_m_);
  out = x;
  out.noalias() -= Jh_.transpose() * tmp_m2_;
}

// Eq. 15 in the chosen reading; leaves J-hat in Jh_, J-hat_phi in Jphi_, S_qf in S_qf_.
void SlidingPD::nominal_reference(double t, const CRef& z, const Measurement& y, Vec& qdot_r) {
  const Desired& d = reference_->sample_cached(t, desired_);
  const auto I_p = z.head(m_);
  const auto dF = z.segment(m_, r_);
  const auto I_f = z.segment(m_ + r_, r_);
  dX_ = y.X - d.X;
  v_p_ = d.Xd - g_.alpha * dX_ + S_p0_ * std::exp(-g_.kappa_p * (t - t0_)) - g_.gamma_p * I_p;
  if (g_.tangent_projection) {
    surface_->tangent_projector(y.X, QX_);
    tmp_m_.noalias() = QX_ * v_p_;
    v_p_ = tmp_m_;
  }
  S_qf_ = dF - dF0_ * std::exp(-g_.kappa_f * (t - t0_));
  S_vf_ = S_qf_ + g_.gamma_F * I_f;
  surface_->normal(y.X, N_);
  if (k_ == 0) {
    if (jacobian_fn_) {
      jacobian_fn_(y.q, Jh_);
      if (Jh_.rows() != m_ || Jh_.cols() != n_) throw std::runtime_error("the Jacobian callback gave a wrong shape");
    } else if (premultiply_.size() != 0) {
      data_->jacobian(y.q, Jraw_);
      Jh_.noalias() = premultiply_ * Jraw_;
    } else {
      data_->jacobian(y.q, Jh_);
    }
    Jphi_.noalias() = N_ * Jh_;
  } else {
    // Stacked task: J-hat = [J-hat_p; T J-hat_w]. The position rows as without orientation (the
    // callback or (I + Delta) apply to them); the angular rows are the estimate's.
    data_->jacobian_with_angular(y.q, Jraw_, Jw_);
    if (jacobian_fn_) {
      jacobian_fn_(y.q, Jraw_);
      if (Jraw_.rows() != m_ || Jraw_.cols() != n_) throw std::runtime_error("the Jacobian callback gave a wrong shape");
      Jh_.topRows(m_) = Jraw_;
    } else if (premultiply_.size() != 0) {
      Jh_.topRows(m_).noalias() = premultiply_ * Jraw_;
    } else {
      Jh_.topRows(m_) = Jraw_;
    }
    orientation_error(t, y, e_o_, T_, omega_d_);
    Jh_.bottomRows(k_).noalias() = T_ * Jw_;
    // v_o = T omega_d - alpha_o e_o + S_do - gamma_o int sw(S_qo)
    const OrientationGains& o = g_.orientation;
    v_o_.noalias() = T_ * omega_d_;
    v_o_ += -o.alpha_o * e_o_ + S_o0_ * std::exp(-o.kappa_o * (t - t0_)) - o.gamma_o * z.tail(k_);
    // J-hat_phi = [J_phiX, 0] J-hat: the constraint acts on the position rows only.
    Jphi_.noalias() = N_ * Jh_.topRows(m_);
    tmp_m_.resize(M_);
    tmp_m_.head(m_) = v_p_;
    tmp_m_.tail(k_) = v_o_;
    v_p_ = tmp_m_;
  }
  factorise();
  if (g_.task_reading) {
    rhs_ = v_p_;
    rhs_.head(m_).noalias() += g_.beta * (N_.transpose() * S_vf_);
    inverse_jacobian(rhs_, qdot_r);
  } else {
    // Q u = u - J_phi^T (J_phi J_phi^T)^-1 J_phi u with u = J-hat^-1 v_p (eq. 6), + beta J_phi^T S_vf
    inverse_jacobian(v_p_, u_);
    JJr_.noalias() = Jphi_ * Jphi_.transpose();
    lu_r_.compute(JJr_);
    tmp_r_.noalias() = Jphi_ * u_;
    tmp_r2_ = lu_r_.solve(tmp_r_);
    qdot_r = u_;
    qdot_r.noalias() -= Jphi_.transpose() * tmp_r2_;
    qdot_r.noalias() += g_.beta * (Jphi_.transpose() * S_vf_);
  }
  if (redundant_ && g_.posture_gain > 0) {
    data_->difference(posture_, y.q, dq_);
    null_space_project(dq_, tmp_n_);
    qdot_r.noalias() -= g_.posture_gain * tmp_n_;
  }
}

void SlidingPD::reset(double t0, const Measurement& y0, Vec& z0) {
  t0_ = t0;
  desired_.valid = false;
  if (!g_.fixed_posture) posture_ = y0.q;
  S_p0_.setZero();
  dF0_.setZero();
  target_t_valid_ = false;
  Vec S_p(m_), S_qp(m_);
  position_surface(t0, y0, S_p, S_qp);
  S_p0_ = S_p;
  if (k_ > 0) {
    S_o0_.setZero();
    Vec S_o, S_qo;
    orientation_surface(t0, y0, S_o, S_qo);
    S_o0_ = S_o;
  }
  z0 = Vec::Zero(n_states());
}

// Eq. 19: tau = Kd (qdot_r - v) + J-hat_phi^T (eta dF - lambda_d + gamma_F (tanh(mu S_qf) + eta I_f))
//              [- K_null (I - J-hat^+ J-hat) v on a redundant arm].
void SlidingPD::torque(double t, const CRef& z, const Measurement& y, Vec& tau) {
  nominal_reference(t, z, y, qdot_r_);
  const Desired& d = reference_->sample_cached(t, desired_);
  const auto dF = z.segment(m_, r_);
  const auto I_f = z.segment(m_ + r_, r_);
  f_.resize(r_);
  for (int i = 0; i < r_; ++i)
    f_[i] = g_.eta * dF[i] - d.force[i] + g_.gamma_F * (std::tanh(g_.mu * S_qf_[i]) + g_.eta * I_f[i]);
  tmp_n_ = qdot_r_ - y.v;
  tau.noalias() = g_.Kd * tmp_n_;
  tau.noalias() += Jphi_.transpose() * f_;
  if (redundant_) {
    null_space_project(y.v, tmp_n2_);
    tau.noalias() -= g_.null_damping * tmp_n2_;
  }
}

// zdot = (sw(S_qp), lambda - lambda_d, sw(S_qf)).
void SlidingPD::state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) {
  S_p_.resize(m_);
  S_qp_.resize(m_);
  position_surface(t, y, S_p_, S_qp_);
  const Desired& d = reference_->sample_cached(t, desired_);
  S_qf2_ = z.segment(m_, r_) - dF0_ * std::exp(-g_.kappa_f * (t - t0_));
  zdot.resize(n_states());
  switch_fn(S_qp_, g_.eps_p, zdot.head(m_));
  zdot.segment(m_, r_) = y.force - d.force;
  switch_fn(S_qf2_, g_.eps_f, zdot.segment(m_ + r_, r_));
  if (k_ > 0) {
    orientation_surface(t, y, S_o_, S_qo_);
    switch_fn(S_qo_, g_.orientation.eps_o, zdot.tail(k_));
  }
}

void SlidingPD::pieces(double t, const CRef& z, const Measurement& y, Pieces& out) {
  out.S_p.resize(m_);
  out.S_qp.resize(m_);
  position_surface(t, y, out.S_p, out.S_qp);
  out.S_dp = out.S_p - out.S_qp;
  out.dX = dX_;
  surface_->tangent_projector(y.X, out.Q_X);
  torque(t, z, y, out.tau);
  out.qdot_r = qdot_r_;
  out.Jh = Jh_;
  out.Jphi = Jphi_;
  out.S_qf = S_qf_;
  out.S_vf = S_vf_;
  state_derivative(t, z, y, out.zdot);
  if (k_ > 0) {
    orientation_surface(t, y, out.S_o, out.S_qo);
    out.S_do = out.S_o - out.S_qo;
    out.e_o = e_o_;
    out.T = T_;
    out.omega_d = omega_d_;
    orientation_target(t, out.R_d, out.omega_d);
  }
}

Mat constraint_projector(const Mat& J) {
  const Mat JJt = J * J.transpose();
  return Mat::Identity(J.cols(), J.cols()) - J.transpose() * JJt.partialPivLu().solve(J);
}

double time_law(Controller& ctrl, double t, const CRef& z, const Measurement& y, int repeats) {
  Vec tau, zdot;
  double sink = 0.0;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < repeats; ++k) {
    // A new time at every call, so that nothing is served from the reference cache.
    const double tk = t + 1e-9 * k;
    ctrl.torque(tk, z, y, tau);
    ctrl.state_derivative(tk, z, y, zdot);
    sink += tau[0] + zdot[0];
  }
  const auto stop = std::chrono::steady_clock::now();
  if (sink == 12345.678) throw std::runtime_error("unlikely");
  return std::chrono::duration<double>(stop - start).count() / repeats;
}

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
  for (const Vec* p : {&plant.viscous, &plant.coulomb, &plant.effort})
    if (p->size() != 0 && p->size() != n)
      throw std::invalid_argument("friction and effort vectors need one entry per joint velocity (" +
                                  std::to_string(n) + "); got " + std::to_string(p->size()));
  if (plant.coulomb.size() != 0 && !(plant.coulomb_width > 0))
    throw std::invalid_argument("Coulomb friction needs its smoothing width coulomb_width > 0 [rad/s]");
  if (plant.compliant && !(plant.stiffness > 0 && plant.contact_damping >= 0))
    throw std::invalid_argument("a compliant contact needs stiffness > 0 and damping >= 0");
}

void Plant::friction(const CRef& v, Vec& out) const {
  out = Vec::Zero(v.size());
  if (viscous.size()) out += viscous.cwiseProduct(v);
  if (coulomb.size())
    for (Eigen::Index i = 0; i < v.size(); ++i) out[i] += coulomb[i] * std::tanh(v[i] / coulomb_width);
}

// d, J_phi and gamma = Jdot_phi qd + 2 w J_phi qd + w^2 d (Simulator._terms); compliant:
// lambda = max(0, k(-d) - c J_phi qd) at this state (d = phi/|grad phi|, so J_phi qd = d-dot).
void PlantState::terms(const CRef& q, const CRef& v) {
  data_.dynamics_terms(q, v, X, J, Jdq);
  Xdot.noalias() = J * v;
  if (orientation) data_.frame_orientation(v, R, omega);
  surface_->constraint_terms(X, Xdot, J, Jdq, dist, Jphi, gamma);
  if (!plant_.compliant) {
    gamma.noalias() += (2.0 * w_) * (Jphi * v);
    gamma += (w_ * w_) * dist;
    data_.factorise_constraint(Jphi);
  } else {
    data_.factorise_mass();
    lam_c_.noalias() = -plant_.contact_damping * (Jphi * v);
    lam_c_ -= plant_.stiffness * dist;
    lam_c_ = lam_c_.cwiseMax(0.0);
  }
  if (plant_.has_friction()) plant_.friction(v, fric);
}

void PlantState::solve(const Vec& tau, Vec& a, Vec& lam) {
  const Vec* t = &tau;
  if (plant_.has_friction()) {
    tau_eff_ = tau - fric;
    t = &tau_eff_;
  }
  if (!plant_.compliant) {
    data_.solve_constrained(*t, Jphi, gamma, a, lam);
    return;
  }
  if (t != &tau_eff_) tau_eff_ = tau;
  tau_eff_.noalias() += Jphi.transpose() * lam_c_;
  data_.solve_free(tau_eff_, a);
  lam = lam_c_;
}

// ---------------------------------------------------------------------------------------
// The closed loop

namespace {

struct Stage {
  Vec a, zdot, tau, lam;
};

// Simulator._evaluate after the plant's terms at (q, v): torque (with the previous force) or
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
    out.tau = *tau_hold;
    ps.plant().saturate(out.tau);  // a no-op for the engine's own holds, which are saturated already
    ps.solve(out.tau, out.a, out.lam);
  }
}

// The sensor in front of the sampled controller (SensorConfig), one call of sense() per control
// sample: lambda + bias + noise through a low-pass filter; q quantised; qd by backward difference
// of the quantised q through a first-order low-pass; X, Xdot from the measured (q, qd). Then the
// measurement delay (a queue of sensed samples) and the actuation delay (a queue of commands).
// Both queues start full of their first entry: the controller has been running since before t0.
class Sensor {
 public:
  struct Sample {
    Vec q, v, X, Xdot, f, R, omega;  // R, omega (orientation channel): the plant's, delayed but not quantised
  };

  Sensor(const SensorConfig& c, double period, const Plant& plant)
      : c_(c), T_(period), rng_(c.seed), kin_(c.encoder_resolution > 0 || c.velocity_difference
                                                 ? std::make_unique<ArmData>(plant.arm)
                                                 : nullptr) {
    if (c.force_every < 1) throw std::invalid_argument("the force sensor's sample divider must be >= 1");
    const double Tf = T_ * c.force_every;  // the force sensor's own period; its filter runs at that rate
    if (c.force_filter == 1) {
      a1_ = 1.0 - std::exp(-2.0 * M_PI * c.force_cutoff * Tf);
    } else if (c.force_filter == 2) {
      // Butterworth by the bilinear transform, pre-warped at the cut-off.
      const double K = std::tan(M_PI * c.force_cutoff * Tf), n = 1.0 / (1.0 + std::sqrt(2.0) * K + K * K);
      b0_ = K * K * n;
      b1_ = 2.0 * b0_;
      a1b_ = 2.0 * (K * K - 1.0) * n;
      a2b_ = (1.0 - std::sqrt(2.0) * K + K * K) * n;
    }
    if (c.velocity_cutoff > 0) av_ = 1.0 - std::exp(-2.0 * M_PI * c.velocity_cutoff * T_);
  }

  void sense(const Vec& q, const Vec& v, const Vec& X, const Vec& Xdot, const Vec& force, const Vec& R,
             const Vec& omega) {
    Sample s;
    s.R = R;
    s.omega = omega;
    // Force: bias, noise, filter, at the sensor's own samples (every force_every control samples;
    // the reading is held in between).
    const bool force_sample = count_++ % c_.force_every == 0;
    if (!force_sample) {
      s.f = f_held_;
    } else {
      sense_force(force, s.f);
      f_held_ = s.f;
    }
    sense_motion(q, v, X, Xdot, s);
    first_ = false;
    queue_.push_back(std::move(s));
    while (static_cast<int>(queue_.size()) > c_.measurement_delay + 1) queue_.pop_front();
  }

  // The measurement the controller gets now: the one sensed measurement_delay samples ago.
  const Sample& delayed() const { return queue_.front(); }

  // The command to apply now: the one given actuation_delay samples ago.
  void actuate(const Vec& command, Vec& applied) {
    commands_.push_back(command);
    while (static_cast<int>(commands_.size()) > c_.actuation_delay + 1) commands_.pop_front();
    applied = commands_.front();
  }

 private:
  void sense_force(const Vec& force, Vec& out) {
    f_raw_ = force;
    f_raw_.array() += c_.force_bias;
    if (c_.force_noise > 0)
      for (Eigen::Index i = 0; i < f_raw_.size(); ++i) f_raw_[i] += c_.force_noise * normal_(rng_);
    if (first_) {
      f1_ = f_raw_;
      x1_ = x2_ = y1_ = y2_ = f_raw_;
    }
    if (c_.force_filter == 0) {
      out = f_raw_;
    } else if (c_.force_filter == 1) {
      f1_ += a1_ * (f_raw_ - f1_);
      out = f1_;
    } else {
      out = b0_ * f_raw_ + b1_ * x1_ + b0_ * x2_ - a1b_ * y1_ - a2b_ * y2_;
      x2_ = x1_;
      x1_ = f_raw_;
      y2_ = y1_;
      y1_ = out;
    }
  }

  // Encoder and velocity, then X, Xdot from the measured (q, qd).
  void sense_motion(const Vec& q, const Vec& v, const Vec& X, const Vec& Xdot, Sample& s) {
    if (kin_) {
      s.q = q;
      if (c_.encoder_resolution > 0)
        for (Eigen::Index i = 0; i < q.size(); ++i) s.q[i] = c_.encoder_resolution * std::round(q[i] / c_.encoder_resolution);
      if (c_.velocity_difference) {
        if (first_) {
          vf_ = v;
        } else {
          kin_->difference(q_prev_, s.q, dv_);
          dv_ /= T_;
          if (av_ > 0)
            vf_ += av_ * (dv_ - vf_);
          else
            vf_ = dv_;
        }
        s.v = vf_;
      } else {
        s.v = v;
      }
      q_prev_ = s.q;
      J_.resize(X.size(), v.size());
      s.X.resize(X.size());
      kin_->jacobian(s.q, J_);
      kin_->position(s.q, s.X);
      s.Xdot.noalias() = J_ * s.v;
    } else {
      s.q = q;
      s.v = v;
      s.X = X;
      s.Xdot = Xdot;
    }
  }

  SensorConfig c_;
  double T_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::unique_ptr<ArmData> kin_;
  bool first_ = true;
  long count_ = 0;
  double a1_ = 0, b0_ = 0, b1_ = 0, a1b_ = 0, a2b_ = 0, av_ = 0;
  Vec f_raw_, f_held_, f1_, x1_, x2_, y1_, y2_, q_prev_, vf_, dv_;
  Mat J_;
  std::deque<Sample> queue_;
  std::deque<Vec> commands_;
};


class Loop {
 public:
  Loop(const Plant& plant, Controller& ctrl, const Reference& ref, const RunConfig& cfg, RunLog& log,
       const Observer* observer, const InterruptCheck* interrupted)
      : ps_(plant), ctrl_(ctrl), ref_(ref), cfg_(cfg), log_(log), observer_(observer), interrupted_(interrupted) {
    ps_.orientation = ctrl.needs_orientation();
  }

  void run(const Vec& q0, const Vec& v0);

 private:
  void eval(double t, const Vec& q, const Vec& v, const Vec& z, const Vec* hold, const Vec& fprev, Stage& s) {
    ps_.terms(q, v);
    evaluate_at(ps_, ctrl_, t, q, v, z, hold, fprev, s);
  }
  void record(double t, const Vec& q, const Vec& v, const Vec& z, const Stage& first);
  bool check(const Vec& q, const Vec& v, const Vec& z, const Stage& first);
  // One trial stage of a step from (q_, v_, z_): advanced by h along (vel, from.a, from.zdot),
  // then evaluated at t (z stays at z_ under a held torque: the sampled law's state is held).
  void trial(double t, double h, const Vec& vel, const Stage& from, const Vec* hold, Vec& qk, Vec& vk, Vec& zk,
             Stage& out);
  void step_rk4(double t, const Vec* hold, const Stage& first);
  void step_midpoint(double t, const Vec* hold, const Stage& first);

  PlantState ps_;
  Controller& ctrl_;
  const Reference& ref_;
  const RunConfig& cfg_;
  RunLog& log_;
  const Observer* observer_;
  const InterruptCheck* interrupted_;
  Vec q_, v_, z_, force_prev_;
  Stage s2_, s3_, s4_;
  Vec q2_, v2_, z2_, q3_, v3_, z3_, q4_, v4_, z4_, dq_, q_new_, a_tmp_;
  Desired desired_;
  Mat normal_;
  std::unique_ptr<Sensor> sensor_;
  Vec tau_cmd_;
};

void Loop::record(double t, const Vec& q, const Vec& v, const Vec& z, const Stage& first) {
  RunLog& L = log_;
  auto put = [](std::vector<double>& dst, const Vec& x) { dst.insert(dst.end(), x.data(), x.data() + x.size()); };
  L.t.push_back(t);
  put(L.q, q);
  put(L.v, v);
  put(L.X, ps_.X);
  put(L.Xdot, ps_.Xdot);
  ref_.sample(t, desired_);
  put(L.X_d, desired_.X);
  put(L.Xdot_d, desired_.Xd);
  put(L.lam, first.lam);
  put(L.lam_d, desired_.force);
  put(L.tau, first.tau);
  put(L.phi, ps_.dist);
  put(L.z, z);
  if (cfg_.log_normal) {
    ps_.surface().normal(ps_.X, normal_);
    for (int i = 0; i < normal_.rows(); ++i)
      for (int j = 0; j < normal_.cols(); ++j) L.normal.push_back(normal_(i, j));
  }
  L.n += 1;
  if (observer_ != nullptr && *observer_) (*observer_)(t, q, first.lam, ps_.X);
}

// Simulator._check: same order of causes; the message is built in Python (divergence_cause).
bool Loop::check(const Vec& q, const Vec& v, const Vec& z, const Stage& first) {
  const bool finite = std::isfinite(q.sum() + v.sum() + z.sum() + first.tau.sum() + first.a.sum());
  const double vmax = v.size() ? v.cwiseAbs().maxCoeff() : 0.0;
  const double dmax = ps_.dist.cwiseAbs().maxCoeff();
  const double lmin = first.lam.minCoeff();
  // NaN compares false: a NaN speed or distance is caught by `finite` first, as in Python.
  // A compliant contact may open and penetrate: neither is a failure, only blow-ups are.
  const bool rigid = !ps_.plant().compliant;
  const bool bad = !finite || vmax > cfg_.max_velocity ||
                   (rigid && (dmax > cfg_.max_constraint_error || lmin < -cfg_.contact_tolerance));
  if (bad) {
    log_.status = Status::Diverged;
    log_.finite = finite;
    log_.vmax = vmax;
    log_.dmax = dmax;
    log_.lmin = lmin;
  }
  return bad;
}

void Loop::trial(double t, double h, const Vec& vel, const Stage& from, const Vec* hold, Vec& qk, Vec& vk,
                 Vec& zk, Stage& out) {
  const bool cont = hold == nullptr;
  dq_ = h * vel;
  ps_.data().integrate(q_, dq_, qk);
  vk = v_ + h * from.a;
  if (cont) zk = z_ + h * from.zdot;
  eval(t, qk, vk, cont ? zk : z_, hold, from.lam, out);
}

void Loop::step_rk4(double t, const Vec* hold, const Stage& first) {
  const double dt = cfg_.dt, h2 = 0.5 * cfg_.dt;
  trial(t + h2, h2, v_, first, hold, q2_, v2_, z2_, s2_);
  trial(t + h2, h2, v2_, s2_, hold, q3_, v3_, z3_, s3_);
  trial(t + dt, dt, v3_, s3_, hold, q4_, v4_, z4_, s4_);
  const double s = dt / 6.0;
  dq_ = s * (v_ + 2.0 * v2_ + 2.0 * v3_ + v4_);
  ps_.data().integrate(q_, dq_, q_new_);
  v_ += s * (first.a + 2.0 * s2_.a + 2.0 * s3_.a + s4_.a);
  if (hold == nullptr) z_ += s * (first.zdot + 2.0 * s2_.zdot + 2.0 * s3_.zdot + s4_.zdot);
  q_.swap(q_new_);
  force_prev_ = s4_.lam;
}

void Loop::step_midpoint(double t, const Vec* hold, const Stage& first) {
  const double dt = cfg_.dt, h2 = 0.5 * cfg_.dt;
  trial(t + h2, h2, v_, first, hold, q2_, v2_, z2_, s2_);
  dq_ = dt * v2_;
  ps_.data().integrate(q_, dq_, q_new_);
  v_ += dt * s2_.a;
  if (hold == nullptr) z_ += dt * s2_.zdot;
  q_.swap(q_new_);
  force_prev_ = s2_.lam;
}

void Loop::run(const Vec& q0, const Vec& v0) {
  RunLog& L = log_;
  q_ = q0;
  v_ = v0;
  const int n = ps_.data().nv();
  L.nq = ps_.data().nq();
  L.nv = n;
  L.m = ps_.data().m();
  L.r = ps_.surface().r;
  const long n_out = cfg_.n_steps / cfg_.steps_per_output + 1;
  const double t0 = cfg_.t0;
  long k = 0;
  try {
    // Force "sensed" before any torque is applied: the force with tau = 0.
    ps_.terms(q_, v_);
    Stage first;
    const Vec zero = Vec::Zero(n);
    ps_.solve(zero, first.a, first.lam);
    force_prev_ = first.lam;
    const bool sensing = cfg_.sampled && cfg_.sensor.active();
    if (sensing) {
      // The first sample's measurement, which the controller starts from.
      sensor_ = std::make_unique<Sensor>(cfg_.sensor, cfg_.period, ps_.plant());
      sensor_->sense(q_, v_, ps_.X, ps_.Xdot, force_prev_, ps_.R, ps_.omega);
      const Sensor::Sample& s = sensor_->delayed();
      const Measurement y0{t0, s.q, s.v, s.X, s.Xdot, s.f, s.R, s.omega};
      ctrl_.reset(t0, y0, z_);
    } else {
      const Measurement y0{t0, q_, v_, ps_.X, ps_.Xdot, force_prev_, ps_.R, ps_.omega};
      ctrl_.reset(t0, y0, z_);
    }
    L.nz = static_cast<int>(z_.size());
    // Reserve at most 2^16 rows: a long run's log grows as it runs, never sized by a duration
    // that may not be reached.
    const std::size_t rows = static_cast<std::size_t>(std::min<long>(n_out, 1L << 16));
    L.t.reserve(rows);
    for (auto* b : {&L.q}) b->reserve(rows * L.nq);
    for (auto* b : {&L.v, &L.tau}) b->reserve(rows * n);
    for (auto* b : {&L.X, &L.Xdot, &L.X_d, &L.Xdot_d}) b->reserve(rows * L.m);
    for (auto* b : {&L.lam, &L.lam_d, &L.phi}) b->reserve(rows * L.r);
    L.z.reserve(rows * L.nz);
    if (cfg_.log_normal) L.normal.reserve(rows * L.r * L.m);
    const bool sampled = cfg_.sampled;
    Vec tau_hold, zdot_hold;
    bool have_hold = false;
    while (true) {
      const double t = t0 + k * cfg_.dt;
      if (sampled && k % cfg_.steps_per_sample == 0) {
        if (have_hold) z_ = z_ + cfg_.period * zdot_hold;
        ps_.terms(q_, v_);
        if (have_hold) {
          // The force sensor reads the force under the torque still held.
          ps_.solve(tau_hold, a_tmp_, force_prev_);
        }
        if (!sensing) {
          const Measurement y{t, q_, v_, ps_.X, ps_.Xdot, force_prev_, ps_.R, ps_.omega};
          ctrl_.torque(t, z_, y, tau_hold);
          ctrl_.state_derivative(t, z_, y, zdot_hold);
          ps_.plant().saturate(tau_hold);
        } else {
          if (k != 0) sensor_->sense(q_, v_, ps_.X, ps_.Xdot, force_prev_, ps_.R, ps_.omega);
          const Sensor::Sample& s = sensor_->delayed();
          const Measurement y{t, s.q, s.v, s.X, s.Xdot, s.f, s.R, s.omega};
          ctrl_.torque(t, z_, y, tau_cmd_);
          ctrl_.state_derivative(t, z_, y, zdot_hold);
          ps_.plant().saturate(tau_cmd_);
          sensor_->actuate(tau_cmd_, tau_hold);
        }
        have_hold = true;
        evaluate_at(ps_, ctrl_, t, q_, v_, z_, &tau_hold, force_prev_, first);
      } else {
        eval(t, q_, v_, z_, have_hold ? &tau_hold : nullptr, force_prev_, first);
      }
      force_prev_ = first.lam;
      if (k % cfg_.steps_per_output == 0) record(t, q_, v_, z_, first);
      if (check(q_, v_, z_, first)) break;
      if (k == cfg_.n_steps) break;
      if (interrupted_ != nullptr && (k & 4095) == 0 && (*interrupted_)()) {
        L.status = Status::Interrupted;
        break;
      }
      const Vec* hold = have_hold ? &tau_hold : nullptr;
      if (cfg_.integrator == 0)
        step_rk4(t, hold, first);
      else
        step_midpoint(t, hold, first);
      ++k;
    }
  } catch (const CallbackAbort& e) {
    L.status = Status::CallbackError;
    L.callback_error = e.payload;
  } catch (const std::exception& e) {
    L.status = Status::NumericalFailure;
    L.error = e.what();
  }
  L.t_end = t0 + k * cfg_.dt;
}

}  // namespace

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

void run(const Plant& plant, Controller& ctrl, const Reference& log_reference, const Vec& q0, const Vec& v0,
         const RunConfig& cfg, RunLog& log, const Observer* observer, const InterruptCheck* interrupted) {
  if (cfg.steps_per_output < 1 || cfg.steps_per_sample < 1 || cfg.n_steps < 0 || !(cfg.dt > 0))
    throw std::invalid_argument("bad run configuration");
  Loop loop(plant, ctrl, log_reference, cfg, log, observer, interrupted);
  loop.run(q0, v0);
}

void run_batch(const std::vector<RunSpec>& specs, std::vector<RunLog>& logs, int threads) {
  logs.assign(specs.size(), RunLog{});
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    while (true) {
      const std::size_t i = next.fetch_add(1);
      if (i >= specs.size()) return;
      const RunSpec& s = specs[i];
      try {
        auto ctrl = s.controller->clone();
        run(s.plant, *ctrl, *s.reference, s.q0, s.v0, s.cfg, logs[i]);
      } catch (const CallbackAbort& e) {
        logs[i].status = Status::CallbackError;
        logs[i].callback_error = e.payload;
      } catch (const std::exception& e) {
        logs[i].status = Status::NumericalFailure;
        logs[i].error = e.what();
      }
    }
  };
  const int nt = std::max(1, std::min<int>(threads, static_cast<int>(specs.size())));
  if (nt == 1) {
    worker();
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(nt);
  for (int i = 0; i < nt; ++i) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
}

}  // namespace sf
