// Everything that includes Pinocchio: the arm's model, its per-run data, the plant terms
// and the constrained forward dynamics (KKT solve).
#include "arm.hpp"
#include "bench.hpp"
#include "chain.hpp"

#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/spatial/explog.hpp>

#include <array>
#include <chrono>
#include <utility>

namespace sf {

class Arm {
 public:
  pinocchio::Model model;
  pinocchio::FrameIndex frame = 0;
  std::vector<int> rows;
  // Every joint has one degree of freedom and a motion subspace constant in its own frame
  // (revolute, unbounded revolute, prismatic, any axis): the plant's terms then come from the
  // engine's own world-frame pass (one kinematic pass instead of nonLinearEffects + crba).
  bool one_dof_joints = false;
  // Configurations form a vector space (no unbounded revolute joints, nq = nv): integrate and
  // difference are q + dq and q1 - q0, which is what Pinocchio computes for these joints.
  bool vector_space = false;
  // The task frame's chain: its parent joint and that joint's ancestors, frame joint first.
  std::vector<pinocchio::JointIndex> chain;
  // One-degree-of-freedom joints (index 1..njoints-1): kind and unit axis in the joint's frame.
  using Kind = ChainJoint::Kind;
  // The model as the engine's own pass reads it (chain.hpp), when one_dof_joints.
  Chain chain_model;
};

namespace {
// The engine's own pass takes these joint kinds (one degree of freedom, motion subspace constant
// in the joint's frame); false for any other.
bool one_dof_kind(const std::string& name, Arm::Kind& kind) {
  static const std::pair<const char*, Arm::Kind> kinds[] = {
      {"JointModelRX", Arm::Kind::Revolute},
      {"JointModelRY", Arm::Kind::Revolute},
      {"JointModelRZ", Arm::Kind::Revolute},
      {"JointModelRevoluteUnaligned", Arm::Kind::Revolute},
      {"JointModelRUBX", Arm::Kind::RevoluteUnbounded},
      {"JointModelRUBY", Arm::Kind::RevoluteUnbounded},
      {"JointModelRUBZ", Arm::Kind::RevoluteUnbounded},
      {"JointModelRevoluteUnboundedUnaligned", Arm::Kind::RevoluteUnbounded},
      {"JointModelPX", Arm::Kind::Prismatic},
      {"JointModelPY", Arm::Kind::Prismatic},
      {"JointModelPZ", Arm::Kind::Prismatic},
      {"JointModelPrismaticUnaligned", Arm::Kind::Prismatic},
  };
  for (const auto& [n, k] : kinds)
    if (name == n) {
      kind = k;
      return true;
    }
  return false;
}
}  // namespace

// The model as the engine's own pass reads it (Arm::chain_model): each joint's axis from its motion
// subspace S (6 x 1: linear, angular), constant in its frame, its placement and body as the model
// states them, and the planar-chain description that follows from them. make_arm and
// arm_with_placements call it (everything here that depends on a placement is derived again).
void fill_chain(Arm& arm) {
  const auto& model = arm.model;
  auto& joints = arm.chain_model.joints;
  pinocchio::Data data(model);
  pinocchio::computeJointJacobians(model, data, pinocchio::neutral(model));
  Chain& c = arm.chain_model;
  c.nv = model.nv;
  c.gravity_linear = model.gravity.linear();
  c.gravity_angular = model.gravity.angular();
  const auto& frame = model.frames[arm.frame];
  c.frame_joint = static_cast<int>(frame.parentJoint);
  c.frame_R = frame.placement.rotation();
  c.frame_p = frame.placement.translation();
  c.path.assign(arm.chain.begin(), arm.chain.end());
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i) {
    ChainJoint& J = joints[i];
    const Eigen::Matrix<double, 6, 1> S = data.joints[i].S().matrix().col(0);
    J.axis = J.kind == Arm::Kind::Prismatic ? Eigen::Vector3d(S.head<3>()) : Eigen::Vector3d(S.tail<3>());
    for (int k = 0; k < 3; ++k)
      if (J.axis == Eigen::Vector3d::Unit(k)) J.axis_k = k;
    J.parent = static_cast<int>(model.parents[i]);
    J.iq = model.idx_qs[i];
    J.iv = model.idx_vs[i];
    const auto& placement = model.jointPlacements[i];
    J.R0 = placement.rotation();
    J.p0 = placement.translation();
    J.rotated = !J.R0.isIdentity(0.0);
    const auto& inertia = model.inertias[i];
    J.mass = inertia.mass();
    J.com = inertia.lever();
    J.Ic = inertia.inertia().matrix();
  }
  plan_planar(c);
}

