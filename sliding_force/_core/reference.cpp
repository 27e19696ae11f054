// Paths and forces (sliding_force/task/paths.py and reference.py, line by line).
#include "reference.hpp"

#include <cmath>
#include <stdexcept>

namespace sf {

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
  const Eigen::Index n = c_.size();  // radial c e1 + s e2 and tangent -s e1 + c e2, entry by entry (no temporaries)
  X.resize(n);
  Xd.resize(n);
  Xdd.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double radial = c * e1_[i] + s * e2_[i], tangent = -s * e1_[i] + c * e2_[i];
    X[i] = c_[i] + r_ * radial;
    Xd[i] = (r_ * thd) * tangent;
    Xdd[i] = (r_ * thdd) * tangent - (r_ * thd * thd) * radial;
  }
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

}  // namespace sf
