// The engine's own pass over an arm of one-degree-of-freedom joints (revolute, unbounded revolute,
// prismatic; any axis), in plain 3-vectors and 3x3 matrices: the joints' placements and world-frame
// motion subspaces, H and C qd + g (RNEA and CRBA in the world frame), and the task frame's
// placement, Jacobian and classical acceleration. No Pinocchio types: plant.cpp fills the Chain from
// the Pinocchio model once (make_arm), and tests/test_core_dynamics.py checks every term against
// Pinocchio's algorithms (ArmData::check_dynamics) to 1e-12.
#pragma once

#include "types.hpp"

#include <vector>

namespace sf {

using Vec3 = Eigen::Vector3d;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// One joint of the chain and the body it carries, as the model states them (constant).
struct ChainJoint {
  enum class Kind { Revolute, RevoluteUnbounded, Prismatic };
  Kind kind = Kind::Revolute;
  int parent = 0;  // the parent joint's index (0: the world); a parent's index is below its child's
  int iq = 0, iv = 0;
  Vec3 axis = Vec3::UnitZ();  // unit, in the joint's frame
  int axis_k = -1;            // k when axis is exactly e_k (a URDF's usual joints), else -1
  bool rotated = true;        // false: the placement's rotation is exactly the identity
  Mat3 R0 = Mat3::Identity();  // the joint's placement in its parent's frame
  Vec3 p0 = Vec3::Zero();
  double mass = 0.0;  // the body: mass, centre of mass and rotational inertia about it, joint frame
  Vec3 com = Vec3::Zero();
  Mat3 Ic = Mat3::Zero();
};

// A planar chain: every joint revolute about parallel axes (w_i = sigma_i n, sigma_i = +-1, in the
// world at every q). Each body then moves in planes normal to n, its rotation R_i(q) = Rot_n(phi_i) R_i(0)
// with phi_i = phi_parent + sigma_i q_i, and the joint torques (along n) see of each body only its mass,
// its centre of mass in the plane and its inertia about n through it: H and C qd + g follow from 2-D
// recursions (chain.cpp, "Planar chains"). Coordinates in the basis B = [e1 e2 n].
struct PlanarChain {
  bool on = false;
  Mat3 B = Mat3::Identity();
  // n = +-e_k (k >= 0): B = [e_b0 e_b1 n] permutes the world's axes (b0, b1 = k + 1, k + 2 mod 3
  // for n = e_k, swapped for -e_k), the plane's coordinates are world coordinates
  // (X_b0, X_b1, n_sign X_k); k = -1 otherwise.
  int axis_k = -1, b0 = 0, b1 = 1;
  double n_sign = 1.0;
  double gx = 0.0, gy = 0.0;  // gravity's in-plane components
  struct Joint {
    int parent = 0, iq = 0, iv = 0;
    bool unbounded = false;
    double sigma = 1.0;
    double dx = 0.0, dy = 0.0;  // o_i - o_parent at q = 0 (in the plane)
    double rx = 0.0, ry = 0.0;  // c_i - o_i at q = 0: the body's centre of mass from the joint's origin
    double mass = 0.0, inertia = 0.0;  // inertia about n through the centre of mass
  };
  std::vector<Joint> joints;  // index 0 is the world
  double fx = 0.0, fy = 0.0, fz = 0.0;  // the task frame's origin from its joint's at q = 0; its n-coordinate
  Mat3 G = Mat3::Identity();  // B^T R_f(0): the task frame's rotation at q = 0 in the basis
};

struct Chain {
  std::vector<ChainJoint> joints;  // index 0 is the world (unused)
  int nv = 0;
  Vec3 gravity_linear = Vec3::Zero(), gravity_angular = Vec3::Zero();
  int frame_joint = 0;  // the task frame's parent joint and its placement there
  Mat3 frame_R = Mat3::Identity();
  Vec3 frame_p = Vec3::Zero();
  std::vector<int> path;  // the frame's joint and its ancestors, frame joint first
  PlanarChain planar;
};

// Fills chain.planar when the chain is planar (all joints revolute, their world axes at q = 0 parallel
// to 1e-14, no angular gravity); leaves chain.planar.on false otherwise.
void plan_planar(Chain& chain);

// The per-run workspace of the pass (one per ArmData).
class ChainPass {
 public:
  explicit ChainPass(const Chain& chain);
  // Placements and world-frame motion subspaces s_i at q (all joints).
  void kinematics(const CRef& q);
  // H (n x n, both triangles) and C qd + g at (q, v), after the placements (kinematics). The recursive
  // Newton-Euler and composite-rigid-body algorithms with world-frame quantities at the world origin
  // (Featherstone, Rigid Body Dynamics Algorithms, 2008, secs. 5.3 and 6.2; ds_i/dt = v_i x s_i since
  // s_i is constant in its joint's frame):
  //   v_i = v_p + s_i qd_i,  a_i = a_p + v_i x s_i qd_i (a_0 = -g),  f_i = I_i a_i + v_i x* I_i v_i,
  //   nle_i = s_i . (sum of f over the subtree of i),  H_ji = s_j . (composite I_i) s_i (j ancestor of i).
  // Spatial inertias are kept about the world origin as (m, h = m c, I_O = I_c + m [c]x^T [c]x), in
  // which a composite inertia is a plain sum. A planar chain's placements and forward recursion run in
  // one loop.
  void terms(const CRef& q, const CRef& v, Mat& H, Vec& nle);
  // After kinematics (or terms): the task frame's origin and its 6-row LOCAL_WORLD_ALIGNED Jacobian
  // (linear rows first) in the columns of the frame's path (the others are left as they are); its
  // rotation apart (the engine asks for it only with an orientation channel).
  void frame(Vec3& o, Mat6X& J6) const;
  void frame_rotation(Mat3& R) const;
  // After terms and frame: the task frame's classical acceleration at qdd = 0 at its origin o.
  void frame_acceleration(const Vec3& o, Vec3& linear, Vec3& angular) const;
  // A planar chain whose normal is a world axis (PlanarChain::axis_k >= 0), the plant's path: terms' H and
  // C qd + g, then the task frame's rows `rows` (world axes 0..2) of its origin X, of its Jacobian J
  // (m x n; the columns outside the frame's path 0) and of its classical acceleration at qdd = 0 Jdq,
  // written directly instead of through the 6-row Jacobian (terms, frame and frame_acceleration's
  // arithmetic, value for value). X, J and Jdq have their sizes.
  bool planar_axis() const { return c_.planar.on && c_.planar.axis_k >= 0; }
  void task_terms(const CRef& q, const CRef& v, const std::vector<int>& rows, Mat& H, Vec& nle, Vec& X, Mat& J,
                  Vec& Jdq);
  // The same chain: the placements at q (kinematics) and the task rows of the frame's Jacobian alone (J: m x n).
  void task_jacobian(const CRef& q, const std::vector<int>& rows, Mat& J);
  // A planar chain's angular rows of the frame's 6-row Jacobian (sigma_i n in the columns of the frame's
  // path; constant), as frame() writes them.
  void planar_angular_rows(Mat6X& J6) const;

