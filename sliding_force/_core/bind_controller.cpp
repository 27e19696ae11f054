// Controllers: the handle's methods (the compiled law's pieces among them) and a controller written in
// Python. The compiled law's factory and its gains: bind_sliding_pd.cpp.
#include "bind.hpp"

namespace sf::py {

namespace {

// A controller written in Python. `adapter` (sliding_force.controllers.base._EngineAdapter) wraps the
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

// The handle's torque or state_derivative (`law`) at (t, z, y), with and without the tool rotation R
// and angular velocity omega in y. The position-only overload first: a call without R and omega
// converts no default arguments (the torque called from Python is timed by the benchmark).
using Evaluation = void (sf::Controller::*)(double, const sf::CRef&, const sf::Measurement&, Vec&);
template <Evaluation law>
void def_evaluation(nb::class_<ControllerHandle>& cls, const char* name) {
  cls.def(name,
          [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force) {
            Vec out;
            const Vec none;
            const sf::Measurement y{t, q, v, X, Xdot, force, none, none};
            (c.ptr.get()->*law)(t, z, y, out);
            return out;
          },
          "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a);
  cls.def(name,
          [](ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot, sf::CRef force,
             const Mat& R, const Vec& omega) {
            Vec out;
            const Vec R9 = rot9(R);
            const sf::Measurement y{t, q, v, X, Xdot, force, R9, omega};
            (c.ptr.get()->*law)(t, z, y, out);
            return out;
          },
          "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "R"_a, "omega"_a);
}

}  // namespace

void bind_controller(nb::module_& m) {
  nb::class_<ControllerHandle> cls(m, "Controller");
  cls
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
           "t0"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a, "R"_a = Mat(), "omega"_a = Vec());
  def_evaluation<&sf::Controller::torque>(cls, "torque");
  def_evaluation<&sf::Controller::state_derivative>(cls, "state_derivative");
  cls.def("nominal_reference",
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
                   });
  m.def(
      "py_controller",
      [](nb::object adapter, int n_states, bool orientation) {
        return ControllerHandle{std::make_shared<PyController>(adapter, n_states, orientation), true};
      },
      "adapter"_a, "n_states"_a, "orientation"_a = false);

  m.def("constraint_projector", &sf::constraint_projector, "J"_a, "Q = I − Jᵀ(J Jᵀ)⁻¹ J (eq. 6).");

}

}  // namespace sf::py