std::shared_ptr<const Arm> make_arm(const std::string& serialized_model, int frame_id, const std::vector<int>& rows) {
  auto arm = std::make_shared<Arm>();
  arm->model.loadFromString(serialized_model);
  if (frame_id < 0 || static_cast<std::size_t>(frame_id) >= arm->model.frames.size())
    throw std::invalid_argument("frame id " + std::to_string(frame_id) + " is not a frame of the model (it has " +
                                std::to_string(arm->model.frames.size()) + " frames)");
  if (rows.empty()) throw std::invalid_argument("task axes are empty");
  for (int i : rows)
    if (i < 0 || i > 2) throw std::invalid_argument("task axis index " + std::to_string(i) + " is not 0, 1 or 2");
  arm->frame = static_cast<pinocchio::FrameIndex>(frame_id);
  arm->rows = rows;
  const auto& model = arm->model;
  auto& joints = arm->chain_model.joints;
  joints.assign(model.njoints, ChainJoint{});
  arm->one_dof_joints = true;
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i)
    arm->one_dof_joints = arm->one_dof_joints && model.joints[i].nv() == 1 &&
                          one_dof_kind(model.joints[i].shortname(), joints[i].kind);
  arm->vector_space = arm->one_dof_joints && model.nq == model.nv;
  for (auto j = arm->model.frames[arm->frame].parentJoint; j > 0; j = arm->model.parents[j]) arm->chain.push_back(j);
  if (arm->one_dof_joints) fill_chain(*arm);
  return arm;
}

ArmInfo arm_info(const Arm& arm) { return {arm.model.nq, arm.model.nv, static_cast<int>(arm.rows.size())}; }

struct ArmData::Impl {
  std::shared_ptr<const Arm> arm;
  pinocchio::Data data;
  pinocchio::Data::Matrix6x J6;
  // The task frame's rotation at the last dynamics_terms (the engine's own pass computes it when asked:
  // rotation_pending).
  mutable Mat3 oRf = Mat3::Identity();
  mutable bool rotation_pending = false;
  // The engine's own world-frame pass (Arm::one_dof_joints; chain.hpp).
  ChainPass pass;
  // H = L D L^T of an arm of at most kSmall joints (Pinocchio's sparse U D U^T above that).
  static constexpr int kSmall = 7;
  bool small = false;
  // A planar chain about a world axis (ChainPass::planar_axis): dynamics_terms writes the task rows directly.
  bool planar_axis = false;
  double L[kSmall * kSmall] = {}, dinv[kSmall] = {};  // L row-major, unit lower; 1 / D
  void decompose();
  template <class V>
  void mass_solve_in_place(V&& x) const;
  // One constraint row at a compile-time size N = nv <= kSmall (M = m task rows): the plane's row and the
  // factorisation (plane_row_n: ArmData::plane_state_terms), the factorisation alone (factor_row_n) and the solve
  // (solve_row_n); chosen once for the arm's sizes (null: none).
  template <int N>
  static void factor_row_n(Impl& I, const double* jphi);
  template <int N, int M>
  static void plane_row_n(Impl& I, const CRef& v, const double* c, double offset, double w, StateTerms& out);
  template <int N>
  static void solve_row_n(const Impl& I, const Vec& tau, const double* jphi, double gamma, Vec& a, Vec& lam);
  using PlaneRow = void (*)(Impl&, const CRef&, const double*, double, double, StateTerms&);
  PlaneRow plane_row = nullptr;
  void (*factor_row)(Impl&, const double*) = nullptr;
  void (*solve_row)(const Impl&, const Vec&, const double*, double, Vec&, Vec&) = nullptr;
  void choose_row_kernels();
  // KKT workspace (factorise_constraint / solve_constrained)
  Mat MinvJt, JMinvJt;  // H^-1 J_phi^T and J_phi H^-1 J_phi^T
  Eigen::LLT<Mat> llt;
  double inv_schur = 0.0;  // 1 / (J_phi H^-1 J_phi^T) for one constraint
  Vec residual;
  // Copies of Eigen::Ref arguments as plain vectors: computeFrameJacobian, integrate and difference
  // then link to the instantiations libpinocchio_default ships (for VectorXd) instead of being
  // instantiated, for every joint type, in this unit (~25 s of its compile time).
  Vec qa, qb;
  explicit Impl(std::shared_ptr<const Arm> a)
      : arm(std::move(a)),
        data(arm->model),
        J6(6, arm->model.nv),
        pass(arm->chain_model),
        small(arm->model.nv <= kSmall),
        planar_axis(arm->one_dof_joints && pass.planar_axis()) {
    J6.setZero();
    // dynamics_terms' planar path (ChainPass::task_terms) leaves J6 alone: its angular rows, constant on a
    // planar chain, are set here for frame_orientation and angular_jacobian.
    if (planar_axis) pass.planar_angular_rows(J6);
    choose_row_kernels();
  }
  void frame_jacobian(const CRef& q);
  void world_terms(const CRef& q, const CRef& v, Eigen::Vector3d& o, Eigen::Vector3d& linear, Eigen::Vector3d& angular);
  void planar_task_terms(const CRef& q, const CRef& v, Vec& X, Mat& J, Vec& Jdq);
  void pinocchio_terms(const CRef& q, const CRef& v, pinocchio::SE3& oMf, pinocchio::Motion& acc);
};