 private:
  friend void plan_planar(Chain& chain);  // reads the 3-D pass's placements at q = 0
  const Chain& c_;
  void dynamics_3d(const CRef& v, Mat& H, Vec& nle);  // terms' recursions after kinematics, 3-D pass
  void planar_place(std::size_t i, const CRef& q);    // joint i's placement and its body's centre of mass
  void planar_kinematics(const CRef& q);
  // The planar recursions over NJ bodies (the world's included; 0: any number, read at run time): the
  // placements and the forward recursion, then the backward one into H and C qd + g.
  template <std::size_t NJ>
  void planar_terms_n(const CRef& q, const CRef& v, Mat& H, Vec& nle);
  template <std::size_t NJ>
  void planar_forward_n(const CRef& q, const CRef& v);
  template <std::size_t NJ>
  void planar_backward_n(Mat& H, Vec& nle);
  template <std::size_t NJ, int M, bool Dyn>
  void planar_task_n(const CRef& q, const CRef& v, const std::vector<int>& rows, Mat& H, Vec& nle, Vec& X, Mat& J,
                     Vec& Jdq);
  template <bool Dyn>
  void planar_task(const CRef& q, const CRef& v, const std::vector<int>& rows, Mat& H, Vec& nle, Vec& X, Mat& J,
                   Vec& Jdq);
  void planar_frame(Vec3& o, Mat6X& J6) const;
  void planar_frame_rotation(Mat3& R) const;
  void planar_frame_acceleration(const Vec3& o, Vec3& linear) const;
  struct Planar {  // in the plane's coordinates
    double c = 1.0, s = 0.0;  // cos, sin of phi_i
    double ox = 0.0, oy = 0.0, cx = 0.0, cy = 0.0;  // joint origin, centre of mass
    double w = 0.0, ax = 0.0, ay = 0.0;  // phi_i-dot; the origin's acceleration at qdd = 0 shifted by gravity
    double fx = 0.0, fy = 0.0, n = 0.0;  // force of the subtree, its moment about the origin (along n)
    double M = 0.0, hx = 0.0, hy = 0.0, J = 0.0;  // composite mass, first moment, inertia about the world origin
  };
  std::vector<Planar> pl_;
  struct Body {
    Mat3 R;
    Vec3 p, sl, sa;  // placement; motion subspace (linear at the world origin, angular)
    Vec3 vl, va, al, aa, fl, fa;  // velocity, acceleration at qdd = 0 shifted by gravity, force
    double m;  // composite inertia of the subtree, about the world origin
    Vec3 h;
    Mat3 I;
  };
  std::vector<Body> b_;
};

}  // namespace sf
