// Surfaces: the plane, the sphere and the cylinder (sliding_force/task/surfaces.py, line by line).
#include "surfaces.hpp"

#include <algorithm>
#include <stdexcept>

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

namespace {
// out = M for a small constant matrix (a copy without Eigen's dynamic-size assignment call).
inline void copy_small(const Mat& M, Mat& out) {
  if (out.rows() != M.rows() || out.cols() != M.cols()) out.resize(M.rows(), M.cols());
  copy_few(M.data(), M.size(), out.data());
}
}  // namespace

void Plane::normal(const Vec&, Mat& N) const { copy_small(N_, N); }

void Plane::distance(const Vec& X, Vec& d) const {
  d.resize(1);
  d[0] = N_.row(0).dot(X) - offset_;
}

void Plane::constraint_terms(const Vec& X, const Vec&, const Mat& J, const Vec& Jdq, Vec& d, Mat& Jphi,
                             Vec& drift) const {
  // n . X - offset, J_phi = n^T J and n . Jdq in plain loops (Eigen's dynamic-size dot and GEMV
  // calls cost more than the arithmetic at these sizes)
  const Eigen::Index m = J.rows(), n = J.cols();
  double dx = 0.0, dj = 0.0;
  for (Eigen::Index k = 0; k < m; ++k) {
    dx += n_[k] * X[k];
    dj += n_[k] * Jdq[k];
  }
  d.resize(1);
  d[0] = dx - offset_;
  Jphi.resize(1, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    double s = 0.0;
    for (Eigen::Index k = 0; k < m; ++k) s += n_[k] * J(k, j);
    Jphi(0, j) = s;
  }
  drift.resize(1);
  drift[0] = dj;
}

void Plane::tangent_projector(const Vec&, Mat& Q) const { copy_small(Q_, Q); }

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
// (u, udot, uddot) of u = w/|w| along w(t) (sliding_force.task.surfaces._radial_motion).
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

}  // namespace sf