// H (data.M, both triangles), C qd + g (data.nle), the task frame's origin o, its 6-row
// LOCAL_WORLD_ALIGNED Jacobian (J6) and classical acceleration at qdd = 0, for arms of
// one-degree-of-freedom joints: the engine's own pass (chain.hpp). The frame's rotation is left to
// frame_rotation, on demand (rotation_pending).
void ArmData::Impl::world_terms(const CRef& q, const CRef& v, Eigen::Vector3d& o, Eigen::Vector3d& linear,
                                Eigen::Vector3d& angular) {
  pass.terms(q, v, data.M, data.nle);
  pass.frame(o, J6);
  pass.frame_acceleration(o, linear, angular);
  rotation_pending = true;
}

// The same terms on a planar chain about a world axis (planar_axis), the task rows X, J (m x n) and Jdq
// written straight from the 2-D pass (ChainPass::task_terms); the rotation left as world_terms leaves it.
inline void ArmData::Impl::planar_task_terms(const CRef& q, const CRef& v, Vec& X, Mat& J, Vec& Jdq) {
  const auto m = static_cast<Eigen::Index>(arm->rows.size()), n = static_cast<Eigen::Index>(arm->model.nv);
  if (J.rows() != m || J.cols() != n) J.resize(m, n);
  pass.task_terms(q, v, arm->rows, data.M, data.nle, X, J, Jdq);
  rotation_pending = true;
}

// The same terms with Pinocchio's algorithms (any joint): nonLinearEffects gives C qd + g and
// the joint velocities, crba in the WORLD convention gives H (upper triangle, as computeAllTerms),
// the joint placements and Jacobians. The joints' accelerations at qdd = 0 follow from RNEA's
// gravity-shifted ones, a_i = a_gf,i + iMo g (the transport is linear), for the task frame's
// joint only: that is all J-dot qdot needs.
void ArmData::Impl::pinocchio_terms(const CRef& q, const CRef& v, pinocchio::SE3& oMf, pinocchio::Motion& acc) {
  const auto& model = arm->model;
  const auto fid = arm->frame;
  pinocchio::nonLinearEffects(model, data, q, v);
  pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
  const auto j = model.frames[fid].parentJoint;
  data.a[j] = data.a_gf[j] + data.oMi[j].actInv(model.gravity);
  oMf = pinocchio::updateFramePlacement(model, data, fid);
  pinocchio::getFrameJacobian(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED, J6);  // J6's other columns stay 0
  acc = pinocchio::getFrameClassicalAcceleration(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED);
}

ArmData::ArmData(std::shared_ptr<const Arm> arm)
    : impl_(std::make_unique<Impl>(std::move(arm))),
      nq_(impl_->arm->model.nq),
      nv_(impl_->arm->model.nv),
      m_(static_cast<int>(impl_->arm->rows.size())),
      vector_space_(impl_->arm->vector_space) {}

ArmData::~ArmData() = default;

void ArmData::dynamics_terms(const CRef& q, const CRef& v, Vec& X, Mat& J, Vec& Jdq) {
  auto& I = *impl_;
  const auto& rows = I.arm->rows;
  if (I.planar_axis) {
    I.planar_task_terms(q, v, X, J, Jdq);
    return;
  }
  if (I.arm->one_dof_joints) {
    Eigen::Vector3d o, linear, angular;
    I.world_terms(q, v, o, linear, angular);
    for (int i = 0; i < m_; ++i) {
      X[i] = o[rows[i]];
      Jdq[i] = linear[rows[i]];
    }
  } else {
    pinocchio::SE3 oMf;
    pinocchio::Motion acc;
    I.pinocchio_terms(q, v, oMf, acc);
    for (int i = 0; i < m_; ++i) {
      X[i] = oMf.translation()[rows[i]];
      Jdq[i] = acc.linear()[rows[i]];
    }
    I.oRf = oMf.rotation();
    I.rotation_pending = false;
  }
  J.resize(m_, nv_);
  const double* j6 = I.J6.data();  // the task rows of J6 (both column-major)
  double* Jd = J.data();
  for (int k = 0; k < nv_; ++k)
    for (int i = 0; i < m_; ++i) Jd[k * m_ + i] = j6[6 * k + rows[i]];
}

