// The nanobind module sliding_force._core._engine, and the Python callbacks: a controller,
// surface, path or force written in Python runs inside the same loop, taking the GIL for each
// call. Everything else runs with the GIL released.
//
// The objects handed to Python are small handles (shared pointers) built by factory functions;
// sliding_force/_core/__init__.py turns the package's own objects into them.
#include "engine.hpp"

#include <chrono>

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/vector.h>

namespace nb = nanobind;
using namespace nb::literals;
using sf::Mat;
using sf::Vec;

namespace {

// ---------------------------------------------------------------------------------------
// Callback plumbing

std::shared_ptr<void> keep_error(nb::python_error& e) {
  // Called with the GIL held. The deleter takes the GIL (the payload may die on any thread).
  auto* obj = new nb::object(nb::borrow(e.value()));
  return std::shared_ptr<void>(obj, [](void* p) {
    nb::gil_scoped_acquire gil;
    delete static_cast<nb::object*>(p);
  });
}

template <class F>
auto with_gil(F&& f) -> decltype(f()) {
  nb::gil_scoped_acquire gil;
  try {
    return f();
  } catch (nb::python_error& e) {
    throw sf::CallbackAbort(keep_error(e));
  } catch (nb::cast_error& e) {
    PyErr_SetString(PyExc_TypeError,
                    (std::string("a Python callback returned a value of the wrong type or shape: ") + e.what()).c_str());
    nb::python_error err;
    throw sf::CallbackAbort(keep_error(err));
  }
}

nb::object np_vec(const sf::CRef& x) { return nb::cast(Vec(x)); }
nb::object np_mat(const Mat& x) { return nb::cast(Mat(x)); }

// A controller written in Python. `adapter` (sliding_force._core._PyController) wraps the
// user's Controller and returns float64 arrays of the right shapes.
class PyController final : public sf::Controller {
 public:
  // orientation: also pass the tool rotation R (3 x 3) and angular velocity omega to the adapter.
  PyController(nb::object adapter, int nz, bool orientation = false)
      : adapter_(std::move(adapter)), nz_(nz), orientation_(orientation) {}
  ~PyController() override {
    nb::gil_scoped_acquire gil;
    adapter_.reset();
  }
  int n_states() const override { return nz_; }
  bool needs_orientation() const override { return orientation_; }
  std::unique_ptr<sf::Controller> clone() const override {
    return with_gil([&] { return std::make_unique<PyController>(adapter_, nz_, orientation_); });
  }
  void reset(double t0, const sf::Measurement& y, Vec& z0) override {
    with_gil([&] {
      nb::object out = orientation_
                           ? adapter_.attr("reset")(t0, np_vec(y.q), np_vec(y.v), np_vec(y.X), np_vec(y.Xdot),
                                                    np_vec(y.force), np_rot(y.R), np_vec(y.omega))
                           : adapter_.attr("reset")(t0, np_vec(y.q), np_vec(y.v), np_vec(y.X), np_vec(y.Xdot),
                                                    np_vec(y.force));
      z0 = nb::cast<Vec>(out);
    });
  }
  void torque(double t, const sf::CRef& z, const sf::Measurement& y, Vec& tau) override {
    with_gil([&] { tau = nb::cast<Vec>(call("torque", t, z, y)); });
  }
  void state_derivative(double t, const sf::CRef& z, const sf::Measurement& y, Vec& zdot) override {
    with_gil([&] { zdot = nb::cast<Vec>(call("state_derivative", t, z, y)); });
  }

 private:
  static nb::object np_rot(const sf::CRef& R9) {
    if (R9.size() != 9) return nb::none();
    return nb::cast(Mat(Eigen::Map<const Mat>(R9.data(), 3, 3)));
  }
  nb::object call(const char* name, double t, const sf::CRef& z, const sf::Measurement& y) {
    if (orientation_)
      return adapter_.attr(name)(t, np_vec(z), np_vec(y.q), np_vec(y.v), np_vec(y.X), np_vec(y.Xdot), np_vec(y.force),
                                 np_rot(y.R), np_vec(y.omega));
    return adapter_.attr(name)(t, np_vec(z), np_vec(y.q), np_vec(y.v), np_vec(y.X), np_vec(y.Xdot), np_vec(y.force));
  }
  nb::object adapter_;
  int nz_;
  bool orientation_;
};

// A surface written in Python (any sliding_force.surfaces.Surface), through its public methods.
class PySurface final : public sf::Surface {
 public:
  PySurface(nb::object surface, int dim_, int r_) : obj_(std::move(surface)) {
    dim = dim_;
    r = r_;
  }
  ~PySurface() override {
    nb::gil_scoped_acquire gil;
    obj_.reset();
  }
  void normal(const Vec& X, Mat& N) const override {
    with_gil([&] { N = nb::cast<Mat>(obj_.attr("normal_jacobian")(np_vec(X))); });
  }
  void distance(const Vec& X, Vec& d) const override {
    with_gil([&] { d = nb::cast<Vec>(obj_.attr("distance")(np_vec(X))); });
  }
  void constraint_terms(const Vec& X, const Vec& Xdot, const Mat& J, const Vec& Jdq, Vec& d, Mat& Jphi,
                        Vec& drift) const override {
    with_gil([&] {
      nb::tuple out = nb::cast<nb::tuple>(obj_.attr("constraint_terms")(np_vec(X), np_vec(Xdot), np_mat(J), np_vec(Jdq)));
      d = nb::cast<Vec>(out[0]);
      Jphi = nb::cast<Mat>(out[1]);
      drift = nb::cast<Vec>(out[2]);
    });
  }
  void tangent_projector(const Vec& X, Mat& Q) const override {
    with_gil([&] { Q = nb::cast<Mat>(obj_.attr("tangent_projector")(np_vec(X))); });
  }

