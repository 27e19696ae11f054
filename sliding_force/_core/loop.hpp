// The closed loop: continuous or sampled (zero-order hold) control, RK4 or midpoint steps on the
// configuration manifold, divergence detection; one run, or a batch on threads.
#pragma once

#include "contact.hpp"
#include "log_pool.hpp"
#include "controller.hpp"
#include "plant_state.hpp"
#include "reference.hpp"
#include "sensor.hpp"

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace sf {

// The fixed-step integrators on the configuration manifold (Loop::step_*), and their names in
// Python (the binding's enum values; sliding_force.sim.integrators holds the Python-side table).
enum class Integrator { RK4 = 0, Midpoint = 1 };
inline constexpr std::pair<const char*, Integrator> kIntegrators[] = {{"rk4", Integrator::RK4},
                                                                     {"midpoint", Integrator::Midpoint}};

// One run's configuration, filled by field name from the Simulator (sliding_force.sim.engine_run;
// tests/test_core_run.py checks that the names agree). The sampling crosses once, as the period:
// steps_per_sample() derives the steps per sample and refuses a period that is not a whole
// multiple of dt; the log's period crosses the same way (steps_per_output()), separate from the
// integration step. The initialisers of dt, period, output_period and the divergence thresholds
// are their one default (the Simulator's signature reads them).
struct RunConfig {
  bool sampled = false;
  double period = 1e-3;  // control period [s] (sampled)
  double dt = 1e-4;      // integration step [s]
  double output_period = 1e-3;  // period of the log's rows [s], a whole multiple of dt
  long n_steps = 0;
  double t0 = 0.0;
  Integrator integrator = Integrator::RK4;
  double max_velocity = 1e3;          // a joint speed above this is a blow-up [rad/s]
  double max_constraint_error = 1e-3;  // a distance to the surface above this is a constraint failure [m]
  double contact_tolerance = 0.0;      // lambda < -contact_tolerance is a loss of contact [N]
  SensorConfig sensor;

  // Steps per control sample (1 in continuous control): period / dt, a whole number.
  int steps_per_sample() const;
  // Steps per log row: output_period / dt, a whole number.
  int steps_per_output() const;
  // Throws std::invalid_argument naming the bad field.
  void validate() const;
};

// Observer at output instants: (t, q, lambda, X).
using Observer = std::function<void(double, const Vec&, const Vec&, const Vec&)>;

enum class Status { Ok = 0, Diverged = 1, NumericalFailure = 2, CallbackError = 3, Interrupted = 4 };

// Asked every few thousand steps whether to stop (Ctrl-C, SIGTERM): the binding takes the GIL
// and runs Python's signal handlers. True stops the run with Status::Interrupted, its log kept.
using InterruptCheck = std::function<bool()>;

struct RunLog {
  int nq = 0, nv = 0, m = 0, r = 0, nz = 0;
  long n = 0;  // rows written (the arrays may hold more, preallocated: trim() cuts them to n)
  LogColumn t, q, v, X, Xdot, X_d, Xdot_d, lam, lam_d, tau, phi, z, normal;  // the pool's memory (log_pool.hpp)
  Status status = Status::Ok;
  double t_end = 0.0;  // time at which the run stopped
  // Divergence: the values divergence_cause() turns into the message.
  bool finite = true;
  double vmax = 0, dmax = 0, lmin = 0;
  std::string error;                // numerical failure message
  std::shared_ptr<void> callback_error;  // the Python exception
  std::vector<ContactEvent> contact;     // a unilateral contact's openings and impacts (contact.hpp)
  // Room for `rows` rows in every array (their widths nq, nv, m, r, nz, r m set).
  void reserve_rows(std::size_t rows);
  // The arrays cut to the n rows written (the loop preallocates rows ahead).
  void trim();
  // A copy of the n rows written (the rows preallocated past them hold nothing yet); this log keeps
  // its preallocated rows.
  RunLog copy_written();
};

// The closed loop as an object that keeps all of its state between calls (sliding_force.sim.session):
// start() makes the run's first instant (the controller's reset, the first evaluation, the first
// log row); advance(n) goes n steps on from exactly where it stopped (step k, the state, the held
// torque and zdot, the previous force, the sensor's filters and queues), appending to the log.
// run() is a loop started and advanced to its end in one call, so a loop advanced in chunks of
// any size equals it bit for bit.
//
// Between two advances the loop stands at step k, evaluated and logged. A change made there (the
// controller, the reference, the sensor, the friction, a wrench) acts on every evaluation after
// the one at k: refresh() evaluates the current instant again under it (the plant, and with
// continuous control the torque too; a sampled controller's new torque comes at its next sample).
class Loop {
 public:
  Loop(const Plant& plant, std::shared_ptr<Controller> ctrl, std::shared_ptr<const Reference> log_reference,
       const RunConfig& cfg);
  ~Loop();
  Loop(const Loop&) = delete;
  Loop& operator=(const Loop&) = delete;

  // The first instant from a consistent (q0, v0) at cfg.t0 (the observer sees its log row).
  void start(const Vec& q0, const Vec& v0, const Observer* observer = nullptr);
  // Up to n steps on (fewer at cfg.n_steps, a divergence, an error or an interrupt); the steps taken.
  long advance(long n, const Observer* observer = nullptr, const InterruptCheck* interrupted = nullptr);

  long k() const { return k_; }
  double t() const { return cfg_.t0 + k_ * cfg_.dt; }
  bool started() const { return started_; }
  // Neither at its end nor stopped.
  bool running() const { return started_ && log_.status == Status::Ok && k_ < cfg_.n_steps; }
  const RunConfig& config() const { return cfg_; }
  RunLog& log() { return log_; }
  // The current instant (after start or advance): state, and the evaluation at it.
  const Vec& q() const { return q_; }
  const Vec& v() const { return v_; }
  const Vec& z() const { return z_; }
  const Vec& X() const { return ps_.X; }
  const Vec& Xdot() const { return ps_.Xdot; }
  const Vec& lam() const { return first_.lam; }
  const Vec& tau() const { return first_.tau; }
  const Vec& acceleration() const { return first_.a; }

  // Changes while the run goes on (then refresh()).
  // Another controller with as many states; a compiled law keeps the run's start (SlidingPD::restore),
  // any other is reset at the run's first measurement (its z is the loop's, unchanged).
  void set_controller(std::shared_ptr<Controller> ctrl);
  Controller& controller() { return *ctrl_; }
  const std::shared_ptr<Controller>& controller_ptr() const { return ctrl_; }
  // The reference the log records (a compiled law's own: SlidingPD::set_reference).
  void set_reference(std::shared_ptr<const Reference> ref);
  void set_sensor(const SensorConfig& c);
  void set_friction(const Vec& viscous, const Vec& coulomb, double coulomb_width);
  // A wrench on the task frame (PlantState::set_wrench) for the next n_steps steps (replacing one still acting).
  void apply_wrench(const Vec& w, long n_steps);
  // The current instant evaluated again under the changes made since it was.
  void refresh();

 private:
  void evaluate_here();
  void eval(double t, const Vec& q, const Vec& v, const Vec& z, const Vec* hold, const Vec& fprev, Stage& s) {
    ps_.terms(q, v);
    if (hold != nullptr)  // evaluate_at's held branch, without the views of q, v and z it does not read
      evaluate_held(ps_, *hold, s);
    else
      evaluate_at(ps_, *ctrl_, t, q, v, z, hold, fprev, s);
  }
  void record(double t, const Vec& q, const Vec& v, const Vec& z, const Stage& first);
  bool check(const Vec& q, const Vec& v, const Vec& z, const Stage& first);
  // One trial stage of a step from (q_, v_, z_): advanced by h along (vel, from.a, from.zdot),
  // then evaluated at t (z stays at z_ under a held torque: the sampled law's state is held).
  void trial(double t, double h, const Vec& vel, const Stage& from, const Vec* hold, Vec& qk, Vec& vk, Vec& zk,
             Stage& out);
  void step_rk4(double t, const Vec* hold, const Stage& first);
  void step_midpoint(double t, const Vec* hold, const Stage& first);
  void stop_on(const std::exception_ptr& e);

  PlantState ps_;
  std::shared_ptr<Controller> ctrl_;
  std::shared_ptr<const Reference> ref_;
  RunConfig cfg_;
  RunLog log_;
  const Observer* observer_ = nullptr;
  bool started_ = false, sensing_ = false, have_hold_ = false;
  long k_ = 0;
  int sps_ = 1;  // steps per control sample (cfg_.steps_per_sample())
  int spo_ = 1;  // steps per log row (cfg_.steps_per_output())
  long wrench_end_ = -1;  // the step from which the wrench no longer acts (-1: none)
  Vec q_, v_, z_, force_prev_, force_eval_;  // force_eval_: the previous force the evaluation at k took
  Stage first_;
  Vec tau_hold_, zdot_hold_;
  Vec y0_q_, y0_v_, y0_X_, y0_Xdot_, y0_f_, y0_R_, y0_omega_;  // the measurement the controller was reset with
  Stage s2_, s3_, s4_;
  Vec q2_, v2_, z2_, q3_, v3_, z3_, q4_, v4_, z4_, dq_, q_new_, a_tmp_;
  Desired desired_;
  Mat normal_;
  std::unique_ptr<Sensor> sensor_;
  Vec tau_cmd_;
};

// The closed loop (sliding_force.sim.simulator.Simulator.run from a consistent start): a Loop started
// and advanced to cfg.n_steps; its log is moved into `log`.
void run(const Plant& plant, Controller& ctrl, const Reference& log_reference, const Vec& q0, const Vec& v0,
         const RunConfig& cfg, RunLog& log, const Observer* observer = nullptr,
         const InterruptCheck* interrupted = nullptr);

struct RunSpec {
  Plant plant;
  std::shared_ptr<const Controller> controller;  // cloned for the run
  std::shared_ptr<const Reference> reference;
  Vec q0, v0;
  RunConfig cfg;
};

// B runs on `threads` threads; each run owns its workspace, so a result does not depend on
// the batch or the thread count.
void run_batch(const std::vector<RunSpec>& specs, std::vector<RunLog>& logs, int threads);


}  // namespace sf
