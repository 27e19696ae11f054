// The closed loop (sliding_force.sim.simulator.Simulator.run from a consistent start).
#include "loop.hpp"

#include "phases.hpp"
#include "sliding_pd.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <string>
#include <thread>

namespace sf {

namespace {
// Row n of a log array of x.size() entries per row (the caller has made room for it: Loop::record).
void put(LogColumn& dst, long n, const Vec& x) {
  copy_few(x.data(), x.size(), dst.data() + static_cast<std::size_t>(n) * static_cast<std::size_t>(x.size()));
}
}  // namespace

void RunLog::reserve_rows(std::size_t rows) {
  t.resize(rows);
  q.resize(rows * nq);
  for (auto* b : {&v, &tau}) b->resize(rows * nv);
  for (auto* b : {&X, &Xdot, &X_d, &Xdot_d}) b->resize(rows * m);
  for (auto* b : {&lam, &lam_d, &phi}) b->resize(rows * r);
  z.resize(rows * nz);
  normal.resize(rows * r * m);
}

RunLog RunLog::copy_written() {
  const std::size_t rows = t.size();
  trim();
  RunLog c = *this;
  reserve_rows(rows);
  return c;
}

void RunLog::trim() {
  const auto rows = static_cast<std::size_t>(n);
  t.resize(rows);
  for (auto* b : {&q}) b->resize(rows * nq);
  for (auto* b : {&v, &tau}) b->resize(rows * nv);
  for (auto* b : {&X, &Xdot, &X_d, &Xdot_d}) b->resize(rows * m);
  for (auto* b : {&lam, &lam_d, &phi}) b->resize(rows * r);
  z.resize(rows * nz);
  normal.resize(rows * r * m);
}

void Loop::record(double t, const Vec& q, const Vec& v, const Vec& z, const Stage& first) {
  RunLog& L = log_;
  const long n = L.n;
  // The rows are preallocated at the run's start (at most 2^16 of them, start()) and doubled when a
  // longer run needs more; every array has as many rows as t.
  if (L.t.size() < static_cast<std::size_t>(n) + 1) L.reserve_rows(std::max<std::size_t>(n + 1, 2 * L.t.size()));
  L.t[n] = t;
  put(L.q, n, q);
  put(L.v, n, v);
  put(L.X, n, ps_.X);
  put(L.Xdot, n, ps_.Xdot);
  const Desired* d = ctrl_->sample_of(*ref_, t);  // the law's sample at t, when it has one
  if (d == nullptr) {
    ref_->sample(t, desired_);
    d = &desired_;
  }
  put(L.X_d, n, d->X);
  put(L.Xdot_d, n, d->Xd);
  put(L.lam, n, first.lam);
  put(L.lam_d, n, d->force);
  put(L.tau, n, first.tau);
  put(L.phi, n, ps_.dist);
  put(L.z, n, z);
  ps_.surface().normal(ps_.X, normal_);
  double* N = L.normal.data() + static_cast<std::size_t>(n) * static_cast<std::size_t>(normal_.size());
  for (int i = 0; i < normal_.rows(); ++i)
    for (int j = 0; j < normal_.cols(); ++j) *N++ = normal_(i, j);
  L.n += 1;
  if (observer_ != nullptr && *observer_) (*observer_)(t, q, first.lam, ps_.X);
}

// tests/oracle.py's python_run checks: same order of causes; the message is built in Python (divergence_cause).
bool Loop::check(const Vec& q, const Vec& v, const Vec& z, const Stage& first) {
  // Coefficient loops (Eigen's reductions cost more than the arithmetic at these sizes).
  double sum = 0.0, vmax = 0.0, dmax = 0.0, lmin = first.lam.size() ? first.lam[0] : 0.0;
  for (const Vec* x : {&q, &v, &z, &first.tau, &first.a})
    for (Eigen::Index i = 0; i < x->size(); ++i) sum += (*x)[i];
  const bool finite = std::isfinite(sum);
  for (Eigen::Index i = 0; i < v.size(); ++i) vmax = std::max(vmax, std::abs(v[i]));
  for (Eigen::Index i = 0; i < ps_.dist.size(); ++i) dmax = std::max(dmax, std::abs(ps_.dist[i]));
  for (Eigen::Index i = 1; i < first.lam.size(); ++i) lmin = std::min(lmin, first.lam[i]);
  // NaN compares false: a NaN speed or distance is caught by `finite` first, as in Python.
  // A compliant contact may open and penetrate: neither is a failure, only blow-ups are.
  // A unilateral contact (contact.hpp) may open: its distance is checked while closed, lambda never.
  const Plant& pl = ps_.plant();
  const bool closed = !pl.compliant && !ps_.contact_open();
  const bool bilateral = !pl.compliant && !pl.unilateral;
  const bool bad = !finite || vmax > cfg_.max_velocity || (closed && dmax > cfg_.max_constraint_error) ||
                   (bilateral && lmin < -cfg_.contact_tolerance);
  if (bad) {
    log_.status = Status::Diverged;
    log_.finite = finite;
    log_.vmax = vmax;
    log_.dmax = dmax;
    log_.lmin = lmin;
  }
  return bad;
}

void Loop::trial(double t, double h, const Vec& vel, const Stage& from, const Vec* hold, Vec& qk, Vec& vk,
                 Vec& zk, Stage& out) {
  const bool cont = hold == nullptr;
  ps_.data().integrate(q_, h, vel, qk);
  vk.resize(v_.size());
  for (Eigen::Index i = 0; i < v_.size(); ++i) vk[i] = v_[i] + h * from.a[i];
  if (cont) zk = z_ + h * from.zdot;
  eval(t, qk, vk, cont ? zk : z_, hold, from.lam, out);
}

void Loop::step_rk4(double t, const Vec* hold, const Stage& first) {
  const double dt = cfg_.dt, h2 = 0.5 * cfg_.dt;
  trial(t + h2, h2, v_, first, hold, q2_, v2_, z2_, s2_);
  trial(t + h2, h2, v2_, s2_, hold, q3_, v3_, z3_, s3_);
  trial(t + dt, dt, v3_, s3_, hold, q4_, v4_, z4_, s4_);
  const double s = dt / 6.0;
  // Coefficient loops, each sum in Eigen's order: s (x1 + 2 x2 + 2 x3 + x4), left to right.
  const Eigen::Index n = v_.size();
  if (dq_.size() != n) dq_.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) dq_[i] = s * (((v_[i] + 2.0 * v2_[i]) + 2.0 * v3_[i]) + v4_[i]);
  ps_.data().integrate_plain(q_, dq_, q_new_);
  for (Eigen::Index i = 0; i < n; ++i) v_[i] += s * (((first.a[i] + 2.0 * s2_.a[i]) + 2.0 * s3_.a[i]) + s4_.a[i]);
  if (hold == nullptr) z_ += s * (first.zdot + 2.0 * s2_.zdot + 2.0 * s3_.zdot + s4_.zdot);
  q_.swap(q_new_);
  assign_few(force_prev_, s4_.lam);
}

