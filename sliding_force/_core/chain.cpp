// The engine's own pass over an arm of one-degree-of-freedom joints (chain.hpp).
#include "chain.hpp"

#include <Eigen/Geometry>

#include <cmath>

namespace sf {

ChainPass::ChainPass(const Chain& chain) : c_(chain), pl_(chain.planar.on ? chain.joints.size() : 0), b_(chain.joints.size()) {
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
  if (c_.planar.on) {
    planar_kinematics(q);
    return;
  }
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

void ChainPass::dynamics_3d(const CRef& v, Mat& H, Vec& nle) {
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

void ChainPass::frame_rotation(Mat3& R) const {
  if (c_.planar.on) {
    planar_frame_rotation(R);
    return;
  }
  R.noalias() = b_[c_.frame_joint].R * c_.frame_R;
}

void ChainPass::frame(Vec3& o, Mat6X& J6) const {
  if (c_.planar.on) {
    planar_frame(o, J6);
    return;
  }
  const Body& F = b_[c_.frame_joint];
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
  if (c_.planar.on) {
    planar_frame_acceleration(o, linear);
    angular.setZero();
    return;
  }
  const Body& F = b_[c_.frame_joint];
  const Vec3 al = F.al + c_.gravity_linear, aa = F.aa + c_.gravity_angular;
  const Vec3 v_o = F.vl + F.va.cross(o);
  linear = al + aa.cross(o) + F.va.cross(v_o);
  angular = aa;
}

}  // namespace sf

// GCC's straight-line (SLP) vectoriser packs the planar pass's scalar recursions into 2-wide SSE2
// operations whose shuffles cost more than they save (the forward recursion: 339 -> 243 instructions per
// call on the paper's arm without it). The 3-D pass above keeps it (its 3-vector algebra runs faster with
// it). The results are the same: it reorders nothing.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC push_options
#pragma GCC optimize("no-tree-slp-vectorize")
#endif
namespace sf {

// ---------------------------------------------------------------------------------------
// Planar chains (PlanarChain). In the plane, with a x b = a_x b_y - a_y b_x and Rot(phi) the planar
// rotation, for joint i of parent p (o_0 = 0, phi_0 = 0, phi-dot_0 = 0, a_0 = -g):
//   phi_i = phi_p + sigma_i q_i,  o_i = o_p + Rot(phi_p) d_i,  c_i = o_i + Rot(phi_i) r_i,
//   phi-dot_i = phi-dot_p + sigma_i qd_i,
//   a_i = a_p - phi-dot_p^2 (o_i - o_p)      (the angular accelerations vanish at qdd = 0),
//   F_i = m_i (a_i - phi-dot_i^2 (c_i - o_i)), its moment about o_i (c_i - o_i) x F_i,
// and, from the leaves, f_p += f_i, n_p += n_i + (o_i - o_p) x f_i, nle_i = sigma_i n_i (the body's
// own I phi-ddot vanishes and its gyroscopic moment omega x I omega is normal to n). H from composite
// inertias about the world origin (mass M, first moment h, inertia J = sum of I_nn + m |c|^2):
// the moment about o_j of the subtree of i turning at unit rate about o_i,
//   H_ji = sigma_i sigma_j (J_i - h_i . (o_i + o_j) + M_i o_i . o_j)   (j = i and its ancestors).
namespace {
inline double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }
}  // namespace

// Joint i's origin, its body's angle (cos, sin) and centre of mass, from its parent's.
[[gnu::always_inline]] inline void ChainPass::planar_place(std::size_t i, const CRef& q) {
  const auto& J = c_.planar.joints[i];
  const Planar& P = pl_[J.parent];
  Planar& B = pl_[i];
  double cq, sq;
  if (J.unbounded) {
    cq = q[J.iq];
    sq = q[J.iq + 1];
  } else {
    cq = std::cos(q[J.iq]);
    sq = std::sin(q[J.iq]);
  }
  sq *= J.sigma;
  B.ox = P.ox + P.c * J.dx - P.s * J.dy;
  B.oy = P.oy + P.s * J.dx + P.c * J.dy;
  B.c = P.c * cq - P.s * sq;
  B.s = P.s * cq + P.c * sq;
  B.cx = B.ox + B.c * J.rx - B.s * J.ry;
  B.cy = B.oy + B.s * J.rx + B.c * J.ry;
}

void ChainPass::planar_kinematics(const CRef& q) {
  const auto nj = c_.planar.joints.size();
  for (std::size_t i = 1; i < nj; ++i) planar_place(i, q);
}

// The placements and the forward recursion of the planar pass in one loop.
template <std::size_t NJ>
void ChainPass::planar_forward_n(const CRef& q, const CRef& v) {
  const auto& pc = c_.planar;
  const std::size_t nj = NJ > 0 ? NJ : pc.joints.size();  // NJ = 0: read at run time
  pl_[0].w = 0.0;
  pl_[0].ax = -pc.gx;
  pl_[0].ay = -pc.gy;
  for (std::size_t i = 1; i < nj; ++i) {
    planar_place(i, q);
    const auto& J = pc.joints[i];
    const Planar& P = pl_[J.parent];
    Planar& B = pl_[i];
    B.w = P.w + J.sigma * v[J.iv];
    const double w2p = P.w * P.w, w2 = B.w * B.w;
    B.ax = P.ax - w2p * (B.ox - P.ox);
    B.ay = P.ay - w2p * (B.oy - P.oy);
    const double rx = B.cx - B.ox, ry = B.cy - B.oy;
    B.fx = J.mass * (B.ax - w2 * rx);
    B.fy = J.mass * (B.ay - w2 * ry);
    B.n = cross2(rx, ry, B.fx, B.fy);
    B.M = J.mass;
    B.hx = J.mass * B.cx;
    B.hy = J.mass * B.cy;
    B.J = J.inertia + J.mass * (B.cx * B.cx + B.cy * B.cy);
  }
}

template <std::size_t NJ>
void ChainPass::planar_backward_n(Mat& H, Vec& nle) {
  const auto& pc = c_.planar;
  const std::size_t nj = NJ > 0 ? NJ : pc.joints.size();  // NJ = 0: read at run time
  for (std::size_t i = nj - 1; i > 0; --i) {
    const auto& J = pc.joints[i];
    Planar& B = pl_[i];
    const int k = J.iv;
    nle[k] = J.sigma * B.n;
    const double base = B.J - B.hx * B.ox - B.hy * B.oy;  // J_i - h_i . o_i
    const double lx = B.M * B.ox - B.hx, ly = B.M * B.oy - B.hy;  // M_i o_i - h_i
    for (int j = static_cast<int>(i); j > 0; j = pc.joints[j].parent) {
      const Planar& A = pl_[j];
      const double h = J.sigma * pc.joints[j].sigma * (base + lx * A.ox + ly * A.oy);
      H(pc.joints[j].iv, k) = h;
      H(k, pc.joints[j].iv) = h;
    }
    if (J.parent > 0) {
      Planar& P = pl_[J.parent];
      P.n += B.n + cross2(B.ox - P.ox, B.oy - P.oy, B.fx, B.fy);
      P.fx += B.fx;
      P.fy += B.fy;
      P.M += B.M;
      P.hx += B.hx;
      P.hy += B.hy;
      P.J += B.J;
    }
  }
}

// Both planar recursions with the number of bodies a compile-time constant (the loops unrolled).
template <std::size_t NJ>
void ChainPass::planar_terms_n(const CRef& q, const CRef& v, Mat& H, Vec& nle) {
  planar_forward_n<NJ>(q, v);
  planar_backward_n<NJ>(H, nle);
}

void ChainPass::terms(const CRef& q, const CRef& v, Mat& H, Vec& nle) {
  if (!c_.planar.on) {
    kinematics(q);
    dynamics_3d(v, H, nle);
    return;
  }
  // Planar: instantiated for chains of 1 to 7 joints (2 to 8 bodies, the world's included); above that,
  // the same code with the count read at run time.
  switch (c_.planar.joints.size()) {
    case 2: return planar_terms_n<2>(q, v, H, nle);
    case 3: return planar_terms_n<3>(q, v, H, nle);
    case 4: return planar_terms_n<4>(q, v, H, nle);
    case 5: return planar_terms_n<5>(q, v, H, nle);
    case 6: return planar_terms_n<6>(q, v, H, nle);
    case 7: return planar_terms_n<7>(q, v, H, nle);
    case 8: return planar_terms_n<8>(q, v, H, nle);
    default: return planar_terms_n<0>(q, v, H, nle);
  }
}

void ChainPass::planar_frame_rotation(Mat3& R) const {
  const auto& pc = c_.planar;
  const Planar& F = pl_[c_.frame_joint];
  // B Rot_z(phi) G: G's first two rows turned, the third kept, then into the world's axes.
  const Mat3& G = pc.G;
  Mat3 RG;
  for (int j = 0; j < 3; ++j) {
    RG(0, j) = F.c * G(0, j) - F.s * G(1, j);
    RG(1, j) = F.s * G(0, j) + F.c * G(1, j);
    RG(2, j) = G(2, j);
  }
  if (pc.axis_k >= 0) {  // B permutes the world's axes
    R.row(pc.b0) = RG.row(0);
    R.row(pc.b1) = RG.row(1);
    R.row(pc.axis_k) = pc.n_sign * RG.row(2);
  } else {
    R.noalias() = pc.B * RG;
  }
}

void ChainPass::planar_frame(Vec3& o, Mat6X& J6) const {
  const auto& pc = c_.planar;
  const Planar& F = pl_[c_.frame_joint];
  const double ox = F.ox + F.c * pc.fx - F.s * pc.fy, oy = F.oy + F.s * pc.fx + F.c * pc.fy;
  double* col0 = J6.data();
  if (pc.axis_k >= 0) {  // B permutes the world's axes
    const int k = pc.axis_k, b0 = pc.b0, b1 = pc.b1;
    o[b0] = ox;
    o[b1] = oy;
    o[k] = pc.n_sign * pc.fz;
    for (const int i : c_.path) {
      const auto& J = pc.joints[i];
      const Planar& B = pl_[i];
      double* col = col0 + 6 * J.iv;  // sigma n x (o_f - o_i), sigma n
      col[b0] = -J.sigma * (oy - B.oy);
      col[b1] = J.sigma * (ox - B.ox);
      col[k] = col[3 + b0] = col[3 + b1] = 0.0;
      col[3 + k] = J.sigma * pc.n_sign;
    }
    return;
  }
  o = pc.B.col(0) * ox + pc.B.col(1) * oy + pc.B.col(2) * pc.fz;
  for (const int i : c_.path) {
    const auto& J = pc.joints[i];
    const Planar& B = pl_[i];
    const double sx = -J.sigma * (oy - B.oy), sy = J.sigma * (ox - B.ox);
    double* col = col0 + 6 * J.iv;
    for (int r = 0; r < 3; ++r) {
      col[r] = pc.B(r, 0) * sx + pc.B(r, 1) * sy;
      col[3 + r] = J.sigma * pc.B(r, 2);
    }
  }
}

void ChainPass::planar_frame_acceleration(const Vec3& o, Vec3& linear) const {
  const auto& pc = c_.planar;
  const Planar& F = pl_[c_.frame_joint];
  const int k = pc.axis_k, b0 = pc.b0, b1 = pc.b1;
  const double ox = k >= 0 ? o[b0] : pc.B.col(0).dot(o), oy = k >= 0 ? o[b1] : pc.B.col(1).dot(o);
  const double w2 = F.w * F.w;
  const double ax = F.ax + pc.gx - w2 * (ox - F.ox), ay = F.ay + pc.gy - w2 * (oy - F.oy);
  if (k >= 0) {
    linear[b0] = ax;
    linear[b1] = ay;
    linear[k] = 0.0;
  } else {
    linear = pc.B.col(0) * ax + pc.B.col(1) * ay;
  }
}

// planar_frame and planar_frame_acceleration for a basis that permutes the world's axes, the task rows
// picked as they are computed: world axis r is b0 (the plane's x), b1 (its y) or k (the normal). NJ bodies
// (0: read at run time), M task rows (0: read at run time); fixed sizes unroll every loop. Dyn: after both
// recursions, with X and Jdq (task_terms); else after the placements alone, J only (task_jacobian).
template <std::size_t NJ, int M, bool Dyn>
void ChainPass::planar_task_n(const CRef& q, const CRef& v, const std::vector<int>& rows, Mat& H, Vec& nle, Vec& X,
                              Mat& J, Vec& Jdq) {
  const auto& pc = c_.planar;
  const std::size_t nj = NJ > 0 ? NJ : pc.joints.size();
  if constexpr (Dyn) {
    planar_forward_n<NJ>(q, v);
    planar_backward_n<NJ>(H, nle);
  } else {
    for (std::size_t i = 1; i < nj; ++i) planar_place(i, q);
  }
  const int m = M > 0 ? M : static_cast<int>(rows.size());  // J: m x n, column-major
  const int* rw = rows.data();
  const Planar& F = pl_[c_.frame_joint];
  const double ox = F.ox + F.c * pc.fx - F.s * pc.fy, oy = F.oy + F.s * pc.fx + F.c * pc.fy;
  const int b0 = pc.b0, b1 = pc.b1;
  if constexpr (Dyn) {
    const double w2 = F.w * F.w;
    const double ax = F.ax + pc.gx - w2 * (ox - F.ox), ay = F.ay + pc.gy - w2 * (oy - F.oy);
    double o[3], lin[3];  // world axes
    o[b0] = ox;
    o[b1] = oy;
    o[pc.axis_k] = pc.n_sign * pc.fz;
    lin[b0] = ax;
    lin[b1] = ay;
    lin[pc.axis_k] = 0.0;
    for (int i = 0; i < m; ++i) {
      X[i] = o[rw[i]];
      Jdq[i] = lin[rw[i]];
    }
  }
  double* Jd = J.data();
  double col[3];
  col[pc.axis_k] = 0.0;
  const auto column = [&](std::size_t i) {  // sigma n x (o_f - o_i)
    const auto& Ji = pc.joints[i];
    const Planar& B = pl_[i];
    col[b0] = -Ji.sigma * (oy - B.oy);
    col[b1] = Ji.sigma * (ox - B.ox);
    double* Jc = Jd + m * Ji.iv;
    for (int r = 0; r < m; ++r) Jc[r] = col[rw[r]];
  };
  if (c_.path.size() + 1 == nj && c_.frame_joint + 1 == static_cast<int>(nj)) {
    for (std::size_t i = 1; i < nj; ++i) column(i);  // a serial chain to the last body: every joint
  } else {
    J.setZero();  // the columns off the frame's path
    for (const int i : c_.path) column(static_cast<std::size_t>(i));
  }
}

// One dispatch over the chain's size and the task's rows (instantiated for 1 to 7 joints and 1 to 3 rows, as
// terms(); any other size through the same template read at run time).
template <bool Dyn>
[[gnu::always_inline]] inline void ChainPass::planar_task(const CRef& q, const CRef& v, const std::vector<int>& rows, Mat& H, Vec& nle, Vec& X,
                            Mat& J, Vec& Jdq) {
#define SF_PLANAR_TASK(NJ)                                                            \
  switch (rows.size()) {                                                              \
    case 1: return planar_task_n<NJ, 1, Dyn>(q, v, rows, H, nle, X, J, Jdq);           \
    case 2: return planar_task_n<NJ, 2, Dyn>(q, v, rows, H, nle, X, J, Jdq);           \
    case 3: return planar_task_n<NJ, 3, Dyn>(q, v, rows, H, nle, X, J, Jdq);           \
    default: return planar_task_n<NJ, 0, Dyn>(q, v, rows, H, nle, X, J, Jdq);          \
  }
  switch (c_.planar.joints.size()) {
    case 2: SF_PLANAR_TASK(2)
    case 3: SF_PLANAR_TASK(3)
    case 4: SF_PLANAR_TASK(4)
    case 5: SF_PLANAR_TASK(5)
    case 6: SF_PLANAR_TASK(6)
    case 7: SF_PLANAR_TASK(7)
    case 8: SF_PLANAR_TASK(8)
    default: SF_PLANAR_TASK(0)
  }
#undef SF_PLANAR_TASK
}

void ChainPass::task_terms(const CRef& q, const CRef& v, const std::vector<int>& rows, Mat& H, Vec& nle, Vec& X,
                           Mat& J, Vec& Jdq) {
  planar_task<true>(q, v, rows, H, nle, X, J, Jdq);
}

void ChainPass::task_jacobian(const CRef& q, const std::vector<int>& rows, Mat& J) {
  static Mat no_H;  // not written (Dyn = false)
  static Vec no_vec;
  planar_task<false>(q, q, rows, no_H, no_vec, no_vec, J, no_vec);
}

void ChainPass::planar_angular_rows(Mat6X& J6) const {
  const auto& pc = c_.planar;
  for (const int i : c_.path) {
    const auto& J = pc.joints[i];
    for (int r = 0; r < 3; ++r)
      J6(3 + r, J.iv) = pc.axis_k >= 0 ? (r == pc.axis_k ? J.sigma * pc.n_sign : 0.0) : J.sigma * pc.B(r, 2);
  }
}

}  // namespace sf
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif

namespace sf {

void plan_planar(Chain& chain) {
  PlanarChain& pc = chain.planar;
  pc = PlanarChain{};
  const auto nj = chain.joints.size();
  if (nj < 2 || chain.gravity_angular != Vec3::Zero()) return;
  for (std::size_t i = 1; i < nj; ++i)
    if (chain.joints[i].kind == ChainJoint::Kind::Prismatic) return;
  // The chain at q = 0 (unbounded joints at (cos, sin) = (1, 0)) through the 3-D pass.
  Vec q0 = Vec::Zero(static_cast<Eigen::Index>(nj) * 2);
  for (std::size_t i = 1; i < nj; ++i)
    if (chain.joints[i].kind == ChainJoint::Kind::RevoluteUnbounded) q0[chain.joints[i].iq] = 1.0;
  ChainPass pass(chain);
  pass.kinematics(q0);
  const Vec3 n = pass.b_[1].sa;
  pc.joints.assign(nj, PlanarChain::Joint{});
  for (std::size_t i = 1; i < nj; ++i) {
    const Vec3& w = pass.b_[i].sa;
    const double sigma = w.dot(n) > 0 ? 1.0 : -1.0;
    if ((w - sigma * n).cwiseAbs().maxCoeff() > 1e-14) return;
    pc.joints[i].sigma = sigma;
  }
  // The basis: a permutation of the world's axes when n is one of them or its opposite (right-handed:
  // e_b0 x e_b1 = n), else completed.
  int k = -1;
  for (int a = 0; a < 3; ++a)
    if (n == Vec3::Unit(a) || n == -Vec3::Unit(a)) {
      k = a;
      pc.n_sign = n[a];
      pc.b0 = n[a] > 0 ? (a + 1) % 3 : (a + 2) % 3;
      pc.b1 = n[a] > 0 ? (a + 2) % 3 : (a + 1) % 3;
    }
  if (k >= 0) {
    pc.B.col(0) = Vec3::Unit(pc.b0);
    pc.B.col(1) = Vec3::Unit(pc.b1);
  } else {
    Vec3 e1 = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    e1 = (e1 - e1.dot(n) * n).normalized();
    pc.B.col(0) = e1;
    pc.B.col(1) = n.cross(e1);
  }
  pc.B.col(2) = n;
  pc.axis_k = k;
  const Mat3 Bt = pc.B.transpose();
  const Vec3 g = Bt * chain.gravity_linear;
  pc.gx = g.x();
  pc.gy = g.y();
  for (std::size_t i = 1; i < nj; ++i) {
    const ChainJoint& J = chain.joints[i];
    auto& P = pc.joints[i];
    const auto& b = pass.b_[i];
    P.parent = J.parent;
    P.iq = J.iq;
    P.iv = J.iv;
    P.unbounded = J.kind == ChainJoint::Kind::RevoluteUnbounded;
    const Vec3 d = Bt * (b.p - pass.b_[J.parent].p);
    P.dx = d.x();
    P.dy = d.y();
    const Vec3 r = Bt * (b.R * J.com);
    P.rx = r.x();
    P.ry = r.y();
    P.mass = J.mass;
    P.inertia = n.dot(b.R * J.Ic * b.R.transpose() * n);
  }
  const auto& F = pass.b_[chain.frame_joint];
  const Vec3 f = Bt * (F.R * chain.frame_p);
  const Vec3 of = Bt * (F.p + F.R * chain.frame_p);
  pc.fx = f.x();
  pc.fy = f.y();
  pc.fz = of.z();
  pc.G = Bt * F.R * chain.frame_R;
  pc.on = true;
}

}  // namespace sf
