"""The compiled engine: plant, law and closed loop in C++ (``sliding_force._core._engine``).

One engine runs every simulation: the constrained plant (Pinocchio's KKT solve
with Baumgarte terms), RK4 and explicit-midpoint steps on the configuration
manifold, continuous and sampled (zero-order hold) control with the simulator's
force-sensor timing, divergence detection, the paper's law
(:class:`~sliding_force.controllers.CartesianSlidingPD`, every option), the
closed-form surfaces, paths and forces.  Anything written in Python (another
controller, an :class:`~sliding_force.task.surfaces.ImplicitSurface`, a path or
force profile of one's own) plugs into the same loop through callbacks that
take the GIL; everything else runs with the GIL released, and a batch runs on
threads.

This module is a floor: it makes engine handles and imports nothing from the
rest of the package.  An object gives the engine its own handle through its
``engine_handle()`` method (a closed-form surface, path or force its compiled
twin, a controller the compiled law or a callback); without one, or when that
returns ``None``, the object is called back:

* :func:`arm` (a :class:`~sliding_force.model.robot.RobotModel`, handed over as
  ``pin.Model.saveToString()``), :func:`surface`, :func:`path`,
  :func:`force`, :func:`reference`, :func:`controller`, :func:`plant`;
* :func:`fill` sets a bound struct (``SlidingPDGains``, ``PlantConfig``,
  ``RunConfig``, ``SensorConfig``, ...) field by field from an object's
  attributes of the same names: the one way every concept crosses.

Whole runs are :mod:`sliding_force.sim.engine_run`'s; the benchmark timers are
in :mod:`sliding_force._core.bench`.

The module is built against one Pinocchio version (``pin`` in
``pyproject.toml``); importing it with another raises :class:`ImportError`.
"""

from __future__ import annotations

import enum
import os
import weakref

import numpy as np
import pinocchio as _pin  # loads libpinocchio before the extension needs it

from ._build_info import PINOCCHIO_VERSION as BUILT_FOR_PINOCCHIO

__all__ = [
    "BUILT_FOR_PINOCCHIO", "engine", "fields", "fill", "arm", "surface", "path", "force", "reference", "controller",
    "plant", "default_threads",
]

if _pin.__version__ != BUILT_FOR_PINOCCHIO:
    raise ImportError(
        f"sliding_force's compiled engine was built against Pinocchio {BUILT_FOR_PINOCCHIO}, but the installed `pin` "
        f"is {_pin.__version__}: reinstall sliding-force (pip install --force-reinstall --no-deps sliding-force, or "
        f"pip install -e . in a checkout) so that it is rebuilt for this Pinocchio, or install pin=={BUILT_FOR_PINOCCHIO}"
    )

from . import _engine as engine  # type: ignore[attr-defined]  # noqa: E402  (compiled, no stub)

if engine.PINOCCHIO_VERSION != BUILT_FOR_PINOCCHIO:  # pragma: no cover - a stale build tree
    raise ImportError(
        f"sliding_force._core._engine reports Pinocchio {engine.PINOCCHIO_VERSION} but _build_info says "
        f"{BUILT_FOR_PINOCCHIO}: rebuild the package"
    )


def default_threads() -> int:
    """Threads for a batch: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


# -- the one crossing: bound structs filled by field name ---------------------------------


def fields(struct) -> tuple[str, ...]:
    """The field names of a bound C++ struct (its read-write attributes), in declaration order."""
    cls = struct if isinstance(struct, type) else type(struct)
    names = _FIELDS.get(cls)
    if names is None:  # a bound class's fields are fixed: read once (fill runs for every run's structs)
        names = _FIELDS[cls] = tuple(name for name, attr in vars(cls).items()
                                     if isinstance(attr, property) and attr.fset is not None and not name.startswith("_"))
    return names


_FIELDS: dict[type, tuple[str, ...]] = {}


def fill(struct, source=None, /, **values):
    """Set every field of the bound struct ``struct`` by name and return it.

    A field takes ``values[name]`` if given, else ``getattr(source, name)``; a
    string given for an enum field is that enum's member of the same name.

    Raises:
        ValueError: If a field has no value, or ``values`` names a field the struct does not have.
    """
    names = fields(struct)
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ValueError(f"{type(struct).__name__} has no field {', '.join(unknown)}; its fields: {', '.join(names)}")
    for name in names:
        if name in values:
            value = values[name]
        elif source is not None and hasattr(source, name):
            value = getattr(source, name)
        else:
            raise ValueError(f"{type(struct).__name__}.{name}: no value (neither given nor an attribute of "
                             f"{type(source).__name__})")
        current = getattr(struct, name)
        if isinstance(current, enum.Enum) and isinstance(value, str):
            try:
                value = type(current)[value]
            except KeyError:
                raise ValueError(f"{type(struct).__name__}.{name} is {value!r}; choose one of "
                                 f"{', '.join(type(current).__members__)}") from None
        setattr(struct, name, value)
    return struct


# -- the package's objects as engine handles ---------------------------------------------


def _own_handle(obj, **kwargs):
    make = getattr(obj, "engine_handle", None)
    return None if make is None else make(**kwargs)


#: The engine's arm of each robot that asked for one: ``robot -> (frame and axes, model, handle)``, the model as
#: the arm was made from it; while the robot's model equals it (``pin.Model.__eq__``: every field) and its task
#: frame and axes are the same, the handle is the robot's arm.
_ARMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def arm(robot) -> engine.Arm:
    """The engine's copy of a :class:`~sliding_force.model.robot.RobotModel` (its Pinocchio model, task frame, axes).

    Made from ``pin.Model.saveToString()`` once per robot and model (:data:`_ARMS`).  An estimate whose model
    is its base robot's with other joint and frame placements only (``robot.engine_placements``, set by
    :mod:`sliding_force.model.uncertainty`: the base, both models as they were made, the placements) is the
    base's arm with those placements (``engine.arm_with_placements``), no model serialised or parsed, while
    neither model has changed since.
    """
    key = (int(robot.frame_id), tuple(int(i) for i in robot.axes))
    cached = _ARMS.get(robot)
    if cached is not None and cached[0] == key and cached[1] == robot.model:
        return cached[2]
    edit = getattr(robot, "engine_placements", None)
    if (edit is not None and edit.model == robot.model and edit.base_model == edit.base.model
            and key == (int(edit.base.frame_id), tuple(int(i) for i in edit.base.axes))):
        handle, made_from = engine.arm_with_placements(arm(edit.base), edit.joints, edit.frames), edit.model
    else:
        handle, made_from = engine.arm(robot.model.saveToString(), key[0], list(key[1])), robot.model.copy()
    _ARMS[robot] = (key, made_from, handle)
    return handle


def surface(s) -> engine.Surface:
    """The surface's own handle (the closed-form ones are compiled), any other through callbacks."""
    handle = _own_handle(s)
    return handle if handle is not None else engine.py_surface(_PySurface(s), int(s.dim), int(s.r))


