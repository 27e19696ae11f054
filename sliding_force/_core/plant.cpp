// Everything that includes Pinocchio: the arm's model, its per-run data, the plant terms
// and the constrained forward dynamics (KKT solve).
#include "engine.hpp"

#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/contact-dynamics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/spatial/explog.hpp>

#include <chrono>

namespace sf {

class Arm {
 public:
  pinocchio::Model model;
  pinocchio::FrameIndex frame = 0;
  std::vector<int> rows;
};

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
  return arm;
}

ArmInfo arm_info(const Arm& arm) { return {arm.model.nq, arm.model.nv, static_cast<int>(arm.rows.size())}; }

struct ArmData::Impl {
  std::shared_ptr<const Arm> arm;
  pinocchio::Data data;
  pinocchio::Data::Matrix6x J6;
  // KKT workspace (factorise_constraint / solve_constrained)
  Mat sDUiJt, JMinvJt;
  Eigen::LLT<Mat> llt;
  Vec residual;
  explicit Impl(std::shared_ptr<const Arm> a) : arm(std::move(a)), data(arm->model), J6(6, arm->model.nv) {
    J6.setZero();
  }
};

ArmData::ArmData(std::shared_ptr<const Arm> arm)
    : impl_(std::make_unique<Impl>(std::move(arm))),
      nq_(impl_->arm->model.nq),
      nv_(impl_->arm->model.nv),
      m_(static_cast<int>(impl_->arm->rows.size())) {}

ArmData::~ArmData() = default;

void ArmData::dynamics_terms(const CRef& q, const CRef& v, Vec& X, Mat& J, Vec& Jdq) {
  const auto& model = impl_->arm->model;
  auto& data = impl_->data;
  const auto fid = impl_->arm->frame;
  const auto& rows = impl_->arm->rows;
  // The terms the plant needs, in two passes instead of computeAllTerms (which also computes
  // centroidal terms, energies, CoM): nonLinearEffects gives C qd + g and the joint velocities,
  // crba in the WORLD convention gives H (upper triangle, as computeAllTerms), the joint
  // placements and Jacobians. The joints' accelerations at qdd = 0 follow from RNEA's
  // gravity-shifted ones, a_i = a_gf,i + iMo g (the transport is linear), for the task frame's
  // joint only: that is all J-dot qdot needs.
  pinocchio::nonLinearEffects(model, data, q, v);
  pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
  const auto j = model.frames[fid].parentJoint;
  data.a[j] = data.a_gf[j] + data.oMi[j].actInv(model.gravity);
  const auto& oMf = pinocchio::updateFramePlacement(model, data, fid);
  pinocchio::getFrameJacobian(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED, impl_->J6);  // J6's other columns stay 0
  const auto acc = pinocchio::getFrameClassicalAcceleration(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED);
  for (int i = 0; i < m_; ++i) {
    X[i] = oMf.translation()[rows[i]];
    J.row(i) = impl_->J6.row(rows[i]);
    Jdq[i] = acc.linear()[rows[i]];
  }
}

void ArmData::constrained_acceleration(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a, Vec& lam) {
  auto& data = impl_->data;
  a = pinocchio::forwardDynamics(impl_->arm->model, data, tau, Jphi, gamma, 0.0);
  lam = data.lambda_c;
}

void ArmData::factorise_constraint(const Mat& Jphi) {
  const auto& model = impl_->arm->model;
  auto& data = impl_->data;
  pinocchio::cholesky::decompose(model, data);  // H = U D U^T
  auto& S = impl_->sDUiJt;
  S = Jphi.transpose();
  pinocchio::cholesky::Uiv(model, data, S);  // U^-1 J^T
  for (Eigen::Index k = 0; k < model.nv; ++k) S.row(k) /= std::sqrt(data.D[k]);
  impl_->JMinvJt.noalias() = S.transpose() * S;  // J H^-1 J^T
  impl_->llt.compute(impl_->JMinvJt);
}