DynamicsCheck ArmData::check_dynamics(const CRef& q, const CRef& v) {
  DynamicsCheck out;
  out.one_dof_joints = impl_->arm->one_dof_joints;
  out.planar = impl_->arm->one_dof_joints && impl_->arm->chain_model.planar.on;
  pinocchio::SE3 oMf;
  pinocchio::Motion acc;
  auto& data = impl_->data;
  impl_->pinocchio_terms(q, v, oMf, acc);
  out.H_pinocchio = data.M.selfadjointView<Eigen::Upper>();
  out.nle_pinocchio = data.nle;
  out.J6_pinocchio = impl_->J6;
  out.acc_pinocchio = acc.toVector();
  out.pos_pinocchio = oMf.translation();
  out.R_pinocchio = oMf.rotation();
  impl_->J6.setZero();
  data.M.setZero();
  if (impl_->arm->one_dof_joints) {  // what dynamics_terms uses
    Eigen::Vector3d o, linear, angular;
    impl_->world_terms(q, v, o, linear, angular);
    Mat3 R;
    impl_->pass.frame_rotation(R);
    oMf = pinocchio::SE3(R, o);
    acc = pinocchio::Motion(linear, angular);
  } else {
    impl_->pinocchio_terms(q, v, oMf, acc);
  }
  out.H = data.M.selfadjointView<Eigen::Upper>();
  out.nle = data.nle;
  out.J6 = impl_->J6;
  out.acc = acc.toVector();
  out.pos = oMf.translation();
  out.R = oMf.rotation();
  return out;
}

namespace {
// H = L D L^T from H's upper triangle for N <= kSmall joints (L row-major with row stride
// kSmall, unit lower; dinv = 1 / D): the dense factorisation of a small matrix in plain loops,
// instantiated for each N so that the compiler unrolls them (Pinocchio's sparse U D U^T walks the
// model's tree, which costs more than the arithmetic at these sizes).
template <int N, int S>
void ldlt_small(const Mat& M, double* L, double* dinv) {
  double D[N];
  for (int j = 0; j < N; ++j) {
    double* Lj = L + j * S;
    double dj = M(j, j);
    for (int k = 0; k < j; ++k) dj -= Lj[k] * Lj[k] * D[k];
    D[j] = dj;
    dinv[j] = 1.0 / dj;
    for (int i = j + 1; i < N; ++i) {
      double* Li = L + i * S;
      double x = M(j, i);
      for (int k = 0; k < j; ++k) x -= Li[k] * Lj[k] * D[k];
      Li[j] = x * dinv[j];
    }
  }
}

// y <- H^-1 y after ldlt_small<N>.
template <int N, int S>
void ldlt_solve_small(const double* L, const double* dinv, double* y) {
  for (int i = 1; i < N; ++i)
    for (int k = 0; k < i; ++k) y[i] -= L[i * S + k] * y[k];
  for (int i = 0; i < N; ++i) y[i] *= dinv[i];
  for (int i = N - 2; i >= 0; --i)
    for (int k = i + 1; k < N; ++k) y[i] -= L[k * S + i] * y[k];
}

template <int S, int... N>
constexpr std::array<void (*)(const Mat&, double*, double*), sizeof...(N)> ldlt_table(std::integer_sequence<int, N...>) {
  return {&ldlt_small<N + 1, S>...};
}
template <int S, int... N>
constexpr std::array<void (*)(const double*, const double*, double*), sizeof...(N)> solve_table(
    std::integer_sequence<int, N...>) {
  return {&ldlt_solve_small<N + 1, S>...};
}
}  // namespace

template <int N>
void ArmData::Impl::factor_row_n(Impl& I, const double* jphi) {  // factorise_constraint, one row
  ldlt_small<N, kSmall>(I.data.M, I.L, I.dinv);
  auto& K = I.MinvJt;
  if (K.rows() != N || K.cols() != 1) K.resize(N, 1);
  double* k = K.data();
  for (int i = 0; i < N; ++i) k[i] = jphi[i];
  ldlt_solve_small<N, kSmall>(I.L, I.dinv, k);
  double s = 0.0;
  for (int i = 0; i < N; ++i) s += jphi[i] * k[i];
  I.inv_schur = 1.0 / s;
}

