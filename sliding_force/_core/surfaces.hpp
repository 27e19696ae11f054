// Surfaces phi(X) = 0: unit normals N = J_phiX (r x m), signed distance, joint-space
// constraint terms, tangent projector; the closed-form plane, sphere and cylinder.
#pragma once

#include "types.hpp"

namespace sf {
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
  // The plane n . X = offset (n unit): what the plant's one-pass terms read (ArmData::plane_state_terms).
  const Vec& unit_normal() const { return n_; }
  double offset() const { return offset_; }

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

}  // namespace sf