void ArmData::solve_constrained(const Vec& tau, const Mat& Jphi, const Vec& gamma, Vec& a, Vec& lam) {
  const auto& model = impl_->arm->model;
  auto& data = impl_->data;
  auto& res = impl_->residual;
  res = tau - data.nle;
  pinocchio::cholesky::solve(model, data, res);  // H^-1 (tau - b)
  lam.noalias() = -(Jphi * res);
  lam -= gamma;
  impl_->llt.solveInPlace(lam);
  a.noalias() = Jphi.transpose() * lam;
  pinocchio::cholesky::solve(model, data, a);
  a += res;
}

void ArmData::jacobian(const CRef& q, Mat& J) {
  const auto& model = impl_->arm->model;
  auto& data = impl_->data;
  const auto& rows = impl_->arm->rows;
  impl_->J6.setZero();
  pinocchio::computeFrameJacobian(model, data, q, impl_->arm->frame, pinocchio::LOCAL_WORLD_ALIGNED, impl_->J6);
  for (int i = 0; i < m_; ++i) J.row(i) = impl_->J6.row(rows[i]);
}

void ArmData::frame_orientation(const CRef& v, Vec& R9, Vec& omega) const {
  const auto& Rf = impl_->data.oMf[impl_->arm->frame].rotation();
  R9.resize(9);
  Eigen::Map<Mat3>(R9.data()) = Rf;
  omega.noalias() = impl_->J6.bottomRows<3>() * v;
}

void ArmData::jacobian_with_angular(const CRef& q, Mat& J, Mat& Jw) {
  const auto& model = impl_->arm->model;
  auto& data = impl_->data;
  const auto& rows = impl_->arm->rows;
  impl_->J6.setZero();
  pinocchio::computeFrameJacobian(model, data, q, impl_->arm->frame, pinocchio::LOCAL_WORLD_ALIGNED, impl_->J6);
  for (int i = 0; i < m_; ++i) J.row(i) = impl_->J6.row(rows[i]);
  Jw = impl_->J6.bottomRows<3>();
}

Eigen::Vector3d log3(const Mat3& R) { return pinocchio::log3(R); }

void ArmData::position(const CRef& q, Vec& X) {
  const auto& model = impl_->arm->model;
  auto& data = impl_->data;
  pinocchio::forwardKinematics(model, data, q);
  const auto& oMf = pinocchio::updateFramePlacement(model, data, impl_->arm->frame);
  for (int i = 0; i < m_; ++i) X[i] = oMf.translation()[impl_->arm->rows[i]];
}

void ArmData::integrate(const CRef& q, const CRef& dq, Vec& out) const {
  out.resize(nq_);
  pinocchio::integrate(impl_->arm->model, q, dq, out);
}

void ArmData::difference(const CRef& q0, const CRef& q1, Vec& out) const {
  out.resize(nv_);
  pinocchio::difference(impl_->arm->model, q0, q1, out);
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
  return seconds_per_call(repeats, [&] {
    pinocchio::computeAllTerms(model, data, q, v);
    const auto& oMf = pinocchio::updateFramePlacement(model, data, arm.frame);
    pinocchio::getFrameJacobian(model, data, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
    const auto acc = pinocchio::getFrameClassicalAcceleration(model, data, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED);
    const auto& a = pinocchio::forwardDynamics(model, data, tau, Jphi, gamma, 0.0);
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

double time_lean_plant(const Arm& arm, const Vec& q, const Vec& v, const Vec& tau, const Mat& Jphi, const Vec& gamma,
                       int repeats) {
  const auto& model = arm.model;
  pinocchio::Data data(model);
  pinocchio::Data::Matrix6x J6 = pinocchio::Data::Matrix6x::Zero(6, model.nv);
  const auto j = model.frames[arm.frame].parentJoint;
  return seconds_per_call(repeats, [&] {
    pinocchio::nonLinearEffects(model, data, q, v);
    pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
    data.a[j] = data.a_gf[j] + data.oMi[j].actInv(model.gravity);
    const auto& oMf = pinocchio::updateFramePlacement(model, data, arm.frame);
    pinocchio::getFrameJacobian(model, data, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
    const auto acc = pinocchio::getFrameClassicalAcceleration(model, data, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED);
    const auto& a = pinocchio::forwardDynamics(model, data, tau, Jphi, gamma, 0.0);
    return a[0] + oMf.translation()[0] + acc.linear()[0] + J6(0, 0);
  });
}

}  // namespace sf