template <int N, int M>
void ArmData::Impl::plane_row_n(Impl& I, const CRef& v, const double* c, double offset, double w, StateTerms& out) {
  const Vec &X = out.X, &Jdq = out.Jdq;
  Vec &Xdot = out.Xdot, &d = out.dist, &gamma = out.gamma;
  Mat& Jphi = out.Jphi;
  const double* Jd = out.J.data();  // M x N, column-major
  for (int i = 0; i < M; ++i) {  // PlantState::terms
    double s = 0.0;
    for (int k = 0; k < N; ++k) s += Jd[k * M + i] * v[k];
    Xdot[i] = s;
  }
  double dx = 0.0, dj = 0.0;  // Plane::constraint_terms
  for (int k = 0; k < M; ++k) {
    dx += c[k] * X[k];
    dj += c[k] * Jdq[k];
  }
  if (d.size() != 1) d.resize(1);
  if (Jphi.rows() != 1 || Jphi.cols() != N) Jphi.resize(1, N);
  if (gamma.size() != 1) gamma.resize(1);
  const double dist = dx - offset;
  d[0] = dist;
  double* jphi = Jphi.data();
  for (int j = 0; j < N; ++j) {
    double s = 0.0;
    for (int k = 0; k < M; ++k) s += c[k] * Jd[j * M + k];
    jphi[j] = s;
  }
  double s = 0.0;  // PlantState::terms: gamma = drift + 2 w J_phi qd + w^2 d
  for (int k = 0; k < N; ++k) s += jphi[k] * v[k];
  gamma[0] = dj + ((2.0 * w) * s + (w * w) * dist);
  factor_row_n<N>(I, jphi);
}

template <int N>
void ArmData::Impl::solve_row_n(const Impl& I, const Vec& tau, const double* jphi, double gamma, Vec& a, Vec& lam) {
  double res[N];  // solve_constrained, one row
  const double* b = I.data.nle.data();
  for (int i = 0; i < N; ++i) res[i] = tau[i] - b[i];
  ldlt_solve_small<N, kSmall>(I.L, I.dinv, res);  // H^-1 (tau - b)
  double s = 0.0;
  for (int i = 0; i < N; ++i) s += jphi[i] * res[i];
  if (lam.size() != 1) lam.resize(1);
  const double l = -(s + gamma) * I.inv_schur;
  lam[0] = l;
  if (a.size() != N) a.resize(N);
  const double* k = I.MinvJt.data();
  for (int i = 0; i < N; ++i) a[i] = res[i] + k[i] * l;
}

void ArmData::Impl::choose_row_kernels() {
  const int n = arm->model.nv, m = static_cast<int>(arm->rows.size());
  if (!small || n < 1) return;
  static constexpr void (*factors[])(Impl&, const double*) = {&factor_row_n<1>, &factor_row_n<2>, &factor_row_n<3>,
                                                              &factor_row_n<4>, &factor_row_n<5>, &factor_row_n<6>,
                                                              &factor_row_n<7>};
  static constexpr void (*solves[])(const Impl&, const Vec&, const double*, double, Vec&, Vec&) = {
      &solve_row_n<1>, &solve_row_n<2>, &solve_row_n<3>, &solve_row_n<4>, &solve_row_n<5>, &solve_row_n<6>,
      &solve_row_n<7>};
#define SF_ROWS(N) {&plane_row_n<N, 1>, &plane_row_n<N, 2>, &plane_row_n<N, 3>}
  static constexpr PlaneRow planes[][3] = {SF_ROWS(1), SF_ROWS(2), SF_ROWS(3), SF_ROWS(4),
                                           SF_ROWS(5), SF_ROWS(6), SF_ROWS(7)};
#undef SF_ROWS
  static_assert(sizeof(factors) / sizeof(factors[0]) == kSmall, "one kernel per small size");
  factor_row = factors[n - 1];
  solve_row = solves[n - 1];
  if (m >= 1 && m <= 3) plane_row = planes[n - 1][m - 1];
}

bool ArmData::plane_state_terms(const CRef& q, const CRef& v, const Vec& c, double offset, double w,
                                StateTerms& out) {
  auto& I = *impl_;
  if (I.plane_row == nullptr) return false;
  if (I.planar_axis)  // dynamics_terms' planar path, without the call
    I.planar_task_terms(q, v, out.X, out.J, out.Jdq);
  else
    dynamics_terms(q, v, out.X, out.J, out.Jdq);
  I.plane_row(I, v, c.data(), offset, w, out);
  return true;
}

