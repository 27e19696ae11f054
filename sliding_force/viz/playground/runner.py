"""The playground's running session: paced to wall time, steered by commands, sampled for the page.

:class:`Runner` owns one :class:`sliding_force.Session` and is the only thing that touches it: a
thread advances it so that simulated time follows wall time times the real-time factor, applies the
commands the page sends (between two advances, so each is an event of the run at the instant it
lands on), draws the arm into the scene window and samples the state for the live plots.  When the
machine cannot keep up, the run falls behind (it is never skipped): the achieved factor is
measured over the last second and reported with a warning, and the pacing starts again from where
the run stands instead of racing to catch up.
"""

from __future__ import annotations

import dataclasses
import math
import queue
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

from ...errors import SimulationDiverged
from .controls import controls_for, current_value, parse_value
from .scene import SceneWindow

__all__ = ["Runner", "RTF_RANGE"]

#: The real-time factors the page offers (simulated seconds per wall second).
RTF_RANGE = (0.1, 10.0)
#: Simulated time between two samples of the live plots [s] (at most: a frame's chunk when smaller).
SAMPLE_PERIOD = 0.005
#: The achieved factor below which the page warns (a fraction of the asked one).
BEHIND = 0.9


class Runner:
    """A session of ``recipe`` advanced in wall time, steered through :meth:`command`.

    Args:
        recipe: The run (a :class:`~sliding_force.recipe.Recipe`; sampled or continuous, any arm,
            surface and orientation task; a scipy integrator is refused by the session).
        duration: Simulated time of a run [s] (it pauses at its end; a reset starts it again).
        out: Folder that :meth:`command` ``save`` writes run folders into.
        fps: Frames drawn per wall second.
        publish: ``publish(message)`` is called from the runner's thread with each message for the
            page (a dict; the scene's commands go through :attr:`window`).

    Attributes:
        window: The scene (:class:`SceneWindow`) the arm is drawn into.
        latencies: ``(received, applied)`` wall times [s] (``time.time()``) of the last commands.
        frame_costs: ``(wall, cpu)`` time of each frame's work in the runner's thread (the arm drawn, the
            samples handed over) [s], the last 1000 (CPU: ``time.thread_time``, which a busy machine's
            waiting for a core does not count).
    """

    def __init__(self, recipe, *, duration: float = 60.0, out: str | Path = "runs/play", fps: float = 30.0,
                 publish=None, rtf: float = 1.0):
        from ..viewer import Viewer, require_meshcat

        mc = require_meshcat()
        self.base = recipe
        self.duration = float(duration)
        self.out = Path(out)
        self.fps = float(fps)
        self.publish = publish or (lambda message: None)
        self.on_frame = lambda: None  # called after each frame's drawing (the scene's commands are ready)
        self.window = SceneWindow()
        self._commands: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self.latencies: deque = deque(maxlen=1000)
        self.frame_costs: deque = deque(maxlen=1000)
        self.history: deque = deque(maxlen=4000)  # plot samples, for a tab that opens later
        self.rtf = float(rtf)
        self.paused = False
        self.saves: list[str] = []
        self.message = ""
        self._start_session()
        sc = self._built_scenario()
        self.viewer = Viewer(sc.robot, sc.surface, live=False)
        self.viewer.vis = mc.Visualizer(window=self.window)
        self.viewer.root = self.viewer.vis["sliding_force"]
        self._draw_scene()
        self._thread = threading.Thread(target=self._loop, name="sliding-force-play", daemon=True)

    # -- the session ---------------------------------------------------------------------------

    def _start_session(self) -> None:
        from ...session import Session

        self.session = Session(self.base, duration=self.duration, on_failure="return")
        self.controls = {c.key: c for c in controls_for(self.base)}
        self._anchor = (time.perf_counter(), self.session.t)
        self._marks: deque = deque(maxlen=200)  # (wall, t) of the frames, for the achieved factor
        self.achieved = float("nan")
        self.behind = False
        self.history.clear()
        self._sample()

    def _built_scenario(self):
        return self.session._built.scenario

    def _draw_scene(self) -> None:
        from ..frames import Frames

        sim = self.session.simulator
        sc = self._built_scenario()
        period = getattr(sim.reference.path, "omega", 0.0) or 0.0
        span = min(self.duration, 2 * math.pi / abs(period) * 1.02 if period else 5.0, 20.0)
        frames = Frames.from_scenario(dataclasses.replace(sc, reference=sim.reference), span)
        self._axis_target = None
        orientation = getattr(sim.controller, "orientation", None)
        if orientation is not None:
            k = orientation.axis_index

            def axis_target(t, controller=sim.controller):
                target = controller.orientation_target(t)[0]
                return target[:, k] if target.ndim == 2 else target

            self._axis_target = axis_target
            frames = dataclasses.replace(frames, tool_axis_d=np.array([axis_target(t) for t in frames.t]),
                                         tool_axis_index=k)
        self.viewer.root.delete()
        self.viewer.draw(frames)
        self._draw_arm()

    def _draw_arm(self) -> None:
        st = self.session.state()
        sim = self.session.simulator
        normal = sim.surface.normal_jacobian(st.X)
        axis_d = None if self._axis_target is None else self._axis_target(st.t)
        self.viewer.show(st.q, lam=st.lam, normal=normal, axes=sim.robot.axes_names, axis_d=axis_d)

    def _sample(self) -> tuple[float, list[float], list[float], float, list[float]]:
        """One plot sample, kept in :attr:`history`: ``(t, λ, λ_d, ‖tangential error‖, τ)``."""
        st = self.session.state()
        sim = self.session.simulator
        desired = sim.reference.sample(st.t)
        N = np.atleast_2d(sim.surface.normal_jacobian(st.X))
        dX = st.X - desired.X
        tangential = dX - N.T @ np.linalg.solve(N @ N.T, N @ dX)
        row = (round(st.t, 9), [float(v) for v in np.atleast_1d(st.lam)],
               [float(v) for v in np.atleast_1d(desired.force)], float(np.linalg.norm(tangential)),
               [float(v) for v in st.tau])
        self.history.append(row)
        return row

    # -- commands --------------------------------------------------------------------------

    def command(self, message: dict) -> None:
        """Queue a command from the page (any thread): ``{"op": "set", "key", "value"}``, ``{"op": "push",
        "magnitude" [N], "direction" [deg], "duration" [s]}``, ``pause``, ``resume``, ``reset``, ``{"op": "rtf",
        "value"}``, ``save``."""
        self._commands.put((time.time(), dict(message)))

    def call(self, message: dict, *, timeout: float = 30.0) -> None:
        """:meth:`command`, then wait until the runner's thread has applied it.

        Raises:
            TimeoutError: If it is not applied within ``timeout`` seconds.
        """
        done = threading.Event()
        self._commands.put((time.time(), {**message, "_done": done}))
        if not done.wait(timeout):
            raise TimeoutError(f"the playground did not apply {message.get('op')!r} within {timeout:g} s")

    def wait_until(self, t: float, *, timeout: float = 60.0) -> None:
        """Block until the run reaches ``t`` [s] (or stops, or stands paused).

        Raises:
            TimeoutError: If it has not within ``timeout`` seconds of wall time.
        """
        deadline = time.monotonic() + timeout
        while self.session.t < t - 1e-9 and self.session.running and not self.paused:
            if time.monotonic() > deadline:
                raise TimeoutError(f"the run stood at t = {self.session.t:g} s after {timeout:g} s (asked {t:g} s)")
            time.sleep(0.01)

    def _apply(self, received: float, message: dict) -> None:
        op = message.get("op")
        try:
            if op == "set":
                self._set(str(message.get("key")), message.get("value"))
            elif op == "push":
                self._push(message)
            elif op == "pause":
                self.paused = True
            elif op == "resume":
                self.paused = False
                self._anchor = (time.perf_counter(), self.session.t)
            elif op == "reset":
                self._start_session()
                self._draw_scene()
                self.publish({"type": "reset", **self.snapshot()})
            elif op == "rtf":
                raw = message.get("value")
                if raw is None:
                    raise ValueError(f"the rtf command needs a value: the real-time factor, from {RTF_RANGE[0]:g} to "
                                     f"{RTF_RANGE[1]:g}")
                value = float(raw)
                if not RTF_RANGE[0] <= value <= RTF_RANGE[1]:
                    raise ValueError(f"the real-time factor goes from {RTF_RANGE[0]:g} to {RTF_RANGE[1]:g}; got "
                                     f"{value:g}")
                self.rtf = value
                self._anchor = (time.perf_counter(), self.session.t)
                self.publish({"type": "value", "key": "rtf", "value": value})
            elif op == "save":
                path = self.save(message.get("name"))
                self.publish({"type": "saved", "path": str(path), "t": self.session.t})
            else:
                raise ValueError(f"unknown command {op!r}")
        except (ValueError, TypeError, KeyError) as exc:
            self.publish({"type": "error", "text": " ".join(str(exc).split()), "op": op,
                          "key": message.get("key")})
        finally:
            self.latencies.append((received, time.time(), message.get("sent_ms")))
            done = message.get("_done")
            if done is not None:
                done.set()

    def _set(self, key: str, raw) -> None:
        control = self.controls.get(key)
        if control is None:
            raise ValueError(f"the playground has no control {key!r}")
        value = parse_value(control, raw)
        if control.acts == "reset":
            self.base = self.base.with_overrides({key: value})
            self.publish({"type": "value", "key": key, "value": current_value(self.base, key),
                          "note": "from the next reset"})
            return
        s = self.session
        for need, wanted in control.needs.items():
            if current_value(s.recipe, need) != wanted:
                s.set(need, wanted)
        s.set(key, value)
        if key.startswith("scenario.path."):
            self._draw_scene()
        self.publish({"type": "value", "key": key, "value": current_value(s.recipe, key), "t": s.t})

    def _push(self, message: dict) -> None:
        s = self.session
        m = s.simulator.robot.m
        magnitude = float(message.get("magnitude", 0.0))
        angle = math.radians(float(message.get("direction", 0.0)))
        duration = float(message.get("duration", 0.05))
        steps = max(1, round(duration / s.simulator.dt))
        f = np.zeros(m)
        f[0] = magnitude * math.cos(angle)
        if m > 1:
            f[1] = magnitude * math.sin(angle)
        f[np.abs(f) < 1e-12 * abs(magnitude)] = 0.0  # cos 90° is 6e-17, not 0: along an axis means along it
        wrench = f.tolist() + ([0.0, 0.0, 0.0] if getattr(s.simulator.controller, "orientation", None) else [])
        s.apply_wrench(wrench, steps * s.simulator.dt)
        self.publish({"type": "pushed", "t": s.t, "wrench": wrench, "duration": steps * s.simulator.dt})

    def save(self, name: str | None = None) -> Path:
        """Write the run so far as a run folder (its recipe's duration is the time reached, its events the
        changes): ``sliding-force view`` replays it, ``sliding-force run --scenario DIR/recipe.toml`` reruns it."""
        from ...io import save_run

        s = self.session
        result = s.result()
        recipe = result.recipe
        reached = s.t
        result = dataclasses.replace(result, recipe=dataclasses.replace(
            recipe, sim=dataclasses.replace(recipe.sim, duration=reached)))
        folder = self.out / (name or f"play-{len(self.saves) + 1:03d}-t{reached:.3f}s")
        save_run(result, folder)
        self.saves.append(str(folder))
        return folder

    # -- the loop ----------------------------------------------------------------------------

    def start(self) -> None:
        """Start the runner's thread."""
        self._anchor = (time.perf_counter(), self.session.t)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the runner's thread (the session stays as it is)."""
        self._stop.set()
        self._commands.put((time.time(), {"op": "_wake"}))
        if self._thread.is_alive():
            self._thread.join(timeout)

    def snapshot(self) -> dict:
        """What the page shows of the run now (JSON)."""
        s = self.session
        return {"t": s.t, "duration": self.duration, "running": s.running, "status": s.status,
                "paused": self.paused, "rtf": self.rtf, "achieved": None if math.isnan(self.achieved) else
                self.achieved, "behind": self.behind, "saves": list(self.saves), "events": len(s.events),
                "scenario": self._built_scenario().name, "axes": s.simulator.robot.axes_names,
                "joints": s.simulator.robot.nv, "phase": s.phase}

    def controls_json(self) -> list[dict]:
        recipe = self.session.recipe
        return [c.as_json(current_value(self.base if c.acts == "reset" else recipe, c.key))
                for c in self.controls.values()]

    def _loop(self) -> None:
        frame = 1.0 / self.fps
        next_frame = time.perf_counter()
        last_status = 0.0
        pending: list = []
        while not self._stop.is_set():
            timeout = max(0.0, next_frame - time.perf_counter())
            try:
                item = self._commands.get(timeout=timeout)
            except queue.Empty:
                pass
            else:
                if item[1].get("op") != "_wake":
                    self._apply(*item)
                self._drain()
            now = time.perf_counter()
            if now < next_frame:
                continue
            next_frame = max(next_frame + frame, now + 0.25 * frame)
            s = self.session
            if s.running and not self.paused:
                wall0, t0 = self._anchor
                target = min(t0 + self.rtf * (now - wall0), self.duration)
                budget = now + 0.9 * frame
                try:
                    while s.running and s.t < target - 0.5 * s.simulator.dt and time.perf_counter() < budget:
                        s.advance(min(SAMPLE_PERIOD, target - s.t))
                        pending.append(self._sample())
                        if not self._commands.empty():  # a change acts at the instant it reaches
                            self._drain()
                            if s is not self.session or self.paused:  # reset, pause
                                break
                except SimulationDiverged:  # on_failure="return" does not raise; a Python callback might
                    pass
                if s.t < target - max(0.1 * self.rtf, 2 * frame * self.rtf):  # fell behind: pace from here
                    self._anchor = (time.perf_counter(), s.t)
                self._marks.append((time.perf_counter(), s.t))
                self._measure()
            else:
                self._marks.clear()
                self.achieved, self.behind = float("nan"), False
            work0, cpu0 = time.perf_counter(), time.thread_time()
            self._draw_arm()
            if pending:
                self.publish({"type": "samples", "rows": pending})
                pending = []
            self.frame_costs.append((time.perf_counter() - work0, time.thread_time() - cpu0))
            self.on_frame()
            if now - last_status > 0.2:
                last_status = now
                self.publish({"type": "status", **self.snapshot()})

    def _drain(self) -> None:
        while True:
            try:
                item = self._commands.get_nowait()
            except queue.Empty:
                return
            if item[1].get("op") != "_wake":
                self._apply(*item)

    def _measure(self) -> None:
        marks = self._marks
        while len(marks) > 2 and marks[-1][0] - marks[0][0] > 1.0:
            marks.popleft()
        if len(marks) >= 2 and marks[-1][0] - marks[0][0] > 0.3:
            self.achieved = (marks[-1][1] - marks[0][1]) / (marks[-1][0] - marks[0][0])
            at_end = self.session.t >= self.duration - 1e-9
            self.behind = (not at_end) and self.achieved < BEHIND * self.rtf
