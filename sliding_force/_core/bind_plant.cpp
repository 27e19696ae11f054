// The plant: rigid or compliant contact, friction, saturation; its terms and one evaluation.
#include "bind.hpp"


namespace sf::py {

void bind_plant(nb::module_& m) {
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
             d["planar"] = c.planar;
             d["H"] = std::make_pair(c.H, c.H_pinocchio);
             d["nle"] = std::make_pair(c.nle, c.nle_pinocchio);
             d["J6"] = std::make_pair(c.J6, c.J6_pinocchio);
             d["acc"] = std::make_pair(c.acc, c.acc_pinocchio);
             d["position"] = std::make_pair(c.pos, c.pos_pinocchio);
             d["rotation"] = std::make_pair(c.R, c.R_pinocchio);
             return d;
           },
           "q"_a, "v"_a,
           "The plant's terms (H, C q̇ + g, frame position and rotation, 6-row Jacobian, classical acceleration at "
           "q̈ = 0) "
           "as the engine computes them and by Pinocchio's algorithms: {name: (engine, pinocchio)}.");
  nb::class_<sf::PlantConfig>(m, "PlantConfig", "The plant's options (plant_state.hpp).")
      .def(nb::init<>())
      .def_rw("baumgarte", &sf::PlantConfig::baumgarte)
      .def_rw("viscous", &sf::PlantConfig::viscous)
      .def_rw("coulomb", &sf::PlantConfig::coulomb)
      .def_rw("coulomb_width", &sf::PlantConfig::coulomb_width)
      .def_rw("effort", &sf::PlantConfig::effort)
      .def_rw("compliant", &sf::PlantConfig::compliant)
      .def_rw("stiffness", &sf::PlantConfig::stiffness)
      .def_rw("damping", &sf::PlantConfig::damping)
      .def_rw("unilateral", &sf::PlantConfig::unilateral)
      .def_rw("restitution", &sf::PlantConfig::restitution)
      .def_rw("capture_velocity", &sf::PlantConfig::capture_velocity);
  m.def(
      "plant",
      [](const ArmHandle& arm, const SurfaceHandle& surface, const sf::PlantConfig& config) {
        if (surface.ptr->dim != arm.info.m) throw std::invalid_argument("the surface's dimension differs from the task's");
        sf::Plant p(arm.arm, surface.ptr, config);
        sf::PlantState check(p);  // validates the sizes and values
        return PlantHandle{p, nullptr};
      },
      "arm"_a, "surface"_a, "config"_a,
      "The plant: rigid contact (KKT + Baumgarte) or compliant (lambda = max(0, -k phi - d phidot)); joint friction "
      "viscous qd + coulomb tanh(qd / coulomb_width); torque saturation at effort (empty vectors: none).");
}

}  // namespace sf::py