void ArmData::Impl::decompose() {
  if (!small) {
    pinocchio::cholesky::decompose(arm->model, data);  // H = U D U^T
    return;
  }
  static constexpr auto table = ldlt_table<kSmall>(std::make_integer_sequence<int, kSmall>{});
  table[arm->model.nv - 1](data.M, L, dinv);
}

// x <- H^-1 x after decompose() (x: a vector, or each column of a matrix).
template <class V>
void ArmData::Impl::mass_solve_in_place(V&& x) const {
  if (!small) {
    pinocchio::cholesky::solve(arm->model, data, x);
    return;
  }
  static constexpr auto table = solve_table<kSmall>(std::make_integer_sequence<int, kSmall>{});
  const auto solve = table[arm->model.nv - 1];
  for (Eigen::Index c = 0; c < x.cols(); ++c) solve(L, dinv, x.col(c).data());
}

// KKT solve as in Pinocchio's constrained forwardDynamics, arranged for several torques at one
// state: H = L D L^T and K = H^-1 J_phi^T once, then per torque one solve r = H^-1 (tau - b),
// lambda = -(J_phi K)^-1 (J_phi r + gamma), a = r + K lambda (one constraint: scalar division).
void ArmData::factorise_constraint(const Mat& Jphi) {
  if (Jphi.rows() == 1 && impl_->factor_row != nullptr) {
    impl_->factor_row(*impl_, Jphi.data());
    return;
  }
  impl_->decompose();
  auto& K = impl_->MinvJt;
  if (Jphi.rows() == 1) {  // one constraint: K = H^-1 J_phi^T and 1 / (J_phi K) in coefficient loops
    const int n = nv_;
    K.resize(n, 1);
    double* k = K.data();
    for (int i = 0; i < n; ++i) k[i] = Jphi(0, i);
    impl_->mass_solve_in_place(K);
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += Jphi(0, i) * k[i];
    impl_->inv_schur = 1.0 / s;
    return;
  }
  K = Jphi.transpose();
  impl_->mass_solve_in_place(K);       // H^-1 J^T
  impl_->JMinvJt.noalias() = Jphi * K;  // J H^-1 J^T
  impl_->llt.compute(impl_->JMinvJt);
}

void ArmData::solve_constrained(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a, Vec& lam) {
  if (Jphi.rows() == 1 && impl_->solve_row != nullptr) {
    impl_->solve_row(*impl_, tau, Jphi.data(), gamma[0], a, lam);
    return;
  }
  solve_constrained_general(tau, Jphi, gamma, a, lam);
}

// The general case apart (its Eigen temporaries cost the one-row call's frame nothing).
void ArmData::solve_constrained_general(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a, Vec& lam) {
  auto& data = impl_->data;
  auto& res = impl_->residual;
  const auto& K = impl_->MinvJt;
  const int n = nv_;
  res.resize(n);
  for (int i = 0; i < n; ++i) res[i] = tau[i] - data.nle[i];
  impl_->mass_solve_in_place(res);  // H^-1 (tau - b)
  if (Jphi.rows() == 1) {  // coefficient loops (one constraint)
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += Jphi(0, i) * res[i];
    lam.resize(1);
    const double l = -(s + gamma[0]) * impl_->inv_schur;
    lam[0] = l;
    a.resize(n);
    const double* k = K.data();
    for (int i = 0; i < n; ++i) a[i] = res[i] + k[i] * l;
    return;
  }
  lam.noalias() = -(Jphi * res);
  lam -= gamma;
  impl_->llt.solveInPlace(lam);
  a = res;
  a.noalias() += K * lam;
}

void ArmData::factorise_mass() { impl_->decompose(); }

void ArmData::solve_free(const Vec& rhs, Vec& a) {
  a = rhs - impl_->data.nle;
  impl_->mass_solve_in_place(a);  // H^-1 (rhs - b)
}

void ArmData::mass_solve(Mat& X) const { impl_->mass_solve_in_place(X); }

double ArmData::kinetic_energy(const CRef& v) const {
  return 0.5 * v.dot(impl_->data.M.selfadjointView<Eigen::Upper>() * v);
}

