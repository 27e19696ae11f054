// The paper's law (eqs. 9-19) and its orientation channel, line by line as
// sliding_force/controllers/sliding_pd.py; tests/test_core_*.py check the two agree to rounding.
#include "sliding_pd.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Geometry>

namespace sf {

// ---------------------------------------------------------------------------------------
// The paper's law

SlidingPD::SlidingPD(std::shared_ptr<const Arm> estimate, Mat premultiply, std::shared_ptr<const Surface> surface,
                     std::shared_ptr<const Reference> reference, SlidingPDGains gains, JacobianFn jacobian)
    : TaskLaw(std::move(estimate), JacobianSource{std::move(premultiply), std::move(jacobian)}, std::move(surface),
              std::move(reference)),
      g_(std::move(gains)) {
  check_Kd(g_.Kd);
  if (g_.posture.size() != 0 && g_.posture.size() != nq_) throw std::invalid_argument("posture must have nq entries");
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
    if (o.target == OrientationTarget::Surface && o.task == OrientationMode::Full)
      throw std::invalid_argument("the 'surface' target sets the tool axis only; use the 'axis' task, or the "
                                  "'path' target for a whole frame");
    if (!(o.fd_step > 0)) throw std::invalid_argument("the orientation target's difference step must be > 0");
  }
  redundant_ = n_ > M_;
  S_p0_ = Vec::Zero(m_);
  S_o0_ = Vec::Zero(k_);
  dF0_ = Vec::Zero(r_);
  posture_ = g_.posture.size() != 0 ? g_.posture : Vec::Zero(nq_);
  Jh_.resize(M_, n_);
  Jw_.resize(3, n_);
  dX_.resize(m_);
  X_.resize(m_);
  v_p_.resize(m_);
  qdot_r_.resize(n_);
  tmp_n_.resize(n_);
  dq_.resize(n_);
}

std::unique_ptr<Controller> SlidingPD::clone() const {
  return std::make_unique<SlidingPD>(arm_, jacobian_.premultiply, surface_, reference_, g_, jacobian_.callback);
}

void SlidingPD::decays(double t) {
  if (decay_valid_ && decay_t_ == t) return;
  decay_p_ = std::exp(-g_.kappa_p * (t - t0_));
  decay_f_ = std::exp(-g_.kappa_f * (t - t0_));
  decay_t_ = t;
  decay_valid_ = true;
}

namespace {
// out = A x. The law's products are small: a coefficient loop when the inner size is at most 3
// (sequential sums: what Eigen's lazy product computes at those sizes, so the bits stay), Eigen's
// lazy product otherwise (its sums over 4 or more terms go in another order).
inline void small_mul(const Mat& A, const double* x, Vec& out) {
  const Eigen::Index rows = A.rows(), inner = A.cols();
  if (inner > 3) {
    out.noalias() = A.lazyProduct(Eigen::Map<const Vec>(x, inner));
    return;
  }
  out.resize(rows);
  for (Eigen::Index i = 0; i < rows; ++i) {
    double s = A(i, 0) * x[0];
    for (Eigen::Index j = 1; j < inner; ++j) s += A(i, j) * x[j];
    out[i] = s;
  }
}
}  // namespace