void Loop::step_midpoint(double t, const Vec* hold, const Stage& first) {
  const double dt = cfg_.dt, h2 = 0.5 * cfg_.dt;
  trial(t + h2, h2, v_, first, hold, q2_, v2_, z2_, s2_);
  ps_.data().integrate(q_, dt, v2_, q_new_);
  v_ += dt * s2_.a;
  if (hold == nullptr) z_ += dt * s2_.zdot;
  q_.swap(q_new_);
  force_prev_ = s2_.lam;
}

Loop::Loop(const Plant& plant, std::shared_ptr<Controller> ctrl, std::shared_ptr<const Reference> log_reference,
           const RunConfig& cfg)
    : ps_(plant), ctrl_(std::move(ctrl)), ref_(std::move(log_reference)), cfg_(cfg) {
  cfg_.validate();
  sps_ = cfg_.steps_per_sample();
  spo_ = cfg_.steps_per_output();
  ps_.orientation = ctrl_->needs_orientation();
}

Loop::~Loop() = default;

void Loop::stop_on(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const CallbackAbort& a) {
    log_.status = Status::CallbackError;
    log_.callback_error = a.payload;
  } catch (const std::exception& x) {
    log_.status = Status::NumericalFailure;
    log_.error = x.what();
  }
  log_.t_end = t();
}

