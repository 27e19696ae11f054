// What the classical baselines (computed_torque, hybrid, impedance, first_order_smc,
// joint_sliding_pid) share beyond a task law (task_law.hpp: the estimate, J-hat, the surface and
// the reference): intermediate quantities that can be read by name (tests/oracle_baselines.py
// checks each law against its numpy statement), the inverse-or-pseudo-inverse solve and the
// switching function.
#pragma once

#include "sliding_pd.hpp"  // Switching, switching()
#include "task_law.hpp"

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace sf {

// Named intermediate quantities of one evaluation (vectors and matrices), for tests and the Python face.
struct BaselinePieces {
  std::vector<std::pair<std::string, Vec>> vectors;
  std::vector<std::pair<std::string, Mat>> matrices;
  void add(const std::string& name, const Vec& v) { vectors.emplace_back(name, v); }
  void add_matrix(const std::string& name, const Mat& M) { matrices.emplace_back(name, M); }
};

class Baseline : public TaskLaw {
 public:
  // The law's intermediate quantities at (t, z, y) (sliding_force/controllers/<law>.py names them).
  virtual void pieces(double t, const CRef& z, const Measurement& y, BaselinePieces& out) = 0;

 protected:
  using TaskLaw::TaskLaw;
};

// J^-1 x for a square J, else J^T (J J^T + d^2 I)^-1 x (controllers/_common.py's solve_or_pinv).
inline void solve_or_pinv(const Mat& J, const Vec& x, double damping, Vec& out) {
  if (J.rows() == J.cols()) {
    out = J.partialPivLu().solve(x);
    return;
  }
  Mat A = J * J.transpose();
  A.diagonal().array() += damping * damping;
  const Vec w = A.partialPivLu().solve(x);
  out.noalias() = J.transpose() * w;
}

}  // namespace sf
