// The engine's vocabulary: vector and matrix types, and the error a Python callback raises.
//
// Conventions are those of the Python package: task X = f(q) in R^m, surface phi(X) = 0 with r
// scalar constraints, unit normals N = J_phiX (r x m), plant H qdd + C qd + g = tau + J_phi^T lambda,
// lambda > 0 pushes the arm out.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>

#include <exception>
#include <memory>

namespace sf {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Mat3 = Eigen::Matrix3d;
// Read-only views of vectors (a numpy array from Python binds without a copy).
using CRef = Eigen::Ref<const Vec>;

// dst[0, k) = src[0, k): the copies of a few entries (a state, a log row) that the loop makes at every step,
// written out for up to 7 (memcpy's call and Eigen's dynamic-size assignment cost more than the copy).
inline void copy_few(const double* src, Eigen::Index k, double* dst) {
  switch (k) {
    case 7: dst[6] = src[6]; [[fallthrough]];
    case 6: dst[5] = src[5]; [[fallthrough]];
    case 5: dst[4] = src[4]; [[fallthrough]];
    case 4: dst[3] = src[3]; [[fallthrough]];
    case 3: dst[2] = src[2]; [[fallthrough]];
    case 2: dst[1] = src[1]; [[fallthrough]];
    case 1: dst[0] = src[0]; [[fallthrough]];
    case 0: return;
    default:
      for (Eigen::Index i = 0; i < k; ++i) dst[i] = src[i];
  }
}
// dst = src (resized when the sizes differ).
inline void assign_few(Vec& dst, const Vec& src) {
  if (dst.size() != src.size()) dst.resize(src.size());
  copy_few(src.data(), src.size(), dst.data());
}

// ------------------------------------------------------------------------------------------
// Callback errors: a Python callback that raised. The payload keeps the Python exception
// (type-erased here; bind.hpp knows its type) so that the run stops and Python sees it.
struct CallbackAbort : std::exception {
  std::shared_ptr<void> payload;
  explicit CallbackAbort(std::shared_ptr<void> p) : payload(std::move(p)) {}
  const char* what() const noexcept override { return "a Python callback raised"; }
};

}  // namespace sf