def is_compiled(obj) -> bool:
    """Whether ``obj`` (a surface, path or force) runs in C++ rather than through callbacks."""
    return _own_handle(obj) is not None


def path(p) -> engine.Path:
    """The path's own handle (the closed-form ones are compiled), any other through callbacks."""
    handle = _own_handle(p)
    return handle if handle is not None else engine.py_path(_py_path(p))


def force(f) -> engine.Force:
    """The force profile's own handle (``SinusoidalForce`` is compiled); any other ``t -> λ_d`` by callback."""
    handle = _own_handle(f)
    return handle if handle is not None else engine.py_force(lambda t: np.asarray(f(t), dtype=float).reshape(-1))


def reference(ref) -> engine.Reference:
    """A :class:`~sliding_force.task.reference.Reference` (path and force)."""
    return engine.reference(path(ref.path), force(ref.force))


def controller(ctrl, *, surface_handle=None, reference_handle=None) -> engine.Controller:
    """The controller's own handle: the compiled law for a ``CartesianSlidingPD``, a callback for any other.

    ``surface_handle`` and ``reference_handle`` are handles of the controller's
    own surface and reference, when the caller has them already (one handle shared
    between plant and law).

    Raises:
        TypeError: If ``ctrl`` has no ``engine_handle`` (it is not a
            :class:`~sliding_force.controllers.base.Controller`).
    """
    if getattr(ctrl, "engine_handle", None) is None:
        raise TypeError(f"{type(ctrl).__name__} is not a sliding_force.controllers.Controller (it has no "
                        "engine_handle()): subclass Controller")
    return ctrl.engine_handle(surface_handle=surface_handle, reference_handle=reference_handle)


def plant(robot, surface_obj, baumgarte: float, *, surface_handle=None, options=None) -> engine.Plant:
    """The plant: ``robot`` on ``surface_obj`` with Baumgarte frequency ``ω`` [rad/s].

    ``options`` (a :class:`~sliding_force.sim.realism.PlantOptions`) adds joint friction,
    torque limits or the compliant contact: its ``engine_arguments(robot)`` gives
    the other fields of the engine's ``PlantConfig`` by name.
    """
    derived = {} if options is None else options.engine_arguments(robot)
    config = fill(engine.PlantConfig(), engine.PlantConfig(), baumgarte=float(baumgarte), **derived)
    return engine.plant(arm(robot), surface_handle or surface(surface_obj), config)


# -- callbacks ---------------------------------------------------------------------------


class _PySurface:
    """A Python surface as the engine calls it (float64 arrays of the documented shapes)."""

    def __init__(self, s):
        self.s = s
        self.r, self.m = int(s.r), int(s.dim)

    def normal_jacobian(self, X):
        return np.asarray(self.s.normal_jacobian(X), dtype=float).reshape(self.r, self.m)

    def distance(self, X):
        return np.asarray(self.s.distance(X), dtype=float).reshape(self.r)

    def tangent_projector(self, X):
        return np.asarray(self.s.tangent_projector(X), dtype=float).reshape(self.m, self.m)

    def constraint_terms(self, X, Xdot, J, Jdq):
        d, Jphi, drift = self.s.constraint_terms(X, Xdot, J, Jdq)
        return (np.asarray(d, dtype=float).reshape(self.r), np.asarray(Jphi, dtype=float).reshape(self.r, -1),
                np.asarray(drift, dtype=float).reshape(self.r))


def _py_path(p):
    def sample(t):
        X, Xd, Xdd = p(t)
        return (np.asarray(X, dtype=float).reshape(-1), np.asarray(Xd, dtype=float).reshape(-1),
                np.asarray(Xdd, dtype=float).reshape(-1))

    return sample
