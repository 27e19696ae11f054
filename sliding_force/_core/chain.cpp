// The engine's own pass over an arm of one-degree-of-freedom joints (chain.hpp).
#include "chain.hpp"

#include <cmath>

namespace sf {

ChainPass::ChainPass(const Chain& chain) : c_(chain), b_(chain.joints.size()) {
  b_[0].R.setIdentity();
  b_[0].p.setZero();
}

namespace {
// R <- M Rot(e_k, angle) for (c, s) = (cos, sin) of the angle: two columns of M combined, the
// third kept (the columns i, j = k + 1, k + 2 mod 3).
inline void rotate_about_unit(const Mat3& M, int k, double c, double s, Mat3& R) {
  const int i = (k + 1) % 3, j = (k + 2) % 3;
  R.col(k) = M.col(k);
  R.col(i) = c * M.col(i) + s * M.col(j);
  R.col(j) = c * M.col(j) - s * M.col(i);
}

// Rotation by the angle of (c, s) = (cos, sin) about the unit axis a (Rodrigues' formula).
inline Mat3 axis_rotation(const Vec3& a, double c, double s) {
  const double t = 1.0 - c;
  Mat3 R;
  R << t * a.x() * a.x() + c, t * a.x() * a.y() - s * a.z(), t * a.x() * a.z() + s * a.y(),
      t * a.x() * a.y() + s * a.z(), t * a.y() * a.y() + c, t * a.y() * a.z() - s * a.x(),
      t * a.x() * a.z() - s * a.y(), t * a.y() * a.z() + s * a.x(), t * a.z() * a.z() + c;
  return R;
}
}  // namespace

void ChainPass::kinematics(const CRef& q) {
  const auto nj = c_.joints.size();
  for (std::size_t i = 1; i < nj; ++i) {
    const ChainJoint& J = c_.joints[i];
    const Body& P = b_[J.parent];
    Body& B = b_[i];
    // M: the joint's frame at q = 0 in the world; p: its origin.
    Mat3 M;
    if (J.parent == 0) {
      M = J.R0;
      B.p = J.p0;
    } else {
      if (J.rotated)
        M.noalias() = P.R * J.R0;
      else
        M = P.R;
      B.p = P.p;
      B.p.noalias() += P.R * J.p0;
    }
    Vec3 w;  // the joint's axis in the world (Rot(a) a = a)
    if (J.kind == ChainJoint::Kind::Prismatic) {
      B.R = M;
      w.noalias() = M * J.axis;
      B.p += q[J.iq] * w;
      B.sl = w;
      B.sa.setZero();
      continue;
    }
    double c, s;
    if (J.kind == ChainJoint::Kind::Revolute) {
      c = std::cos(q[J.iq]);
      s = std::sin(q[J.iq]);
    } else {
      c = q[J.iq];
      s = q[J.iq + 1];
    }
    if (J.axis_k >= 0) {
      rotate_about_unit(M, J.axis_k, c, s, B.R);
      w = M.col(J.axis_k);
    } else {
      B.R.noalias() = M * axis_rotation(J.axis, c, s);
      w.noalias() = M * J.axis;
    }
    B.sl = B.p.cross(w);  // the twist of a unit rotation about w through p, at the world origin
    B.sa = w;
  }
}

void ChainPass::dynamics(const CRef& v, Mat& H, Vec& nle) {
  const auto nj = c_.joints.size();
  Body& W = b_[0];
  W.vl.setZero();
  W.va.setZero();
  W.al = -c_.gravity_linear;
  W.aa = -c_.gravity_angular;
  for (std::size_t i = 1; i < nj; ++i) {
    const ChainJoint& J = c_.joints[i];
    const Body& P = b_[J.parent];
    Body& B = b_[i];
    const double qd = v[J.iv];
    const Vec3 ul = B.sl * qd, ua = B.sa * qd;  // s_i qd_i
    B.vl = P.vl + ul;
    B.va = P.va + ua;
    B.al = P.al + B.va.cross(ul) + B.vl.cross(ua);  // a_p + v_i x (s_i qd_i)
    B.aa = P.aa + B.va.cross(ua);
    // The body's inertia about the world origin: c = R com + p, I_O = R I_c R^T + m (|c|^2 1 - c c^T).
    const Vec3 c = B.R * J.com + B.p;
    B.m = J.mass;
    B.h = J.mass * c;
    B.I.noalias() = B.R * J.Ic * B.R.transpose();
    const double cc = c.squaredNorm();
    B.I.noalias() -= B.h * c.transpose();
    B.I.diagonal().array() += J.mass * cc;
    // f = I a + v x* (I v), with I (u_l, u_a) = (m u_l - h x u_a, I_O u_a + h x u_l)
    // and (v_l, v_a) x* (f_l, f_a) = (v_a x f_l, v_a x f_a + v_l x f_l).
    const Vec3 gl = B.m * B.vl - B.h.cross(B.va);
    const Vec3 ga = B.I * B.va + B.h.cross(B.vl);
    B.fl = B.m * B.al - B.h.cross(B.aa) + B.va.cross(gl);
    B.fa = B.I * B.aa + B.h.cross(B.al) + B.va.cross(ga) + B.vl.cross(gl);
  }
  for (std::size_t i = nj - 1; i > 0; --i) {
    const ChainJoint& J = c_.joints[i];
    Body& B = b_[i];
    const int k = J.iv;
    nle[k] = B.sl.dot(B.fl) + B.sa.dot(B.fa);
    // F = (composite I_i) s_i; H_ji = s_j . F for j = i and its ancestors.
    const Vec3 Fl = B.m * B.sl - B.h.cross(B.sa);
    const Vec3 Fa = B.I * B.sa + B.h.cross(B.sl);
    for (int j = static_cast<int>(i); j > 0; j = c_.joints[j].parent) {
      const Body& A = b_[j];
      const int kj = c_.joints[j].iv;
      const double h = A.sl.dot(Fl) + A.sa.dot(Fa);
      H(kj, k) = h;
      H(k, kj) = h;
    }
    if (J.parent > 0) {
      Body& P = b_[J.parent];
      P.fl += B.fl;
      P.fa += B.fa;
      P.m += B.m;
      P.h += B.h;
      P.I += B.I;
    }
  }
}

void ChainPass::frame(Mat3& R, Vec3& o, Mat6X& J6) const {
  const Body& F = b_[c_.frame_joint];
  R.noalias() = F.R * c_.frame_R;
  o = F.p;
  o.noalias() += F.R * c_.frame_p;
  for (const int i : c_.path) {
    const Body& B = b_[i];
    const int k = c_.joints[i].iv;
    J6.col(k).head<3>() = B.sl + B.sa.cross(o);
    J6.col(k).tail<3>() = B.sa;
  }
}

void ChainPass::frame_acceleration(const Vec3& o, Vec3& linear, Vec3& angular) const {
  // At the frame's origin o: v_o = v + w x o and a_o = a + alpha x o + w x v_o (a, alpha: the
  // joint's acceleration without gravity's shift; v, w: its velocity, both at the world origin).
  const Body& F = b_[c_.frame_joint];
  const Vec3 al = F.al + c_.gravity_linear, aa = F.aa + c_.gravity_angular;
  const Vec3 v_o = F.vl + F.va.cross(o);
  linear = al + aa.cross(o) + F.va.cross(v_o);
  angular = aa;
}

}  // namespace sf
