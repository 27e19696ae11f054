"""Live view during a simulation: a throttled observer, and a forwarding controller that feeds it."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from ..controllers.base import Controller, Measurement
from .frames import Frames
from .viewer import Viewer

__all__ = ["LiveView", "watch", "live_controller"]

#: One frame to draw: ``(q, force or None, X or None, t)``.
_Frame = tuple[np.ndarray, np.ndarray | None, np.ndarray | None, float]


# -- live view during a simulation ----------------------------------------------------------------


class LiveView:
    """A throttled callback ``(t, q, force, X)`` that redraws a live :class:`Viewer`.

    A call returns after one clock read unless ``1/fps`` seconds of wall time
    have passed since the last accepted one.  With ``background=True`` (the
    default) an accepted call only hands a copy of the state to a drawing
    thread, which sends it to Meshcat's server; the messages' round trips, the
    main cost of a frame (a few ms on a loaded machine), then no longer hold
    up the simulation.  The viewer belongs to that thread until :meth:`close`
    (or the end of a ``with`` block), which draws the last state handed over.

    Args:
        viewer: A live :class:`Viewer` (its scene drawn with :meth:`Viewer.draw`).
        fps: Largest redraw rate [1/s].
        axes: Task axes of the measurements (for the force arrow).
        background: Draw in a daemon thread (``False``: in the caller's thread).
        axis_target: ``t -> a_d`` (3,), the desired tool axis of a controller with an
            orientation channel: the tool frame and that axis are drawn too.

    Attributes:
        frames_drawn: Frames sent so far.
        time_drawing_s: Wall time spent sending them [s].
        last_q: The configuration of the last frame drawn.
    """

    def __init__(self, viewer: Viewer, *, fps: float = 15.0, axes: str | None = None, background: bool = True,
                 axis_target: Callable | None = None):
        if not fps > 0:
            raise ValueError(f"frame rate must be positive; got {fps}")
        self.viewer = viewer
        self.period = 1.0 / fps
        self.axes = axes or viewer.robot.axes_names
        self.axis_target = axis_target
        self._next = -np.inf
        self.last_q = None
        self.frames_drawn = 0
        self.time_drawing_s = 0.0
        self._pending: _Frame | None = None  # the newest frame the drawing thread has not drawn yet
        self._closed = False
        self._thread = None
        if background:
            import threading

            self._wake = threading.Event()
            self._thread = threading.Thread(target=self._loop, name="sliding-force-live-view", daemon=True)
            self._thread.start()

    def __call__(self, t: float, q, force=None, X=None) -> None:
        now = time.perf_counter()
        if now < self._next or self._closed:
            return
        self._next = now + self.period
        state = (np.array(q, dtype=float), None if force is None else np.array(force, dtype=float),
                 None if X is None else np.array(X, dtype=float), float(t))
        if self._thread is None:
            self._draw(state)
        else:
            self._pending = state
            self._wake.set()

    def _draw(self, state) -> None:
        start = time.perf_counter()
        q, force, X, t = state
        v = self.viewer
        normal = None
        if force is not None and X is not None and v.surface is not None:
            normal = v.surface.normal_jacobian(X)
        axis_d = None if self.axis_target is None else self.axis_target(t)
        v.show(q, lam=force, normal=normal, axes=self.axes, axis_d=axis_d)
        v.add_trace_point(v.end_effector(q))
        self.last_q = q
        self.frames_drawn += 1
        self.time_drawing_s += time.perf_counter() - start

    def _loop(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            state, self._pending = self._pending, None
            if state is not None:
                self._draw(state)
            if self._closed and self._pending is None:
                return

    def close(self) -> None:
        """Draw the last state handed over and stop the drawing thread."""
        if self._closed:
            return
        self._closed = True
        if self._thread is not None:
            self._wake.set()
            self._thread.join()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Watched(Controller):
    """Forwards every call to ``inner`` and reports each torque request to ``callback``."""

    def __init__(self, inner: Controller, callback: Callable):
        self.inner = inner
        self.callback = callback
        self.name = inner.name
        self.needs_model = inner.needs_model
        self.needs_ik = inner.needs_ik
        self.n_states = inner.n_states

    def reset(self, t0, y0):
        return self.inner.reset(t0, y0)

    def torque(self, t, z, y: Measurement):
        self.callback(t, y.q, y.force, y.X)
        return self.inner.torque(t, z, y)

    def state_derivative(self, t, z, y):
        return self.inner.state_derivative(t, z, y)

    def parameters(self):
        return self.inner.parameters()

    def __getattr__(self, name):  # the inner controller's public methods (projector, ...)
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)


def live_controller(scenario, controller: Controller, *, duration: float | None = None, fps: float = 15.0,
                    zmq_url: str | None = None, wait: bool = False, host: str | None = None) -> Controller:
    """Start a live viewer of ``scenario`` (its URL printed) and return ``controller`` watched by it.

    For ``--view`` on the command line: ``simulate(scenario, live_controller(scenario, ctrl))``.

    Args:
        wait: Block until a browser has opened the viewer's page (so that it sees the whole run).
        host: Address the viewer's server listens on (default loopback, see :class:`Viewer`).
    """
    viewer = Viewer(scenario.robot, scenario.surface, live=True, zmq_url=zmq_url, host=host)
    print(f"viewer: {viewer.url}", flush=True)
    frames = Frames.from_scenario(scenario, duration)
    axis_target = None
    orientation = getattr(controller, "orientation", None)
    if orientation is not None:  # the tool frame and the desired tool axis too
        k = orientation.axis_index

        def axis_target(t):
            target = controller.orientation_target(t)[0]
            return target[:, k] if target.ndim == 2 else target

        frames = dataclasses.replace(frames, tool_axis_d=np.array([axis_target(t) for t in frames.t]),
                                     tool_axis_index=k)
    viewer.draw(frames)
    if wait:
        print("waiting for a browser to open the viewer (Ctrl-C to stop)...", flush=True)
        viewer.wait_for_browser()
    live = LiveView(viewer, fps=fps, axis_target=axis_target)
    import atexit

    atexit.register(live.close)  # the last frame is drawn before meshcat's server is stopped (atexit is LIFO)
    return watch(controller, live)


def watch(controller: Controller, callback: Callable) -> Controller:
    """A controller that behaves exactly like ``controller`` and calls ``callback(t, q, force, X)``.

    Pass it to the simulator to see a run live: ``watch(ctrl, LiveView(viewer))``.
    The callback sees every torque request (every integrator stage in
    continuous mode), so it must be cheap; :class:`LiveView` throttles itself.
    """
    return _Watched(controller, callback)
