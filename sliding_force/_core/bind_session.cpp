// A closed loop kept between calls (sf::Loop): started at construction, advanced in chunks with the
// GIL released, inspected and changed in between (sliding_force.sim.session.Session).
#include "bind_loop.hpp"
#include "phases.hpp"

#include <algorithm>

namespace sf::py {

namespace {

// The loop and what it runs, so that the handles it was built from may go.
struct SessionHandle {
  std::unique_ptr<sf::Loop> loop;
};

sf::Loop& running(SessionHandle& s) {
  if (!s.loop) throw std::logic_error("the session has no loop");
  return *s.loop;
}

}  // namespace

void bind_session(nb::module_& m) {
  nb::class_<SessionHandle>(m, "Session",
                            "The closed loop kept between calls: advance(n) continues exactly where it stopped.")
      .def(
          "__init__",
          [](SessionHandle* self, const PlantHandle& plant, ControllerHandle& ctrl, const ReferenceHandle& ref,
             const Vec& q0, const Vec& v0, const sf::RunConfig& cfg, nb::object observer) {
            check_state(plant.plant, q0, v0);
            cfg.validate();
            new (self) SessionHandle{std::make_unique<sf::Loop>(plant.plant, ctrl.ptr, ref.ptr, cfg)};
            sf::Observer obs;
            if (!observer.is_none()) {
              obs = [observer](double t, const Vec& q, const Vec& lam, const Vec& X) {
                with_gil([&] { observer(t, np_vec(q), np_vec(lam), np_vec(X)); });
              };
            }
            nb::gil_scoped_release release;
            self->loop->start(q0, v0, observer.is_none() ? nullptr : &obs);
          },
          "plant"_a, "controller"_a, "reference"_a, "q0"_a, "v0"_a, "config"_a, nb::kw_only(),
          "observer"_a.none() = nb::none(),
          "Start the loop at (q0, v0): the controller's reset, the first evaluation and log row.")
      .def(
          "advance",
          [](SessionHandle& s, long n, nb::object observer) {
            sf::Loop& loop = running(s);
            const sf::Observer obs = python_observer(observer);  // as in a whole run (bind_loop.hpp)
            const sf::InterruptCheck interrupted = python_interrupted;
            nb::gil_scoped_release release;
            return loop.advance(n, observer.is_none() ? nullptr : &obs, &interrupted);
          },
          "n_steps"_a, "observer"_a.none() = nb::none(),
          "Up to n_steps steps on (GIL released); returns the steps taken.")
      .def_prop_ro("k", [](SessionHandle& s) { return running(s).k(); })
      .def_prop_ro("t", [](SessionHandle& s) { return running(s).t(); })
      .def_prop_ro("n_steps", [](SessionHandle& s) { return running(s).config().n_steps; })
      .def_prop_ro("acceleration", [](SessionHandle& s) { return Vec(running(s).acceleration()); },
                   "q̈ at the current instant (its evaluation: the held or computed torque, a wrench acting).")
      .def_prop_ro("running", [](SessionHandle& s) { return running(s).running(); })
      .def_prop_ro("status",
                   [](SessionHandle& s) {
                     static const char* names[] = {"ok", "diverged", "numerical failure", "callback error",
                                                   "interrupted"};
                     return std::string(names[static_cast<int>(running(s).log().status)]);
                   })
      .def(
          "state",
          [](SessionHandle& s) {
            sf::Loop& l = running(s);
            const sf::Vec* parts[] = {&l.q(), &l.v(), &l.X(), &l.Xdot(), &l.lam(), &l.tau(), &l.z()};
            size_t n = 1;
            for (const sf::Vec* p : parts) n += static_cast<size_t>(p->size());
            auto* heap = new double[n];
            nb::capsule owner(heap, [](void* p) noexcept { delete[] static_cast<double*>(p); });
            double* out = heap;
            *out++ = l.t();
            for (const sf::Vec* p : parts) out = std::copy(p->data(), p->data() + p->size(), out);
            return nb::ndarray<nb::numpy, double, nb::ndim<1>>(heap, {n}, owner);
          },
          "(t, q, v, X, Xdot, lambda, tau, z) at the current instant, one after the other in one array.")
      .def(
          "log",
          [](SessionHandle& s) {
            sf::RunLog& own = running(s).log();
            sf::RunLog copy = own.copy_written();  // the loop keeps its rows
            own.callback_error.reset();  // a callback's exception goes to Python once (it may hold the session)
            return log_to_dict(copy);
          },
          "A copy of the log so far (the dict of engine.run); a callback's exception is in the first copy only.")
      .def(
          "set_controller", [](SessionHandle& s, ControllerHandle& c) { running(s).set_controller(c.ptr); },
          "controller"_a, "Another controller with as many states (a compiled law keeps the run's start).")
      .def(
          "set_gain",
          [](SessionHandle& s, const std::string& name, double value) {
            auto* pd = dynamic_cast<sf::SlidingPD*>(running(s).controller_ptr().get());
            if (auto* ph = dynamic_cast<sf::PhasedController*>(running(s).controller_ptr().get())) pd = &ph->law();
            if (pd == nullptr) return false;
            return pd->set_scalar_gain(name, value);
          },
          "name"_a, "value"_a, "One scalar gain of the running compiled law in place; False if it has none such.")
      .def(
          "set_reference",
          [](SessionHandle& s, const ReferenceHandle& r, bool law) {
            sf::Loop& l = running(s);
            l.set_reference(r.ptr);
            if (law) {
              auto* pd = dynamic_cast<sf::SlidingPD*>(l.controller_ptr().get());
              if (pd == nullptr) throw std::invalid_argument("set_reference(law=True): not the compiled law");
              pd->set_reference(r.ptr);
            }
          },
          "reference"_a, "law"_a = false, "The logged reference (and the compiled law's own with law=True).")
      .def(
          "set_sensor", [](SessionHandle& s, const sf::SensorConfig& c) { running(s).set_sensor(c); }, "sensor"_a)
      .def(
          "set_friction",
          [](SessionHandle& s, const Vec& viscous, const Vec& coulomb, double width) {
            running(s).set_friction(viscous, coulomb, width);
          },
          "viscous"_a, "coulomb"_a, "coulomb_width"_a)
      .def(
          "apply_wrench", [](SessionHandle& s, const Vec& w, long n) { running(s).apply_wrench(w, n); }, "wrench"_a,
          "n_steps"_a, "A wrench on the task frame for the next n_steps steps (tau_ext = J^T f [+ J_w^T n]).")
      .def(
          "refresh", [](SessionHandle& s) { running(s).refresh(); },
          "Evaluate the current instant again under the changes made since it was.");
}

}  // namespace sf::py