 private:
  nb::object obj_;
};

class PyPath final : public sf::Path {
 public:
  explicit PyPath(nb::object f) : f_(std::move(f)) {}
  ~PyPath() override {
    nb::gil_scoped_acquire gil;
    f_.reset();
  }
  void sample(double t, Vec& X, Vec& Xd, Vec& Xdd) const override {
    with_gil([&] {
      nb::tuple out = nb::cast<nb::tuple>(f_(t));
      X = nb::cast<Vec>(out[0]);
      Xd = nb::cast<Vec>(out[1]);
      Xdd = nb::cast<Vec>(out[2]);
    });
  }

 private:
  nb::object f_;
};

class PyForce final : public sf::Force {
 public:
  explicit PyForce(nb::object f) : f_(std::move(f)) {}
  ~PyForce() override {
    nb::gil_scoped_acquire gil;
    f_.reset();
  }
  void sample(double t, Vec& lam) const override {
    with_gil([&] { lam = nb::cast<Vec>(f_(t)); });
  }

 private:
  nb::object f_;
};

// ---------------------------------------------------------------------------------------
// Handles

struct ArmHandle {
  std::shared_ptr<const sf::Arm> arm;
  sf::ArmInfo info;
};
struct SurfaceHandle {
  std::shared_ptr<const sf::Surface> ptr;
};
struct PathHandle {
  std::shared_ptr<const sf::Path> ptr;
};
struct ForceHandle {
  std::shared_ptr<const sf::Force> ptr;
};
struct ReferenceHandle {
  std::shared_ptr<const sf::Reference> ptr;
};
struct ControllerHandle {
  std::shared_ptr<sf::Controller> ptr;
  bool python = false;
};
// The compiled sliding PD law behind a controller handle, or an error naming the method asked for.
sf::SlidingPD& sliding_pd(const ControllerHandle& c, const char* method) {
  auto* pd = dynamic_cast<sf::SlidingPD*>(c.ptr.get());
  if (pd == nullptr) throw std::invalid_argument(std::string(method) + ": not the compiled sliding PD law");
  return *pd;
}
struct PlantHandle {
  sf::Plant plant;
  std::shared_ptr<sf::PlantState> state;  // for evaluate() from Python
  sf::PlantState& get() {
    if (!state) state = std::make_shared<sf::PlantState>(plant);
    return *state;
  }
};

sf::Switching parse_switching(const std::string& s) {
  if (s == "sign") return sf::Switching::Sign;
  if (s == "tanh") return sf::Switching::Tanh;
  if (s == "sat") return sf::Switching::Sat;
  throw std::invalid_argument("unknown switching '" + s + "'; choose 'sign', 'tanh' or 'sat'");
}

nb::object to_numpy(std::vector<double>&& v, std::vector<size_t> shape) {
  auto* heap = new std::vector<double>(std::move(v));
  nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<std::vector<double>*>(p); });
  return nb::cast(nb::ndarray<nb::numpy, double>(heap->data(), shape.size(), shape.data(), owner));
}

nb::dict log_to_dict(sf::RunLog& L) {
  nb::dict d;
  const size_t n = static_cast<size_t>(L.n);
  const size_t nq = L.nq, nv = L.nv, m = L.m, r = L.r, nz = L.nz;
  d["t"] = to_numpy(std::move(L.t), {n});
  d["q"] = to_numpy(std::move(L.q), {n, nq});
  d["v"] = to_numpy(std::move(L.v), {n, nv});
  d["X"] = to_numpy(std::move(L.X), {n, m});
  d["Xdot"] = to_numpy(std::move(L.Xdot), {n, m});
  d["X_d"] = to_numpy(std::move(L.X_d), {n, m});
  d["Xdot_d"] = to_numpy(std::move(L.Xdot_d), {n, m});
  d["lam"] = to_numpy(std::move(L.lam), {n, r});
  d["lam_d"] = to_numpy(std::move(L.lam_d), {n, r});
  d["tau"] = to_numpy(std::move(L.tau), {n, nv});
  d["phi"] = to_numpy(std::move(L.phi), {n, r});
  d["z"] = to_numpy(std::move(L.z), {n, nz});
  d["normal"] = to_numpy(std::move(L.normal), {n, r, m});
  static const char* names[] = {"ok", "diverged", "numerical failure", "callback error", "interrupted"};
  d["status"] = names[static_cast<int>(L.status)];
  d["t_end"] = L.t_end;
  d["finite"] = L.finite;
  d["vmax"] = L.vmax;
  d["dmax"] = L.dmax;
  d["lmin"] = L.lmin;
  d["error"] = L.error;
  if (L.callback_error) {
    d["exception"] = *static_cast<nb::object*>(L.callback_error.get());
    L.callback_error.reset();
  } else {
    d["exception"] = nb::none();
  }
  return d;
}

