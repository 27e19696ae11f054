// What a controller sees (Measurement) and what it is (Controller), for the closed loop.
#pragma once

#include "types.hpp"

#include <memory>

namespace sf {
struct Desired;
class Reference;

// What the controller's sensors give at one instant (views into the engine's state).
// R (the task frame's rotation, 9 entries column-major) and omega (its world angular velocity)
// are empty when the caller has none; the orientation channel refuses such a measurement.
struct Measurement {
  double t;
  CRef q;
  CRef v;
  CRef X;
  CRef Xdot;
  CRef force;
  CRef R;
  CRef omega;
};

// A controller: reset gives z(t0); torque and state_derivative are pure functions of their
// arguments plus what reset stored. clone() gives a fresh copy with its own workspace (one per
// run in a batch).
class Controller {
 public:
  virtual ~Controller() = default;
  virtual int n_states() const = 0;
  virtual std::unique_ptr<Controller> clone() const = 0;
  virtual void reset(double t0, const Measurement& y0, Vec& z0) = 0;
  virtual void torque(double t, const CRef& z, const Measurement& y, Vec& tau) = 0;
  virtual void state_derivative(double t, const CRef& z, const Measurement& y, Vec& zdot) = 0;
  // Whether the measurement must carry R and omega (an orientation channel); the plant computes
  // them only then, so that position-only runs cost what they did.
  virtual bool needs_orientation() const { return false; }
  // The controller's own sample of ref at t, when it holds one (the loop's log row reuses it instead
  // of sampling the reference again); nullptr otherwise.
  virtual const Desired* sample_of(const Reference& ref, double t) const { return nullptr; }
};

}  // namespace sf