void Loop::start(const Vec& q0, const Vec& v0, const Observer* observer) {
  if (started_) throw std::logic_error("the loop has started already");
  started_ = true;
  RunLog& L = log_;
  q_ = q0;
  v_ = v0;
  const int n = ps_.data().nv();
  L.nq = ps_.data().nq();
  L.nv = n;
  L.m = ps_.data().m();
  L.r = ps_.surface().r;
  const long n_out = cfg_.n_steps / spo_ + 1;
  const double t0 = cfg_.t0;
  k_ = 0;
  try {
    // Force "sensed" before any torque is applied: the force with tau = 0.
    if (ps_.plant().unilateral) unilateral_start(ps_, q_, v_);  // open if the start is off the surface
    ps_.terms(q_, v_);
    const Vec zero = Vec::Zero(n);
    ps_.solve(zero, first_.a, first_.lam);
    force_prev_ = first_.lam;
    sensing_ = cfg_.sampled && cfg_.sensor.active();
    if (sensing_) {
      // The first sample's measurement, which the controller starts from.
      sensor_ = std::make_unique<Sensor>(cfg_.sensor, cfg_.period, ps_.plant());
      sensor_->sense(q_, v_, ps_.X, ps_.Xdot, force_prev_, ps_.R, ps_.omega);
      const Sensor::Sample& s = sensor_->delayed();
      y0_q_ = s.q, y0_v_ = s.v, y0_X_ = s.X, y0_Xdot_ = s.Xdot, y0_f_ = s.f, y0_R_ = s.R, y0_omega_ = s.omega;
    } else {
      y0_q_ = q_, y0_v_ = v_, y0_X_ = ps_.X, y0_Xdot_ = ps_.Xdot, y0_f_ = force_prev_, y0_R_ = ps_.R,
      y0_omega_ = ps_.omega;
    }
    const Measurement y0{t0, y0_q_, y0_v_, y0_X_, y0_Xdot_, y0_f_, y0_R_, y0_omega_};
    ctrl_->reset(t0, y0, z_);
    L.nz = static_cast<int>(z_.size());
    // Preallocate at most 2^16 rows: a long run's log grows as it runs (record()), never sized by
    // a duration that may not be reached.
    L.reserve_rows(static_cast<std::size_t>(std::min<long>(n_out, 1L << 16)));
    observer_ = observer;
    evaluate_here();
    observer_ = nullptr;
  } catch (...) {
    observer_ = nullptr;
    stop_on(std::current_exception());
    return;
  }
  L.t_end = t();
}

// The instant k: the control sample (sampled, at a sample) or the evaluation, the log row, the check.
void Loop::evaluate_here() {
  const double t = cfg_.t0 + k_ * cfg_.dt;
  if (wrench_end_ >= 0 && k_ >= wrench_end_) {
    ps_.set_wrench(Vec());
    wrench_end_ = -1;
  }
  // A unilateral contact opens or closes (an impact: v_ jumps) before the instant is evaluated.
  if (k_ > 0 && ps_.plant().unilateral && unilateral_update(ps_, t, q_, v_, force_prev_, log_.contact) &&
      ps_.contact_open())
    force_prev_.setZero();
  assign_few(force_eval_, force_prev_);
  if (cfg_.sampled && k_ % sps_ == 0) {
    if (have_hold_) z_ = z_ + cfg_.period * zdot_hold_;
    ps_.terms(q_, v_);
    if (have_hold_) {
      // The force sensor reads the force under the torque still held.
      ps_.solve(tau_hold_, a_tmp_, force_prev_);
    }
    if (!sensing_) {
      const Measurement y{t, q_, v_, ps_.X, ps_.Xdot, force_prev_, ps_.R, ps_.omega};
      ctrl_->torque(t, z_, y, tau_hold_);
      ctrl_->state_derivative(t, z_, y, zdot_hold_);
      ps_.plant().saturate(tau_hold_);
    } else {
      if (k_ != 0) sensor_->sense(q_, v_, ps_.X, ps_.Xdot, force_prev_, ps_.R, ps_.omega);
      const Sensor::Sample& s = sensor_->delayed();
      const Measurement y{t, s.q, s.v, s.X, s.Xdot, s.f, s.R, s.omega};
      ctrl_->torque(t, z_, y, tau_cmd_);
      ctrl_->state_derivative(t, z_, y, zdot_hold_);
      ps_.plant().saturate(tau_cmd_);
      sensor_->actuate(tau_cmd_, tau_hold_);
    }
    have_hold_ = true;
    evaluate_held(ps_, tau_hold_, first_);  // evaluate_at under the hold
  } else {
    eval(t, q_, v_, z_, have_hold_ ? &tau_hold_ : nullptr, force_prev_, first_);
  }
  assign_few(force_prev_, first_.lam);
  if (k_ % spo_ == 0) record(t, q_, v_, z_, first_);
  check(q_, v_, z_, first_);
}