sf::RunConfig make_config(bool sampled, int steps_per_sample, double period, double dt, int steps_per_output,
                          long n_steps, double t0, const std::string& integrator, double max_velocity,
                          double max_constraint_error, double contact_tolerance) {
  sf::RunConfig c;
  c.sampled = sampled;
  c.steps_per_sample = steps_per_sample;
  c.period = period;
  c.dt = dt;
  c.steps_per_output = steps_per_output;
  c.n_steps = n_steps;
  c.t0 = t0;
  if (integrator == "rk4")
    c.integrator = 0;
  else if (integrator == "midpoint")
    c.integrator = 1;
  else
    throw std::invalid_argument("unknown engine integrator '" + integrator + "'; choose 'rk4' or 'midpoint'");
  c.max_velocity = max_velocity;
  c.max_constraint_error = max_constraint_error;
  c.contact_tolerance = contact_tolerance;
  if (steps_per_sample < 1 || steps_per_output < 1 || n_steps < 0 || !(dt > 0))
    throw std::invalid_argument("steps per sample and per output must be >= 1, n_steps >= 0 and dt > 0");
  return c;
}

#define RUN_CONFIG_ARGS                                                                                        \
  "sampled"_a = false, "steps_per_sample"_a = 1, "period"_a = 1e-3, "dt"_a = 1e-4, "steps_per_output"_a = 10, \
      "n_steps"_a = 0, "t0"_a = 0.0, "integrator"_a = "rk4", "max_velocity"_a = 1e3,                          \
      "max_constraint_error"_a = 1e-3, "contact_tolerance"_a = 0.0, "sensor"_a = sf::SensorConfig()

void check_state(const sf::Plant& p, const Vec& q, const Vec& v) {
  const sf::ArmInfo info = sf::arm_info(*p.arm);
  if (q.size() != info.nq || v.size() != info.nv)
    throw std::invalid_argument("state has sizes q " + std::to_string(q.size()) + ", v " + std::to_string(v.size()) +
                                "; the arm needs " + std::to_string(info.nq) + ", " + std::to_string(info.nv));
}

// The tool rotation R (3 x 3, or empty) as the Measurement's 9 column-major entries.
Vec rot9(const Mat& R) {
  if (R.size() == 0) return Vec();
  if (R.rows() != 3 || R.cols() != 3) throw std::invalid_argument("R must be a 3 x 3 rotation matrix");
  return Eigen::Map<const Vec>(R.data(), 9);
}

}  // namespace