// S_p = Q_X (dXdot + alpha dX) (projected if asked), S_qp = S_p - S_dp (eq. 10). Coefficient loops
// (m <= 3 entries: Eigen's vector expressions cost more than their arithmetic), in Eigen's order.
void SlidingPD::position_surface(double t, const Measurement& y, Vec& S_p, Vec& S_qp) {
  const Desired& d = reference_->sample_cached(t, desired_);
  decays(t);
  S_p.resize(m_);
  S_qp.resize(m_);
  for (int i = 0; i < m_; ++i) {
    dX_[i] = y.X[i] - d.X[i];
    S_p[i] = (y.Xdot[i] - d.Xd[i]) + g_.alpha * dX_[i];
  }
  if (g_.tangent_projection) {
    copy_few(y.X.data(), y.X.size(), X_.data());  // the surface takes a Vec
    surface_->tangent_projector(X_, QX_);
    small_mul(QX_, S_p.data(), S_tmp_);
    copy_few(S_tmp_.data(), S_tmp_.size(), S_p.data());
  }
  for (int i = 0; i < m_; ++i) S_qp[i] = S_p[i] - S_p0_[i] * decay_p_;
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
    if (o.task == OrientationMode::Full)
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
  if (o.task == OrientationMode::Axis)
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
    if (o.task == OrientationMode::Full) {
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
  if (o.task == OrientationMode::Full) {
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
  S_o.noalias() = T_.lazyProduct(tmp_m_);
  S_o += g_.orientation.alpha_o * e_o_;
  S_qo = S_o - S_o0_ * std::exp(-g_.orientation.kappa_o * (t - t0_));
}

namespace {
// A^-1 of a 1x1, 2x2 or 3x3 A in closed form (Eigen's cofactor inverse), into inv; false for larger A.
bool small_inverse(const Mat& A, Mat& inv) {
  const auto k = A.rows();
  if (k > 3) return false;
  if (inv.rows() != k || inv.cols() != k) inv.resize(k, k);
  if (k == 1)
    inv(0, 0) = 1.0 / A(0, 0);
  else if (k == 2)
    Eigen::Map<Eigen::Matrix2d>(inv.data()) = Eigen::Map<const Eigen::Matrix2d>(A.data()).inverse();
  else
    Eigen::Map<Eigen::Matrix3d>(inv.data()) = Eigen::Map<const Eigen::Matrix3d>(A.data()).inverse();
  return true;
}
}  // namespace

void SlidingPD::factorise() {
  const Mat* A = &Jh_;
  if (redundant_ || g_.damping != 0.0) {
    JJt_.noalias() = Jh_.lazyProduct(Jh_.transpose());  // small sizes: coefficient loops
    JJt_.diagonal().array() += g_.damping * g_.damping;
    A = &JJt_;
  }
  small_m_ = small_inverse(*A, inv_m_);
  if (!small_m_) lu_m_.compute(*A);
}

void SlidingPD::solve_m(const CRef& x, Vec& out) {
  if (small_m_)
    small_mul(inv_m_, x.data(), out);
  else
    out = lu_m_.solve(x);
}

void SlidingPD::inverse_jacobian(const CRef& x, Vec& out) {
  if (!redundant_ && g_.damping == 0.0) {
    solve_m(x, out);
    return;
  }
  solve_m(x, tmp_m2_);
  out.noalias() = Jh_.transpose().lazyProduct(tmp_m2_);
}

void SlidingPD::null_space_project(const CRef& x, Vec& out) {
  tmp_m_.noalias() = Jh_.lazyProduct(x);
  solve_m(tmp_m_, tmp_m2_);
  out = x;
  out.noalias() -= Jh_.transpose().lazyProduct(tmp_m2_);
}

// Eq. 15 in the chosen reading; leaves J-hat in Jh_, J-hat_phi in Jphi_, S_qf in S_qf_.
void SlidingPD::nominal_reference(double t, const CRef& z, const Measurement& y, Vec& qdot_r) {
  const Desired& d = reference_->sample_cached(t, desired_);
  decays(t);
  // v_p = Xdot_d - alpha dX + S_dp - gamma_p int sw(S_qp) (the integral clipped to its limit, if any);
  // coefficient loops over the m <= 3 position rows, in Eigen's order.
  const double* I_p = z.data();
  if (g_.integral_limit > 0) {
    I_p_ = z.head(m_).cwiseMax(-g_.integral_limit).cwiseMin(g_.integral_limit);
    I_p = I_p_.data();
  }
  v_p_.resize(m_);
  for (int i = 0; i < m_; ++i) {
    dX_[i] = y.X[i] - d.X[i];
    v_p_[i] = ((d.Xd[i] - g_.alpha * dX_[i]) + S_p0_[i] * decay_p_) - g_.gamma_p * I_p[i];
  }
  copy_few(y.X.data(), y.X.size(), X_.data());  // the surface takes a Vec: a copy into the workspace
  if (g_.tangent_projection) {
    surface_->tangent_projector(X_, QX_);
    small_mul(QX_, v_p_.data(), tmp_m_);
    copy_few(tmp_m_.data(), tmp_m_.size(), v_p_.data());
  }
  S_qf_.resize(r_);
  S_vf_.resize(r_);
  for (int i = 0; i < r_; ++i) {
    S_qf_[i] = z[m_ + i] - dF0_[i] * decay_f_;
    S_vf_[i] = S_qf_[i] + g_.gamma_F * z[m_ + r_ + i];
  }
  surface_->normal(X_, N_);
  if (k_ == 0) {
    estimate_jacobian(y.q, Jh_);
    Jphi_.resize(r_, n_);  // N J-hat: inner size m <= 3, a coefficient loop
    for (int k = 0; k < n_; ++k)
      for (int i = 0; i < r_; ++i) {
        double s = N_(i, 0) * Jh_(0, k);
        for (int j = 1; j < m_; ++j) s += N_(i, j) * Jh_(j, k);
        Jphi_(i, k) = s;
      }
  } else {
    // Stacked task: J-hat = [J-hat_p; T J-hat_w]. The position rows as without orientation (the
    // callback or (I + Delta) apply to them); the angular rows are the estimate's.
    data_->jacobian_with_angular(y.q, Jraw_, Jw_);
    position_rows(y.q, Jraw_, Jh_);
    orientation_error(t, y, e_o_, T_, omega_d_);
    Jh_.bottomRows(k_).noalias() = T_.lazyProduct(Jw_);
    // v_o = T omega_d - alpha_o e_o + S_do - gamma_o int sw(S_qo)
    const OrientationGains& o = g_.orientation;
    v_o_.noalias() = T_.lazyProduct(omega_d_);
    v_o_ += -o.alpha_o * e_o_ + S_o0_ * std::exp(-o.kappa_o * (t - t0_)) - o.gamma_o * z.tail(k_);
    // J-hat_phi = [J_phiX, 0] J-hat: the constraint acts on the position rows only.
    Jphi_.noalias() = N_.lazyProduct(Jh_.topRows(m_));
    tmp_m_.resize(M_);
    tmp_m_.head(m_) = v_p_;
    tmp_m_.tail(k_) = v_o_;
    v_p_ = tmp_m_;
  }
  factorise();
  if (g_.reading == Reading::Task) {
    rhs_ = v_p_;
    rhs_.head(m_).noalias() += g_.beta * N_.transpose().lazyProduct(S_vf_);
    inverse_jacobian(rhs_, qdot_r);
  } else {
    // Q u = u - J_phi^T (J_phi J_phi^T)^-1 J_phi u with u = J-hat^-1 v_p (eq. 6), + beta J_phi^T S_vf
    inverse_jacobian(v_p_, u_);
    small_mul(Jphi_, u_.data(), tmp_r_);
    if (r_ == 1) {  // one constraint: (J_phi J_phi^T)^-1 is a division
      tmp_r2_.resize(1);
      double nn;
      if (n_ <= 3) {  // the squared norm's sum in Eigen's order at these sizes
        nn = Jphi_(0, 0) * Jphi_(0, 0);
        for (int k = 1; k < n_; ++k) nn += Jphi_(0, k) * Jphi_(0, k);
      } else {
        nn = Jphi_.row(0).squaredNorm();
      }
      tmp_r2_[0] = tmp_r_[0] / nn;
    } else {
      JJr_.noalias() = Jphi_.lazyProduct(Jphi_.transpose());
      lu_r_.compute(JJr_);
      tmp_r2_ = lu_r_.solve(tmp_r_);
    }
    // qdot_r = u - J_phi^T tmp_r2 + beta J_phi^T S_vf: inner size r <= 3, coefficient loops.
    qdot_r.resize(n_);
    for (int k = 0; k < n_; ++k) {
      double a = Jphi_(0, k) * tmp_r2_[0], b = Jphi_(0, k) * S_vf_[0];
      for (int i = 1; i < r_; ++i) {
        a += Jphi_(i, k) * tmp_r2_[i];
        b += Jphi_(i, k) * S_vf_[i];
      }
      qdot_r[k] = (u_[k] - a) + g_.beta * b;
    }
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
  decay_valid_ = false;
  if (g_.posture.size() == 0) posture_ = y0.q;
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
  tmp_n_.resize(n_);
  for (int i = 0; i < n_; ++i) tmp_n_[i] = qdot_r_[i] - y.v[i];
  small_mul(g_.Kd, tmp_n_.data(), tau);
  for (int k = 0; k < n_; ++k) {  // + J-hat_phi^T f: inner size r <= 3
    double s = Jphi_(0, k) * f_[0];
    for (int i = 1; i < r_; ++i) s += Jphi_(i, k) * f_[i];
    tau[k] += s;
  }
  if (redundant_) {
    null_space_project(y.v, tmp_n2_);
    tau.noalias() -= g_.null_damping * tmp_n2_;
  }
}

// zdot = (sw(S_qp), lambda - lambda_d, sw(S_qf)).
void SlidingPD::state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) {
  position_surface(t, y, S_p_, S_qp_);
  const Desired& d = reference_->sample_cached(t, desired_);
  S_qf2_.resize(r_);
  for (int i = 0; i < r_; ++i) S_qf2_[i] = z[m_ + i] - dF0_[i] * decay_f_;
  zdot.resize(n_states());
  switch_fn(S_qp_, g_.eps_p, zdot.head(m_));
  for (int i = 0; i < r_; ++i) zdot[m_ + i] = y.force[i] - d.force[i];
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



bool SlidingPD::set_scalar_gain(const std::string& name, double value) {
  static const std::pair<const char*, double SlidingPDGains::*> scalars[] = {
      {"alpha", &SlidingPDGains::alpha},       {"eta", &SlidingPDGains::eta},
      {"gamma_p", &SlidingPDGains::gamma_p},   {"gamma_F", &SlidingPDGains::gamma_F},
      {"beta", &SlidingPDGains::beta},         {"kappa_p", &SlidingPDGains::kappa_p},
      {"kappa_f", &SlidingPDGains::kappa_f},   {"mu", &SlidingPDGains::mu},
      {"eps_p", &SlidingPDGains::eps_p},       {"eps_f", &SlidingPDGains::eps_f},
      {"damping", &SlidingPDGains::damping},   {"null_damping", &SlidingPDGains::null_damping},
      {"posture_gain", &SlidingPDGains::posture_gain}};
  static const std::pair<const char*, double OrientationGains::*> orientation[] = {
      {"alpha_o", &OrientationGains::alpha_o}, {"gamma_o", &OrientationGains::gamma_o},
      {"kappa_o", &OrientationGains::kappa_o}, {"eps_o", &OrientationGains::eps_o}};
  for (const auto& [key, member] : scalars)
    if (name == key) {
      g_.*member = value;
      decay_valid_ = false;  // kappa_p, kappa_f
      return true;
    }
  for (const auto& [key, member] : orientation)
    if (name == key) {
      g_.orientation.*member = value;
      return true;
    }
  return false;
}

}  // namespace sf
