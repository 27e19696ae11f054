// The compiled classical baselines (computed_torque, hybrid, impedance, first_order_smc,
// joint_sliding_pid): their gains (filled by field name from Python, every default in the law's
// header) and factories, their pieces by name, the joint sliding PID's inverse kinematics.
#include "bind.hpp"
#include "computed_torque.hpp"
#include "first_order_smc.hpp"
#include "hybrid.hpp"
#include "impedance.hpp"
#include "joint_sliding_pid.hpp"

namespace sf::py {

namespace {

// A baseline's factory `name`(estimate, premultiply, surface, reference, gains, jacobian=None): J-hat's
// source is (I + Delta) (empty: the estimate's own J) or a Python jacobian(q) called back.
template <class Law, class Gains>
void def_factory(nb::module_& m, const char* name, const char* estimate, const char* doc) {
  m.def(
      name,
      [](const ArmHandle& est, const Mat& pre, const SurfaceHandle& s, const ReferenceHandle& ref, const Gains& g,
         nb::object jac) {
        return ControllerHandle{
            std::make_shared<Law>(est.arm, sf::JacobianSource{pre, python_jacobian(jac)}, s.ptr, ref.ptr, g),
            !jac.is_none()};
      },
      nb::arg(estimate), "premultiply"_a, "surface"_a, "reference"_a, "gains"_a, "jacobian"_a.none() = nb::none(), doc);
}

sf::Baseline& baseline_of(const ControllerHandle& c) {
  auto* b = dynamic_cast<sf::Baseline*>(c.ptr.get());
  if (b == nullptr) throw std::invalid_argument("not a compiled baseline controller");
  return *b;
}

sf::JointSlidingPID& joint_sliding_pid_of(const ControllerHandle& c) {
  auto* b = dynamic_cast<sf::JointSlidingPID*>(c.ptr.get());
  if (b == nullptr) throw std::invalid_argument("not the compiled joint sliding PID");
  return *b;
}

}  // namespace

void bind_baselines(nb::module_& m) {
  nb::exception<sf::UnreachableTarget>(m, "UnreachableTargetError", PyExc_ValueError);

  nb::class_<sf::ComputedTorqueGains>(m, "ComputedTorqueGains", "The computed-torque baseline's gains (computed_torque.hpp).")
      .def(nb::init<>())
      .def_rw("Kp", &sf::ComputedTorqueGains::Kp)
      .def_rw("Kv", &sf::ComputedTorqueGains::Kv)
      .def_rw("KI", &sf::ComputedTorqueGains::KI)
      .def_rw("damping", &sf::ComputedTorqueGains::damping);
  m.def(
      "computed_torque",
      [](const ArmHandle& model, const SurfaceHandle& s, const ReferenceHandle& ref, const sf::ComputedTorqueGains& g,
         const Mat& premultiply) {
        return ControllerHandle{std::make_shared<sf::ComputedTorque>(model.arm, premultiply, s.ptr, ref.ptr, g)};
      },
      "model"_a, "surface"_a, "reference"_a, "gains"_a, "premultiply"_a = Mat(),
      "The compiled constrained computed torque on the model's H, C, g and J-hat ((I + Delta) J and "
      "(I + Delta) Jdot qdot with a premultiplier).");

  nb::class_<sf::HybridGains>(m, "HybridGains", "The hybrid position/force baseline's gains (hybrid.hpp).")
      .def(nb::init<>())
      .def_rw("Kp", &sf::HybridGains::Kp)
      .def_rw("Kv", &sf::HybridGains::Kv)
      .def_rw("Ki", &sf::HybridGains::Ki)
      .def_rw("KF", &sf::HybridGains::KF)
      .def_rw("gravity_compensation", &sf::HybridGains::gravity_compensation);
  def_factory<sf::Hybrid, sf::HybridGains>(m, "hybrid", "estimate",
      "The compiled Raibert-Craig hybrid control on J-hat ((I + Delta) J with a premultiplier).");

  nb::class_<sf::ImpedanceGains>(m, "ImpedanceGains", "The impedance baseline's gains (impedance.hpp).")
      .def(nb::init<>())
      .def_rw("stiffness", &sf::ImpedanceGains::stiffness)
      .def_rw("damping", &sf::ImpedanceGains::damping)
      .def_rw("gravity_compensation", &sf::ImpedanceGains::gravity_compensation);
  def_factory<sf::Impedance, sf::ImpedanceGains>(m, "impedance", "estimate",
      "The compiled Cartesian impedance control on J-hat ((I + Delta) J with a premultiplier).");

  nb::enum_<sf::SwitchingSpace>(m, "SwitchingSpace", "Where the first-order sliding mode switches: tangent or joint.")
      .value("tangent", sf::SwitchingSpace::Tangent)
      .value("joint", sf::SwitchingSpace::Joint);
  nb::class_<sf::FirstOrderSMCGains>(m, "FirstOrderSMCGains", "The first-order sliding mode's gains (first_order_smc.hpp).")
      .def(nb::init<>())
      .def_rw("alpha", &sf::FirstOrderSMCGains::alpha)
      .def_rw("Kd", &sf::FirstOrderSMCGains::Kd)
      .def_rw("Ks", &sf::FirstOrderSMCGains::Ks)
      .def_rw("eta", &sf::FirstOrderSMCGains::eta)
      .def_rw("beta", &sf::FirstOrderSMCGains::beta)
      .def_rw("switching_space", &sf::FirstOrderSMCGains::switching_space)
      .def_rw("gravity_compensation", &sf::FirstOrderSMCGains::gravity_compensation)
      .def_rw("damping", &sf::FirstOrderSMCGains::damping);
  def_factory<sf::FirstOrderSMC, sf::FirstOrderSMCGains>(m, "first_order_smc", "estimate",
      "The compiled first-order sliding mode on J-hat ((I + Delta) J with a premultiplier).");

  nb::class_<sf::JointSlidingPIDGains>(m, "JointSlidingPIDGains", "The joint sliding PID's gains (joint_sliding_pid.hpp).")
      .def(nb::init<>())
      .def_rw("alpha", &sf::JointSlidingPIDGains::alpha)
      .def_rw("Kd", &sf::JointSlidingPIDGains::Kd)
      .def_rw("eta", &sf::JointSlidingPIDGains::eta)
      .def_rw("gamma_p", &sf::JointSlidingPIDGains::gamma_p)
      .def_rw("gamma_F", &sf::JointSlidingPIDGains::gamma_F)
      .def_rw("beta", &sf::JointSlidingPIDGains::beta)
      .def_rw("kappa_p", &sf::JointSlidingPIDGains::kappa_p)
      .def_rw("kappa_f", &sf::JointSlidingPIDGains::kappa_f)
      .def_rw("mu", &sf::JointSlidingPIDGains::mu)
      .def_rw("switching", &sf::JointSlidingPIDGains::switching)
      .def_rw("eps_p", &sf::JointSlidingPIDGains::eps_p)
      .def_rw("eps_f", &sf::JointSlidingPIDGains::eps_f)
      .def_rw("ik_tol", &sf::JointSlidingPIDGains::ik_tol)
      .def_rw("damping", &sf::JointSlidingPIDGains::damping)
      .def_rw("ik_damping", &sf::JointSlidingPIDGains::ik_damping)
      .def_rw("ik_max_iter", &sf::JointSlidingPIDGains::ik_max_iter);
  def_factory<sf::JointSlidingPID, sf::JointSlidingPIDGains>(m, "joint_sliding_pid", "model",
      "The compiled joint sliding PID, q_d from the IK of the model (J-hat = (I + Delta) J with a premultiplier).");
  m.def(
      "joint_sliding_pid_desired",
      [](const ControllerHandle& c, double t) {
        auto& law = joint_sliding_pid_of(c);
        Vec q_d, qdot_d, qddot_d;
        law.desired_joint(t, q_d, qdot_d);
        law.desired_acceleration(t, qddot_d);
        return nb::make_tuple(q_d, qdot_d, qddot_d);
      },
      "law"_a, "t"_a, "(q_d, qdot_d, qddot_d) at t from the law's inverse kinematics (warm-started, cached).");
  m.def(
      "joint_sliding_pid_ik_count",
      [](const ControllerHandle& c) {
        const auto& n = joint_sliding_pid_of(c).count();
        return nb::make_tuple(n.solves.load(), n.iterations.load(), 1e-9 * static_cast<double>(n.nanoseconds.load()),
                              joint_sliding_pid_of(c).ik_residual());
      },
      "law"_a, "(solves, Newton iterations, seconds, last residual [m]) of the inverse kinematics since the last reset.");

  m.def(
      "baseline_pieces",
      [](const ControllerHandle& c, double t, sf::CRef z, sf::CRef q, sf::CRef v, sf::CRef X, sf::CRef Xdot,
         sf::CRef force) {
        const Vec none;
        const sf::Measurement y{t, q, v, X, Xdot, force, none, none};
        sf::BaselinePieces P;
        baseline_of(c).pieces(t, z, y, P);
        nb::dict d;
        for (const auto& [name, value] : P.vectors) d[name.c_str()] = value;
        for (const auto& [name, value] : P.matrices) d[name.c_str()] = value;
        return d;
      },
      "law"_a, "t"_a, "z"_a, "q"_a, "v"_a, "X"_a, "Xdot"_a, "force"_a,
      "A compiled baseline's intermediate quantities at one state, by name.");
}

}  // namespace sf::py
