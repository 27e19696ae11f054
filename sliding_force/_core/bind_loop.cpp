// Whole runs: one (run) or a batch on threads (run_batch), and the run's log as numpy arrays.
#include "bind_loop.hpp"

namespace sf::py {

// The column as a numpy array that owns it (no copy; a log column's block goes back to the pool
// when the array is dropped).
template <class Column>
static nb::object to_numpy(Column&& v, std::vector<size_t> shape) {
  auto* heap = new Column(std::move(v));
  nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<Column*>(p); });
  return nb::cast(nb::ndarray<nb::numpy, double>(heap->data(), shape.size(), shape.data(), owner));
}

sf::Observer python_observer(nb::object observer) {
  if (observer.is_none()) return {};
  return [observer](double t, const Vec& q, const Vec& lam, const Vec& X) {
    with_gil([&] { observer(t, np_vec(q), np_vec(lam), np_vec(X)); });
  };
}

bool python_interrupted() {
  nb::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() == 0) return false;
  PyErr_Clear();
  return true;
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
  {  // a unilateral contact's events: (t, kind, impulse, energy before, after) rows (contact.hpp)
    std::vector<double> c;
    for (const auto& e : L.contact) c.insert(c.end(), {e.t, double(e.kind), e.impulse, e.energy_before, e.energy_after});
    const size_t k = L.contact.size();
    d["contact"] = to_numpy(std::move(c), {k, 5});
  }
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

void bind_loop(nb::module_& m) {
  auto integrator = nb::enum_<sf::Integrator>(m, "Integrator", "The fixed-step integrators (loop.hpp).");
  for (const auto& [name, value] : sf::kIntegrators) integrator.value(name, value);

  nb::class_<sf::RunConfig>(m, "RunConfig", "One run's configuration (loop.hpp): dt, sampling, output, thresholds.")
      .def(nb::init<>())
      .def_rw("sampled", &sf::RunConfig::sampled)
      .def_rw("period", &sf::RunConfig::period)
      .def_rw("dt", &sf::RunConfig::dt)
      .def_rw("output_period", &sf::RunConfig::output_period)
      .def_rw("n_steps", &sf::RunConfig::n_steps)
      .def_rw("t0", &sf::RunConfig::t0)
      .def_rw("integrator", &sf::RunConfig::integrator)
      .def_rw("max_velocity", &sf::RunConfig::max_velocity)
      .def_rw("max_constraint_error", &sf::RunConfig::max_constraint_error)
      .def_rw("contact_tolerance", &sf::RunConfig::contact_tolerance)
      .def_rw("sensor", &sf::RunConfig::sensor)
      .def_prop_ro("steps_per_sample", &sf::RunConfig::steps_per_sample)
      .def_prop_ro("steps_per_output", &sf::RunConfig::steps_per_output)
      .def("validate", &sf::RunConfig::validate, "Raise ValueError naming a field the loop cannot run with.");

  m.def(
      "run",
      [](const PlantHandle& plant, ControllerHandle& ctrl, const ReferenceHandle& ref, const Vec& q0, const Vec& v0,
         const sf::RunConfig& cfg, nb::object observer) {
        check_state(plant.plant, q0, v0);
        cfg.validate();
        sf::RunLog log;
        const sf::Observer obs = python_observer(observer);
        const sf::InterruptCheck interrupted = python_interrupted;
        {
          nb::gil_scoped_release release;
          sf::run(plant.plant, *ctrl.ptr, *ref.ptr, q0, v0, cfg, log, observer.is_none() ? nullptr : &obs, &interrupted);
        }
        return log_to_dict(log);
      },
      "plant"_a, "controller"_a, "reference"_a, "q0"_a, "v0"_a, "config"_a, nb::kw_only(), "observer"_a.none() = nb::none(),
      "One whole run, GIL released (Python callbacks take it). Returns a dict of arrays (N rows).");

  m.def(
      "run_batch",
      [](const std::vector<std::tuple<PlantHandle, ControllerHandle, ReferenceHandle, Vec, Vec>>& runs,
         const sf::RunConfig& cfg, int threads) {
        cfg.validate();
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
      "runs"_a, "config"_a, nb::kw_only(), "threads"_a = 1,
      "B runs (plant, controller, reference, q0, v0) on `threads` threads; each run clones its controller.");

  m.def("log_pool_bytes", &sf::log_pool_bytes,
        "Bytes of dropped run logs' columns kept for the next runs' logs (at most 64 MiB; columns of a page or more).");
  m.def("log_pool_release", &sf::log_pool_release, "Frees the memory log_pool_bytes() counts; the bytes freed.");
}

}  // namespace sf::py