// The task frame's 6-row LOCAL_WORLD_ALIGNED Jacobian at q into J6 (the law's J-hat).
void ArmData::Impl::frame_jacobian(const CRef& q) {
  if (arm->one_dof_joints) {  // J6's columns outside the frame's chain stay 0
    Eigen::Vector3d o;
    if (rotation_pending) {  // the last dynamics_terms' rotation, before its kinematics are overwritten
      pass.frame_rotation(oRf);
      rotation_pending = false;
    }
    pass.kinematics(q);
    pass.frame(o, J6);
  } else {
    J6.setZero();
    qa = q;
    pinocchio::computeFrameJacobian(arm->model, data, qa, arm->frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
  }
}

void ArmData::jacobian(const CRef& q, Mat& J) {
  auto& I = *impl_;
  if (I.planar_axis) {  // frame_jacobian's planar case, the task rows written directly (ChainPass::task_jacobian)
    if (I.rotation_pending) {
      I.pass.frame_rotation(I.oRf);
      I.rotation_pending = false;
    }
    if (J.rows() != m_ || J.cols() != nv_) J.resize(m_, nv_);
    I.pass.task_jacobian(q, I.arm->rows, J);
    return;
  }
  impl_->frame_jacobian(q);
  for (int i = 0; i < m_; ++i) J.row(i) = impl_->J6.row(impl_->arm->rows[i]);
}

void ArmData::frame_orientation(const CRef& v, Vec& R9, Vec& omega) const {
  if (impl_->rotation_pending) {
    impl_->pass.frame_rotation(impl_->oRf);
    impl_->rotation_pending = false;
  }
  R9.resize(9);
  Eigen::Map<Mat3>(R9.data()) = impl_->oRf;
  omega.noalias() = impl_->J6.bottomRows<3>() * v;
}

void ArmData::angular_jacobian(Mat& Jw) const { Jw = impl_->J6.bottomRows<3>(); }

void ArmData::jacobian_with_angular(const CRef& q, Mat& J, Mat& Jw) {
  impl_->frame_jacobian(q);
  for (int i = 0; i < m_; ++i) J.row(i) = impl_->J6.row(impl_->arm->rows[i]);
  Jw = impl_->J6.bottomRows<3>();
}

void ArmData::mass_and_bias(Mat& H, Vec& b) const {
  H = impl_->data.M.selfadjointView<Eigen::Upper>();
  b = impl_->data.nle;
}

void ArmData::gravity(const CRef& q, Vec& g) {
  g = pinocchio::computeGeneralizedGravity(impl_->arm->model, impl_->data, q);
}

Eigen::Vector3d log3(const Mat3& R) { return pinocchio::log3(R); }

void ArmData::position(const CRef& q, Vec& X) {
  const auto& model = impl_->arm->model;
  auto& data = impl_->data;
  pinocchio::forwardKinematics(model, data, q);
  const auto& oMf = pinocchio::updateFramePlacement(model, data, impl_->arm->frame);
  for (int i = 0; i < m_; ++i) X[i] = oMf.translation()[impl_->arm->rows[i]];
}

void ArmData::torque_regressor(const Vec& q, const Vec& v, const Vec& a, Mat& Y) {
  Y = pinocchio::computeJointTorqueRegressor(impl_->arm->model, impl_->data, q, v, a);
}

Vec ArmData::dynamic_parameters() const {
  const auto& model = impl_->arm->model;
  Vec theta(10 * (model.njoints - 1));
  for (int i = 1; i < model.njoints; ++i) theta.segment<10>(10 * (i - 1)) = model.inertias[i].toDynamicParameters();
  return theta;
}

void ArmData::integrate(const CRef& q, const CRef& dq, Vec& out) const {
  out.resize(nq_);
  if (impl_->arm->vector_space)
    out = q + dq;
  else {
    impl_->qa = q;
    impl_->qb = dq;
    pinocchio::integrate(impl_->arm->model, impl_->qa, impl_->qb, out);
  }
}

void ArmData::integrate_scaled(const Vec& q, double h, const Vec& v, Vec& out) const {
  impl_->qb = h * v;
  out.resize(nq_);
  pinocchio::integrate(impl_->arm->model, q, impl_->qb, out);
}

void ArmData::difference(const CRef& q0, const CRef& q1, Vec& out) const {
  out.resize(nv_);
  if (impl_->arm->vector_space)
    out = q1 - q0;
  else {
    impl_->qa = q0;
    impl_->qb = q1;
    pinocchio::difference(impl_->arm->model, impl_->qa, impl_->qb, out);
  }
}

namespace {
// Seconds per call of `body` (which returns a value that must not be optimised away).
template <class Body>
double seconds_per_call(int repeats, Body&& body) {
  double sink = 0.0;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < repeats; ++k) sink += body();
  const auto stop = std::chrono::steady_clock::now();
  if (sink == 12345.678) throw std::runtime_error("unlikely");
  return std::chrono::duration<double>(stop - start).count() / repeats;
}
}  // namespace