long Loop::advance(long n, const Observer* observer, const InterruptCheck* interrupted) {
  if (!started_) throw std::logic_error("start the loop before advancing it");
  if (n < 0) throw std::invalid_argument("a loop advances by n >= 0 steps");
  const long k_start = k_;
  const long target = n > cfg_.n_steps - k_ ? cfg_.n_steps : k_ + n;
  observer_ = observer;
  try {
    while (log_.status == Status::Ok && k_ < target) {
      if (interrupted != nullptr && (k_ & 4095) == 0 && (*interrupted)()) {
        log_.status = Status::Interrupted;
        break;
      }
      const Vec* hold = have_hold_ ? &tau_hold_ : nullptr;
      const double t = cfg_.t0 + k_ * cfg_.dt;
      switch (cfg_.integrator) {
        case Integrator::RK4:
          step_rk4(t, hold, first_);
          break;
        case Integrator::Midpoint:
          step_midpoint(t, hold, first_);
          break;
      }
      ++k_;
      evaluate_here();
    }
  } catch (...) {
    observer_ = nullptr;
    stop_on(std::current_exception());
    return k_ - k_start;
  }
  observer_ = nullptr;
  log_.t_end = t();
  return k_ - k_start;
}

void Loop::refresh() {
  if (!started_ || log_.status != Status::Ok) return;
  const double t = cfg_.t0 + k_ * cfg_.dt;
  try {
    ps_.terms(q_, v_);
    evaluate_at(ps_, *ctrl_, t, q_, v_, z_, have_hold_ ? &tau_hold_ : nullptr, force_eval_, first_);
    force_prev_ = first_.lam;
  } catch (...) {
    stop_on(std::current_exception());
  }
}

void Loop::set_controller(std::shared_ptr<Controller> ctrl) {
  if (!ctrl) throw std::invalid_argument("no controller");
  if (ctrl->n_states() != ctrl_->n_states())
    throw std::invalid_argument("the new controller has " + std::to_string(ctrl->n_states()) + " states, the running one " +
                                std::to_string(ctrl_->n_states()) + ": a running loop keeps its controller's state");
  if (ctrl->needs_orientation() != ctrl_->needs_orientation())
    throw std::invalid_argument("the new controller differs in its orientation channel from the running one");
  if (started_) {
    auto* now = dynamic_cast<SlidingPD*>(ctrl_.get());
    auto* next = dynamic_cast<SlidingPD*>(ctrl.get());
    auto* phased_now = dynamic_cast<PhasedController*>(ctrl_.get());
    auto* phased_next = dynamic_cast<PhasedController*>(ctrl.get());
    if (phased_now != nullptr && phased_next != nullptr) {  // goes on in the running one's phase
      phased_next->take_over(*phased_now);
    } else if (now != nullptr && next != nullptr) {
      next->restore(now->t0(), now->S_p0(), next->gains().posture.size() != 0 ? next->posture() : now->posture(),
                    now->S_o0());
    } else {
      const Measurement y0{cfg_.t0, y0_q_, y0_v_, y0_X_, y0_Xdot_, y0_f_, y0_R_, y0_omega_};
      Vec z0;
      ctrl->reset(cfg_.t0, y0, z0);
    }
  }
  ctrl_ = std::move(ctrl);
}

void Loop::set_reference(std::shared_ptr<const Reference> ref) {
  if (!ref) throw std::invalid_argument("no reference");
  ref_ = std::move(ref);
}

