// What every compiled task-space law shares (the paper's law, the adaptive laws and the classical
// baselines): the controller's model (the estimate arm and its workspace), the surface and the
// reference, where J-hat comes from, and the constructor's checks, each worded once.
#pragma once

#include "arm.hpp"
#include "controller.hpp"
#include "reference.hpp"
#include "surfaces.hpp"

#include <functional>
#include <memory>
#include <stdexcept>
#include <utility>

namespace sf {

// Where a law's J-hat comes from: the estimate's J, (I + Delta) J when premultiply is not empty
// (sliding_force.model.uncertainty.MultiplicativeJacobianError), or a callback (a Python model that
// overrides jacobian() otherwise).
struct JacobianSource {
  using Fn = std::function<void(const CRef& q, Mat& J)>;
  Mat premultiply;  // (m, m) or empty
  Fn callback;      // J-hat(q) into J (m, n), or empty
};

class TaskLaw : public Controller {
 public:
  int n() const { return n_; }
  int m() const { return m_; }
  const Desired* sample_of(const Reference& ref, double t) const override {
    return reference_.get() == &ref && desired_.valid && desired_.t == t ? &desired_ : nullptr;
  }

 protected:
  // estimate: the controller's model (its J is J-hat's, its H, C, g the model-based laws'); jacobian:
  // where J-hat comes from. Checks the surface's dimension and the premultiplier's shape.
  TaskLaw(std::shared_ptr<const Arm> estimate, JacobianSource jacobian, std::shared_ptr<const Surface> surface,
          std::shared_ptr<const Reference> reference)
      : arm_(std::move(estimate)),
        jacobian_(std::move(jacobian)),
        surface_(std::move(surface)),
        reference_(std::move(reference)) {
    const ArmInfo info = arm_info(*arm_);
    nq_ = info.nq;
    n_ = info.nv;
    m_ = info.m;
    r_ = surface_->r;
    if (surface_->dim != m_) throw std::invalid_argument("the surface's dimension differs from the task's");
    const Mat& P = jacobian_.premultiply;
    if (P.size() != 0 && (P.rows() != m_ || P.cols() != m_))
      throw std::invalid_argument("the Jacobian premultiplier must be (m, m)");
    data_ = std::make_unique<ArmData>(arm_);
    Jraw_.resize(m_, n_);
  }

  // The joint damping gain's shape.
  void check_Kd(const Mat& Kd) const {
    if (Kd.rows() != n_ || Kd.cols() != n_) throw std::invalid_argument("Kd must be (n, n)");
  }

  bool premultiplied() const { return jacobian_.premultiply.size() != 0; }

  // J-hat at q into Jh (m, n): the callback's, (I + Delta) J or the estimate's J. The estimate's own J
  // inline (every law's hot path; the inliner's budget for the engine's unit is no promise), the
  // other two out of line.
  [[gnu::always_inline]] void estimate_jacobian(const CRef& q, Mat& Jh) {
    if (jacobian_.callback || premultiplied())
      other_jacobian(q, Jh);
    else
      data_->jacobian(q, Jh);
  }

  // J-hat's position rows into Jh.topRows(m) when the estimate's J at q is already in J (m, n) (the
  // callback, if any, overwrites J).
  void position_rows(const CRef& q, Mat& J, Mat& Jh) {
    if (jacobian_.callback) {
      jacobian_.callback(q, J);
      check_callback(J);
      Jh.topRows(m_) = J;
    } else if (premultiplied()) {
      Jh.topRows(m_).noalias() = jacobian_.premultiply * J;
    } else {
      Jh.topRows(m_) = J;
    }
  }

  std::shared_ptr<const Arm> arm_;
  JacobianSource jacobian_;
  std::shared_ptr<const Surface> surface_;
  std::shared_ptr<const Reference> reference_;
  int nq_, n_, m_, r_;
  std::unique_ptr<ArmData> data_;  // the estimate's workspace
  Desired desired_;                // the reference's cache
  Mat Jraw_;                       // the estimate's J before (I + Delta)

 private:
  // J-hat from the callback or as (I + Delta) J.
  [[gnu::noinline]] void other_jacobian(const CRef& q, Mat& Jh) {
    if (jacobian_.callback) {
      jacobian_.callback(q, Jh);
      check_callback(Jh);
    } else {
      data_->jacobian(q, Jraw_);
      Jh.noalias() = jacobian_.premultiply * Jraw_;
    }
  }
  void check_callback(const Mat& J) const {
    if (J.rows() != m_ || J.cols() != n_) throw std::runtime_error("the Jacobian callback gave a wrong shape");
  }
};

}  // namespace sf