double time_raw_plant(const Arm& arm, const Vec& q, const Vec& v, const Vec& tau, const Mat& Jphi, const Vec& gamma,
                      int repeats) {
  const auto& model = arm.model;
  pinocchio::Data data(model);
  pinocchio::Data::Matrix6x J6 = pinocchio::Data::Matrix6x::Zero(6, model.nv);
  Vec a(model.nv), lambda(Jphi.rows());  // workspaces outside the timed call, as forwardDynamics keeps them in data
  Mat MinvJt(model.nv, Jphi.rows()), A(Jphi.rows(), Jphi.rows());
  Eigen::LLT<Mat> llt(Jphi.rows());
  return seconds_per_call(repeats, [&] {
    pinocchio::computeAllTerms(model, data, q, v);
    const auto& oMf = pinocchio::updateFramePlacement(model, data, arm.frame);
    pinocchio::getFrameJacobian(model, data, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
    const auto acc = pinocchio::getFrameClassicalAcceleration(model, data, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED);
    // The constrained solve of Pinocchio's forwardDynamics (M a + nle = tau + J^T lambda, J a + gamma = 0)
    // written with its Cholesky calls, which this unit instantiates anyway: the deprecated
    // forwardDynamics itself would add ~12 s of compile time to every build for a benchmark.
    pinocchio::cholesky::decompose(model, data);
    a = tau - data.nle;
    pinocchio::cholesky::solve(model, data, a);
    MinvJt = Jphi.transpose();
    pinocchio::cholesky::solve(model, data, MinvJt);
    A.noalias() = Jphi * MinvJt;
    llt.compute(A);
    lambda = -(gamma + Jphi * a);
    llt.solveInPlace(lambda);
    a.noalias() += MinvJt * lambda;
    return a[0] + oMf.translation()[0] + acc.linear()[0] + J6(0, 0);
  });
}

double time_raw_jacobian(const Arm& arm, const Vec& q, int repeats) {
  const auto& model = arm.model;
  pinocchio::Data data(model);
  pinocchio::Data::Matrix6x J6 = pinocchio::Data::Matrix6x::Zero(6, model.nv);
  return seconds_per_call(repeats, [&] {
    pinocchio::computeFrameJacobian(model, data, q, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
    return J6(0, 0);
  });
}

}  // namespace sf

// -- An estimate's arm from the plant's, without a model's serialisation (arm_with_placements) ----------
namespace sf {

std::shared_ptr<const Arm> arm_with_placements(const Arm& base, const Mat& joint_placements,
                                               const Mat& frame_placements) {
  const auto& model = base.model;
  const auto njoints = static_cast<Eigen::Index>(model.njoints), nframes = static_cast<Eigen::Index>(model.nframes);
  if (joint_placements.rows() != 4 * njoints || joint_placements.cols() != 4)
    throw std::invalid_argument("joint placements must be (" + std::to_string(4 * njoints) + ", 4): one 4 x 4 "
                                "homogeneous matrix per joint of the model (the universe first); got (" +
                                std::to_string(joint_placements.rows()) + ", " +
                                std::to_string(joint_placements.cols()) + ")");
  if (frame_placements.rows() != 4 * nframes || frame_placements.cols() != 4)
    throw std::invalid_argument("frame placements must be (" + std::to_string(4 * nframes) + ", 4): one 4 x 4 "
                                "homogeneous matrix per frame of the model; got (" +
                                std::to_string(frame_placements.rows()) + ", " +
                                std::to_string(frame_placements.cols()) + ")");
  auto arm = std::make_shared<Arm>(base);
  // Everything make_arm derives from the model besides the placements (joint kinds, axes in the joint
  // frames, the task frame's chain) is base's; anything it derives from the placements must be derived
  // again here (tests/test_estimate_arm.py compares this arm's plant with the parsed model's, bit for bit).
  for (Eigen::Index j = 0; j < njoints; ++j)
    arm->model.jointPlacements[j] = pinocchio::SE3(joint_placements.block<3, 3>(4 * j, 0),
                                                   joint_placements.block<3, 1>(4 * j, 3));
  for (Eigen::Index f = 0; f < nframes; ++f)
    arm->model.frames[f].placement = pinocchio::SE3(frame_placements.block<3, 3>(4 * f, 0),
                                                    frame_placements.block<3, 1>(4 * f, 3));
  if (arm->one_dof_joints) fill_chain(*arm);  // the engine's own pass reads the placements from its Chain
  return arm;
}

}  // namespace sf