void Loop::set_sensor(const SensorConfig& c) {
  if (!cfg_.sampled) {
    if (c.active()) throw std::invalid_argument("the sensor acts on a sampled controller; this loop is continuous");
    return;
  }
  if (sensor_) {
    sensor_->reconfigure(c);
  } else if (c.active()) {
    // A sensor switched on mid-run: it starts at the next sample (its queues start there).
    SensorConfig off = cfg_.sensor;
    if (c.force_filter != off.force_filter || c.force_cutoff != off.force_cutoff || c.force_every != off.force_every ||
        c.encoder_resolution != off.encoder_resolution || c.velocity_difference != off.velocity_difference ||
        c.velocity_cutoff != off.velocity_cutoff)
      throw std::invalid_argument("a running sensor changes its noise, bias and delays only (not its filter, rate, "
                                  "encoder or velocity)");
    sensor_ = std::make_unique<Sensor>(c, cfg_.period, ps_.plant());
    sensing_ = true;
  }
  cfg_.sensor = c;
}

void Loop::set_friction(const Vec& viscous, const Vec& coulomb, double coulomb_width) {
  ps_.set_friction(viscous, coulomb, coulomb_width);
}

void Loop::apply_wrench(const Vec& w, long n_steps) {
  if (n_steps < 1) throw std::invalid_argument("a wrench acts for at least one step");
  ps_.set_wrench(w);
  wrench_end_ = k_ + n_steps;
}

namespace {
// As sliding_force.sim.simulator._whole_multiple: value / dt to the nearest whole number, within 1e-9.
int whole_steps(double value, double dt, const char* what) {
  const double ratio = value / dt;
  const long k = std::lround(ratio);
  if (!(std::isfinite(ratio)) || k < 1 || std::abs(ratio - static_cast<double>(k)) > 1e-9 * std::max(1.0, ratio))
    throw std::invalid_argument(std::string("the ") + what + " " + std::to_string(value) +
                                " s is not a whole multiple of the integration step dt = " + std::to_string(dt) + " s");
  return static_cast<int>(k);
}
}  // namespace

int RunConfig::steps_per_sample() const { return sampled ? whole_steps(period, dt, "control period") : 1; }

int RunConfig::steps_per_output() const { return whole_steps(output_period, dt, "output period"); }

void RunConfig::validate() const {
  if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("the integration step dt must be > 0");
  if (n_steps < 0) throw std::invalid_argument("n_steps must be >= 0");
  steps_per_sample();
  steps_per_output();
}

void run(const Plant& plant, Controller& ctrl, const Reference& log_reference, const Vec& q0, const Vec& v0,
         const RunConfig& cfg, RunLog& log, const Observer* observer, const InterruptCheck* interrupted) {
  // The caller keeps ownership of the controller and the reference (no-op deleters).
  Loop loop(plant, std::shared_ptr<Controller>(&ctrl, [](Controller*) {}),
            std::shared_ptr<const Reference>(&log_reference, [](const Reference*) {}), cfg);
  loop.start(q0, v0, observer);
  if (loop.log().status == Status::Ok) loop.advance(cfg.n_steps, observer, interrupted);
  loop.log().trim();
  log = std::move(loop.log());
}

void run_batch(const std::vector<RunSpec>& specs, std::vector<RunLog>& logs, int threads) {
  logs.assign(specs.size(), RunLog{});
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    while (true) {
      const std::size_t i = next.fetch_add(1);
      if (i >= specs.size()) return;
      const RunSpec& s = specs[i];
      try {
        auto ctrl = s.controller->clone();
        run(s.plant, *ctrl, *s.reference, s.q0, s.v0, s.cfg, logs[i]);
      } catch (const CallbackAbort& e) {
        logs[i].status = Status::CallbackError;
        logs[i].callback_error = e.payload;
      } catch (const std::exception& e) {
        logs[i].status = Status::NumericalFailure;
        logs[i].error = e.what();
      }
    }
  };
  const int nt = std::max(1, std::min<int>(threads, static_cast<int>(specs.size())));
  if (nt == 1) {
    worker();
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(nt);
  for (int i = 0; i < nt; ++i) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
}


}  // namespace sf