NB_MODULE(_engine, m) {
  m.doc() = "The compiled closed loop of sliding-force (see sliding_force/_core/__init__.py).";
  m.attr("PINOCCHIO_VERSION") = SLIDING_FORCE_PINOCCHIO_VERSION;
  // A Python callback's exception, called straight from Python (not inside a run), is raised as itself.
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const sf::CallbackAbort& e) {
      auto* exc = static_cast<nb::object*>(e.payload.get());
      PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(exc->ptr())), exc->ptr());
    }
  });

  nb::class_<ArmHandle>(m, "Arm", "A Pinocchio model (from pin.Model.saveToString), its task frame and task axes.")
      .def_prop_ro("nq", [](const ArmHandle& a) { return a.info.nq; })
      .def_prop_ro("nv", [](const ArmHandle& a) { return a.info.nv; })
      .def_prop_ro("m", [](const ArmHandle& a) { return a.info.m; });
  m.def(
      "arm",
      [](const std::string& serialized, int frame_id, const std::vector<int>& rows) {
        auto arm = sf::make_arm(serialized, frame_id, rows);
        return ArmHandle{arm, sf::arm_info(*arm)};
      },
      "model"_a, "frame_id"_a, "rows"_a);

  nb::class_<SurfaceHandle>(m, "Surface")
      .def("normal",
           [](const SurfaceHandle& s, const Vec& X) {
             Mat N;
             s.ptr->normal(X, N);
             return N;
           })
      .def("distance",
           [](const SurfaceHandle& s, const Vec& X) {
             Vec d;
             s.ptr->distance(X, d);
             return d;
           })
      .def("tangent_projector",
           [](const SurfaceHandle& s, const Vec& X) {
             Mat Q;
             s.ptr->tangent_projector(X, Q);
             return Q;
           })
      .def("constraint_terms",
           [](const SurfaceHandle& s, const Vec& X, const Vec& Xdot, const Mat& J, const Vec& Jdq) {
             Vec d, drift;
             Mat Jphi;
             s.ptr->constraint_terms(X, Xdot, J, Jdq, d, Jphi, drift);
             return std::make_tuple(d, Jphi, drift);
           })
      .def_prop_ro("dim", [](const SurfaceHandle& s) { return s.ptr->dim; })
      .def_prop_ro("r", [](const SurfaceHandle& s) { return s.ptr->r; });
  m.def(
      "plane", [](const Vec& point, const Vec& normal) { return SurfaceHandle{std::make_shared<sf::Plane>(point, normal)}; },
      "point"_a, "normal"_a);
  m.def(
      "round",
      [](const Vec& center, const Vec& axis, double radius, double side, bool cylinder) {
        return SurfaceHandle{std::make_shared<sf::Round>(center, axis, radius, side, cylinder)};
      },
      "center"_a, "axis"_a, "radius"_a, "side"_a, "cylinder"_a);
  m.def(
      "py_surface",
      [](nb::object surface, int dim, int r) { return SurfaceHandle{std::make_shared<PySurface>(surface, dim, r)}; },
      "surface"_a, "dim"_a, "r"_a);

  nb::class_<PathHandle>(m, "Path").def("__call__", [](const PathHandle& p, double t) {
    Vec X, Xd, Xdd;
    p.ptr->sample(t, X, Xd, Xdd);
    return std::make_tuple(X, Xd, Xdd);
  });
  m.def(
      "sinusoidal_path",
      [](const Vec& c, const Vec& d, double a, double w, double ph) {
        return PathHandle{std::make_shared<sf::SinusoidalPath>(c, d, a, w, ph)};
      },
      "center"_a, "direction"_a, "amplitude"_a, "omega"_a, "phase"_a);
  m.def(
      "circle_path",
      [](const Vec& c, double radius, const Vec& e1, const Vec& e2, double w, double ph, bool has_sweep, double sweep) {
        return PathHandle{std::make_shared<sf::CirclePath>(c, radius, e1, e2, w, ph, has_sweep, sweep)};
      },
      "center"_a, "radius"_a, "e1"_a, "e2"_a, "omega"_a, "phase"_a, "has_sweep"_a, "sweep"_a);
  m.def(
      "projected_path",
      [](const PathHandle& p, const SurfaceHandle& s) {
        return PathHandle{std::make_shared<sf::ProjectedPath>(p.ptr, s.ptr)};
      },
      "path"_a, "surface"_a);
  m.def("py_path", [](nb::object f) { return PathHandle{std::make_shared<PyPath>(f)}; }, "path"_a);

  nb::class_<ForceHandle>(m, "Force").def("__call__", [](const ForceHandle& f, double t) {
    Vec lam;
    f.ptr->sample(t, lam);
    return lam;
  });
  m.def(
      "sinusoidal_force",
      [](double mean, double amp, double w) { return ForceHandle{std::make_shared<sf::SinusoidalForce>(mean, amp, w)}; },
      "mean"_a, "amplitude"_a, "omega"_a);
  m.def("py_force", [](nb::object f) { return ForceHandle{std::make_shared<PyForce>(f)}; }, "force"_a);

  nb::class_<ReferenceHandle>(m, "Reference").def("sample", [](const ReferenceHandle& r, double t) {
    sf::Desired d;
    r.ptr->sample(t, d);
    return std::make_tuple(d.X, d.Xd, d.Xdd, d.force);
  });
  m.def(
      "reference",
      [](const PathHandle& p, const ForceHandle& f) { return ReferenceHandle{std::make_shared<sf::Reference>(p.ptr, f.ptr)}; },
      "path"_a, "force"_a);

  nb::class_<ControllerHandle>(m, "Controller")
      .def_prop_ro("n_states", [](const ControllerHandle& c) { return c.ptr->n_states(); })
      .def_prop_ro("is_python", [](const ControllerHandle& c) { return c.python; })
      .def("reset",
           [](ControllerHandle& c, double t0, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force,
              const Mat& R, const Vec& omega) {
             Vec z0;
             const Vec R9 = rot9(R);
             const sf::Measurement y{t0, q, v, X, Xdot, force, R9, omega};
             c.ptr->reset(t0, y, z0);
             return z0;
           },
           "t0"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "R"_a = Mat(), "omega"_a = Vec())
      // Position-only overloads first: a call without R and omega converts no default arguments
      // (the torque called from Python is timed by the benchmark).
      .def("torque",
           [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force) {
             Vec tau;
             const Vec none;
             const sf::Measurement y{t, q, v, X, Xdot, force, none, none};
             c.ptr->torque(t, z, y, tau);
             return tau;
           },
           "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a)
      .def("state_derivative",
           [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force) {
             Vec zdot;
             const Vec none;
             const sf::Measurement y{t, q, v, X, Xdot, force, none, none};
             c.ptr->state_derivative(t, z, y, zdot);
             return zdot;
           },
           "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a)
      .def("torque",
           [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force,
              const Mat& R, const Vec& omega) {
             Vec tau;
             const Vec R9 = rot9(R);
             const sf::Measurement y{t, q, v, X, Xdot, force, R9, omega};
             c.ptr->torque(t, z, y, tau);
             return tau;
           },
           "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "R"_a, "omega"_a)
      .def("state_derivative",
           [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force,
              const Mat& R, const Vec& omega) {
             Vec zdot;
             const Vec R9 = rot9(R);
             const sf::Measurement y{t, q, v, X, Xdot, force, R9, omega};
             c.ptr->state_derivative(t, z, y, zdot);
             return zdot;
           },
           "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "R"_a, "omega"_a)
      .def("nominal_reference",
           [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force,
              const Mat& R, const Vec& omega) {
             auto* pd = &sliding_pd(c, "nominal_reference");
             Vec qdot_r;
             const Vec R9 = rot9(R);
             const sf::Measurement y{t, q, v, X, Xdot, force, R9, omega};
             pd->nominal_reference(t, z, y, qdot_r);
             return qdot_r;
           },
           "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "R"_a = Mat(), "omega"_a = Vec())
      .def("pieces",
           [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force,
              const Mat& R, const Vec& omega) {
             auto* pd = &sliding_pd(c, "pieces");
             sf::SlidingPD::Pieces P;
             const Vec R9 = rot9(R);
             const sf::Measurement y{t, q, v, X, Xdot, force, R9, omega};
             pd->pieces(t, z, y, P);
             nb::dict d;
             d["S_p"] = P.S_p;
             d["S_dp"] = P.S_dp;
             d["S_qp"] = P.S_qp;
             d["dX"] = P.dX;
             d["Q_X"] = P.Q_X;
             d["qdot_r"] = P.qdot_r;
             d["Jh"] = P.Jh;
             d["Jphi"] = P.Jphi;
             d["S_qf"] = P.S_qf;
             d["S_vf"] = P.S_vf;
             d["tau"] = P.tau;
             d["zdot"] = P.zdot;
             if (pd->k() > 0) {
               d["e_o"] = P.e_o;
               d["S_o"] = P.S_o;
               d["S_do"] = P.S_do;
               d["S_qo"] = P.S_qo;
               d["omega_d"] = P.omega_d;
               d["R_d"] = P.R_d;
               d["T"] = P.T;
             }
             return d;
           },
           "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "R"_a = Mat(), "omega"_a = Vec(),
           "Every intermediate quantity of eqs. 9-19 (and of the orientation channel) at one state (the compiled law only).")
      .def("orientation_target",
           [](ControllerHandle& c, double t) {
             auto* pd = dynamic_cast<sf::SlidingPD*>(c.ptr.get());
             if (pd == nullptr || pd->k() == 0) throw std::invalid_argument("orientation_target: no orientation channel");
             Mat R_d;
             Vec w;
             pd->orientation_target(t, R_d, w);
             return std::make_tuple(R_d, w);
           },
           "t"_a, "(R_d or the tool axis a_d as (3, 1), omega_d [rad/s, world]) of the orientation channel at t.")
      .def_prop_ro("S_o0",
                   [](const ControllerHandle& c) {
                     auto* pd = &sliding_pd(c, "S_o0");
                     return Vec(pd->S_o0());
                   })
      .def("restore",
           [](ControllerHandle& c, double t0, const Vec& S_p0, const Vec& posture, const Vec& S_o0) {
             auto* pd = &sliding_pd(c, "restore");
             const Vec So = S_o0.size() == 0 ? Vec::Zero(pd->k()) : S_o0;
             if (S_p0.size() != pd->m() || posture.size() != pd->posture().size() || So.size() != pd->k())
               throw std::invalid_argument("restore: S_p0, posture or S_o0 of the wrong size");
             pd->restore(t0, S_p0, posture, So);
           },
           "t0"_a, "S_p0"_a, "posture"_a, "S_o0"_a = Vec(), "Set what reset() stores (t0, S_p(t0), the posture, S_o(t0)).")
      .def_prop_ro("S_p0",
                   [](const ControllerHandle& c) {
                     auto* pd = &sliding_pd(c, "S_p0");
                     return Vec(pd->S_p0());
                   })
      .def_prop_ro("posture",
                   [](const ControllerHandle& c) {
                     auto* pd = &sliding_pd(c, "posture");
                     return Vec(pd->posture());
                   })
      .def("time_law",
           [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force,
              int repeats, const Mat& R, const Vec& omega) {
             const Vec R9 = rot9(R);
             const sf::Measurement y{t, q, v, X, Xdot, force, R9, omega};
             if (c.python) return sf::time_law(*c.ptr, t, z, y, repeats);
             nb::gil_scoped_release release;
             return sf::time_law(*c.ptr, t, z, y, repeats);
           },
           "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "repeats"_a = 10000, "R"_a = Mat(), "omega"_a = Vec(),
           "Seconds per call of torque + state_derivative inside the engine.");
  m.def(
      "sliding_pd",
      [](const ArmHandle& estimate, const Mat& premultiply, const SurfaceHandle& surface, const ReferenceHandle& ref,
         double alpha, const Mat& Kd, double eta, double gamma_p, double gamma_F, double beta, double kappa_p,
         double kappa_f, double mu, const std::string& switching, double eps_p, double eps_f, const std::string& reading,
         bool tangent_projection, double damping, double null_damping, double posture_gain, nb::object posture,
         nb::object jacobian, nb::object orientation) {
        sf::SlidingPDGains g;
        if (!orientation.is_none()) {
          // (mode, target, alpha_o, gamma_o, kappa_o, eps_o, tool_axis, R_fixed, tilt, tilt_axis, fd_step)
          nb::tuple o = nb::cast<nb::tuple>(orientation);
          if (o.size() != 11) throw std::invalid_argument("orientation: a tuple of 11 entries");
          auto& og = g.orientation;
          const std::string mode = nb::cast<std::string>(o[0]), target = nb::cast<std::string>(o[1]);
          if (mode == "full")
            og.mode = sf::OrientationMode::Full;
          else if (mode == "axis")
            og.mode = sf::OrientationMode::Axis;
          else if (mode != "off")
            throw std::invalid_argument("unknown orientation task '" + mode + "'; choose 'off', 'full' or 'axis'");
          if (target == "fixed")
            og.target = sf::OrientationTarget::Fixed;
          else if (target == "surface")
            og.target = sf::OrientationTarget::Surface;
          else if (target == "path")
            og.target = sf::OrientationTarget::Path;
          else
            throw std::invalid_argument("unknown orientation target '" + target + "'; choose 'fixed', 'surface' or 'path'");
          og.alpha_o = nb::cast<double>(o[2]);
          og.gamma_o = nb::cast<double>(o[3]);
          og.kappa_o = nb::cast<double>(o[4]);
          og.eps_o = nb::cast<double>(o[5]);
          og.tool_axis = nb::cast<int>(o[6]);
          og.R_fixed = nb::cast<Mat>(o[7]);
          og.tilt = nb::cast<double>(o[8]);
          og.tilt_axis = nb::cast<Vec>(o[9]);
          og.fd_step = nb::cast<double>(o[10]);
        }
        g.alpha = alpha;
        g.Kd = Kd;
        g.eta = eta;
        g.gamma_p = gamma_p;
        g.gamma_F = gamma_F;
        g.beta = beta;
        g.kappa_p = kappa_p;
        g.kappa_f = kappa_f;
        g.mu = mu;
        g.switching = parse_switching(switching);
        g.eps_p = eps_p;
        g.eps_f = eps_f;
        if (reading != "task" && reading != "joint")
          throw std::invalid_argument("unknown reading '" + reading + "' of eq. 15; choose 'task' or 'joint'");
        g.task_reading = reading == "task";
        g.tangent_projection = tangent_projection;
        g.damping = damping;
        g.null_damping = null_damping;
        g.posture_gain = posture_gain;
        if (!posture.is_none()) {
          g.fixed_posture = true;
          g.posture = nb::cast<Vec>(posture);
        }
        sf::SlidingPD::JacobianFn jac;
        if (!jacobian.is_none()) {
          auto holder = std::shared_ptr<nb::object>(new nb::object(jacobian), [](nb::object* o) {
            nb::gil_scoped_acquire gil;
            delete o;
          });
          jac = [holder](const sf::CRef& q, Mat& J) { with_gil([&] { J = nb::cast<Mat>((*holder)(np_vec(q))); }); };
        }
        return ControllerHandle{
            std::make_shared<sf::SlidingPD>(estimate.arm, premultiply, surface.ptr, ref.ptr, g, jac), !jacobian.is_none()};
      },
      "estimate"_a, "premultiply"_a, "surface"_a, "reference"_a, "alpha"_a, "Kd"_a, "eta"_a, "gamma_p"_a, "gamma_F"_a,
      "beta"_a, "kappa_p"_a, "kappa_f"_a, "mu"_a, "switching"_a, "eps_p"_a, "eps_f"_a, "reading"_a,
      "tangent_projection"_a, "damping"_a, "null_damping"_a, "posture_gain"_a, "posture"_a.none() = nb::none(),
      "jacobian"_a.none() = nb::none(), "orientation"_a.none() = nb::none());
  m.def(
      "py_controller",
      [](nb::object adapter, int n_states, bool orientation) {
        return ControllerHandle{std::make_shared<PyController>(adapter, n_states, orientation), true};
      },
      "adapter"_a, "n_states"_a, "orientation"_a = false);

  m.def("constraint_projector", &sf::constraint_projector, "J"_a, "Q = I − Jᵀ(J Jᵀ)⁻¹ J (eq. 6).");

  nb::class_<PlantHandle>(m, "Plant")
      .def_prop_ro("baumgarte", [](const PlantHandle& p) { return p.plant.baumgarte; })
      .def("evaluate",
           [](PlantHandle& p, const Vec& q, const Vec& v, const Vec& tau) {
             check_state(p.plant, q, v);
             auto& ps = p.get();
             Vec a, lam;
             ps.orientation = true;  // the dict gives R and omega too
             ps.terms(q, v);
             ps.solve(tau, a, lam);
             nb::dict d;
             d["a"] = a;
             d["lam"] = lam;
             d["X"] = ps.X;
             d["Xdot"] = ps.Xdot;
             d["J"] = ps.J;
             d["Jdot_qdot"] = ps.Jdq;
             d["dist"] = ps.dist;
             d["Jphi"] = ps.Jphi;
             d["gamma"] = ps.gamma;
             d["R"] = Mat(Eigen::Map<const Mat>(ps.R.data(), 3, 3));
             d["omega"] = ps.omega;
             return d;
           },
           "q"_a, "v"_a, "tau"_a, "Plant terms and (q̈, λ) at (q, v) under tau.")
      .def("step_evaluate",
           [](PlantHandle& p, ControllerHandle& c, double t, const Vec& q, const Vec& v, sf::CRef z,
              nb::object tau_hold, sf::CRef force_prev) {
             check_state(p.plant, q, v);
             sf::Evaluation e;
             if (tau_hold.is_none()) {
               sf::evaluate(p.get(), *c.ptr, t, q, v, z, nullptr, force_prev, e);
             } else {
               const Vec hold = nb::cast<Vec>(tau_hold);
               sf::evaluate(p.get(), *c.ptr, t, q, v, z, &hold, force_prev, e);
             }
             const auto& ps = *p.state;
             return std::make_tuple(e.a, e.zdot, e.tau, e.lam, ps.X, ps.Xdot, ps.dist);
           },
           "controller"_a, "t"_a, "q"_a, "v"_a, "z"_a, "tau_hold"_a.none(), "force_prev"_a,
           "(q̈, ż, τ, λ, X, Ẋ, d) at one state (for integrators driven from Python).")
      .def("check_dynamics",
           [](PlantHandle& p, const Vec& q, const Vec& v) {
             check_state(p.plant, q, v);
             const sf::DynamicsCheck c = p.get().data().check_dynamics(q, v);
             nb::dict d;
             d["one_dof_joints"] = c.one_dof_joints;
             d["H"] = std::make_pair(c.H, c.H_pinocchio);
             d["nle"] = std::make_pair(c.nle, c.nle_pinocchio);
             d["J6"] = std::make_pair(c.J6, c.J6_pinocchio);
             d["acc"] = std::make_pair(c.acc, c.acc_pinocchio);
             d["position"] = std::make_pair(c.pos, c.pos_pinocchio);
             return d;
           },
           "q"_a, "v"_a,
           "The plant's terms (H, C q̇ + g, frame position, 6-row Jacobian, classical acceleration at q̈ = 0) "
           "as the engine computes them and by Pinocchio's algorithms: {name: (engine, pinocchio)}.")
      .def("time_evaluation",
           [](PlantHandle& p, const Vec& q, const Vec& v, const Vec& tau, int repeats) {
             check_state(p.plant, q, v);
             nb::gil_scoped_release release;
             sf::PlantState ps(p.plant);  // timed with its own workspace
             Vec a, lam;
             double sink = 0.0;
             const auto start = std::chrono::steady_clock::now();
             for (int k = 0; k < repeats; ++k) {
               ps.terms(q, v);
               ps.solve(tau, a, lam);
               sink += a[0];
             }
             const auto stop = std::chrono::steady_clock::now();
             (void)sink;
             return std::chrono::duration<double>(stop - start).count() / repeats;
           },
           "q"_a, "v"_a, "tau"_a, "repeats"_a = 10000)
      .def("time_raw_pinocchio",
           [](PlantHandle& p, const Vec& q, const Vec& v, const Vec& tau, int repeats) {
             check_state(p.plant, q, v);
             auto& ps = p.get();
             ps.terms(q, v);
             const Mat Jphi = ps.Jphi;
             const Vec gamma = ps.gamma;
             nb::gil_scoped_release release;
             return sf::time_raw_plant(*p.plant.arm, q, v, tau, Jphi, gamma, repeats);
           },
           "q"_a, "v"_a, "tau"_a, "repeats"_a = 10000,
           "Seconds per computeAllTerms + frame terms + constrained forwardDynamics, straight in Pinocchio.")
      .def("time_raw_jacobian",
           [](PlantHandle& p, const Vec& q, int repeats) {
             check_state(p.plant, q, Vec::Zero(sf::arm_info(*p.plant.arm).nv));
             nb::gil_scoped_release release;
             return sf::time_raw_jacobian(*p.plant.arm, q, repeats);
           },
           "q"_a, "repeats"_a = 10000, "Seconds per computeFrameJacobian (the law's Pinocchio call), straight in Pinocchio.");
  m.def(
      "plant",
      [](const ArmHandle& arm, const SurfaceHandle& surface, double baumgarte, const Vec& viscous, const Vec& coulomb,
         double coulomb_width, const Vec& effort, bool compliant, double stiffness, double damping) {
        if (surface.ptr->dim != arm.info.m) throw std::invalid_argument("the surface's dimension differs from the task's");
        sf::Plant p{arm.arm, surface.ptr, baumgarte};
        p.viscous = viscous;
        p.coulomb = coulomb;
        p.coulomb_width = coulomb_width;
        p.effort = effort;
        p.compliant = compliant;
        p.stiffness = stiffness;
        p.contact_damping = damping;
        sf::PlantState check(p);  // validates the sizes and values
        return PlantHandle{p, nullptr};
      },
      "arm"_a, "surface"_a, "baumgarte"_a, nb::kw_only(), "viscous"_a = Vec(), "coulomb"_a = Vec(),
      "coulomb_width"_a = 0.0, "effort"_a = Vec(), "compliant"_a = false, "stiffness"_a = 0.0, "damping"_a = 0.0,
      "The plant: rigid contact (KKT + Baumgarte) or compliant (lambda = max(0, -k phi - d phidot)); joint friction "
      "viscous qd + coulomb tanh(qd / coulomb_width); torque saturation at effort (empty vectors: none).");

  nb::class_<sf::SensorConfig>(m, "SensorConfig", "The sensor in front of the sampled controller (engine.hpp).")
      .def(nb::init<>())
      .def_rw("force_noise", &sf::SensorConfig::force_noise)
      .def_rw("force_bias", &sf::SensorConfig::force_bias)
      .def_rw("force_filter", &sf::SensorConfig::force_filter)
      .def_rw("force_cutoff", &sf::SensorConfig::force_cutoff)
      .def_rw("force_every", &sf::SensorConfig::force_every)
      .def_rw("encoder_resolution", &sf::SensorConfig::encoder_resolution)
      .def_rw("velocity_difference", &sf::SensorConfig::velocity_difference)
      .def_rw("velocity_cutoff", &sf::SensorConfig::velocity_cutoff)
      .def_rw("measurement_delay", &sf::SensorConfig::measurement_delay)
      .def_rw("actuation_delay", &sf::SensorConfig::actuation_delay)
      .def_rw("seed", &sf::SensorConfig::seed)
      .def_prop_ro("active", &sf::SensorConfig::active);

  m.def(
      "run",
      [](const PlantHandle& plant, ControllerHandle& ctrl, const ReferenceHandle& ref, const Vec& q0, const Vec& v0,
         bool sampled, int sps, double period, double dt, int spo, long n_steps, double t0,
         const std::string& integrator, double vmax, double dmax, double ctol, const sf::SensorConfig& sensor,
         nb::object observer) {
        check_state(plant.plant, q0, v0);
        sf::RunConfig cfg = make_config(sampled, sps, period, dt, spo, n_steps, t0, integrator, vmax, dmax, ctol);
        cfg.sensor = sensor;
        sf::RunLog log;
        sf::Observer obs;
        if (!observer.is_none()) {
          obs = [observer](double t, const Vec& q, const Vec& lam, const Vec& X) {
            with_gil([&] { observer(t, np_vec(q), np_vec(lam), np_vec(X)); });
          };
        }
        // Python's signal handlers run only when the loop asks: Ctrl-C (KeyboardInterrupt) or a
        // SIGTERM handler that raises stops the run with its log; the exception is cleared here
        // and the Python side raises SimulationInterrupted with the partial result.
        const sf::InterruptCheck interrupted = [] {
          nb::gil_scoped_acquire gil;
          if (PyErr_CheckSignals() == 0) return false;
          PyErr_Clear();
          return true;
        };
        {
          nb::gil_scoped_release release;
          sf::run(plant.plant, *ctrl.ptr, *ref.ptr, q0, v0, cfg, log, observer.is_none() ? nullptr : &obs, &interrupted);
        }
        return log_to_dict(log);
      },
      "plant"_a, "controller"_a, "reference"_a, "q0"_a, "v0"_a, nb::kw_only(), RUN_CONFIG_ARGS, "observer"_a.none() = nb::none(),
      "One whole run, GIL released (Python callbacks take it). Returns a dict of arrays (N rows).");

  m.def(
      "run_batch",
      [](const std::vector<std::tuple<PlantHandle, ControllerHandle, ReferenceHandle, Vec, Vec>>& runs, bool sampled,
         int sps, double period, double dt, int spo, long n_steps, double t0, const std::string& integrator, double vmax,
         double dmax, double ctol, const sf::SensorConfig& sensor, int threads) {
        sf::RunConfig cfg = make_config(sampled, sps, period, dt, spo, n_steps, t0, integrator, vmax, dmax, ctol);
        cfg.sensor = sensor;
        std::vector<sf::RunSpec> specs;
        specs.reserve(runs.size());
        for (const auto& r : runs) {
          check_state(std::get<0>(r).plant, std::get<3>(r), std::get<4>(r));
          specs.push_back(sf::RunSpec{std::get<0>(r).plant, std::get<1>(r).ptr, std::get<2>(r).ptr, std::get<3>(r),
                                      std::get<4>(r), cfg});
        }
        std::vector<sf::RunLog> logs;
        {
          nb::gil_scoped_release release;
          sf::run_batch(specs, logs, threads);
        }
        nb::list out;
        for (auto& L : logs) out.append(log_to_dict(L));
        return out;
      },
      "runs"_a, nb::kw_only(), RUN_CONFIG_ARGS, "threads"_a = 1,
      "B runs (plant, controller, reference, q0, v0) on `threads` threads; each run clones its controller.");
}
