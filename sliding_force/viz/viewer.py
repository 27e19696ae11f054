"""Meshcat views of a run: the arm, the surface, the desired path, the contact force.

Needs the optional extra ``viewer`` (``pip install 'sliding-force[viewer]'``).
Nothing here opens a browser, and nothing sleeps except :meth:`Viewer.play`,
whose job is to replay at real speed.

What is drawn (the world is 3-D; the task coordinates ``X`` live on the world
axes ``result.axes``, e.g. ``"xz"``, and a task point is lifted to 3-D by
taking the world end-effector position and overwriting its task axes)::

    arm        the URDF's visual geometry (meshes or primitives) through
               Pinocchio's visual GeometryModel, or sticks between the joint
               origins when the URDF has no visuals
    surface    Plane: a thin patch around the path; Sphere / Cylinder (when the
               surface has ``center`` and ``radius``): a sphere, or a cylinder
               along the missing axis of a 2-D task
    path       the desired path X_d(t) as a line
    trace      the end effector's path so far
    force      an arrow from the contact point along the outward normal, of
               length k·λ [m]: the force the surface applies to the arm.  By
               default k is scaled to the scene: the run's largest force
               (20 N before a run is known, in a live view) draws an arrow of
               ``FORCE_ARROW_REACH`` times the arm's reach, and the arrow's
               thickness follows the reach; ``force_scale`` fixes k [m/N]
    tool       with an orientation channel: the task frame as a triad (x red,
               y green, z blue) and the desired tool axis as a green arrow
               ending at the end effector

Three ways to use it:

* :meth:`Viewer.animation_html` / :meth:`Viewer.export_html`: a self-contained
  HTML file (Meshcat's static HTML with its three.js animation), openable with
  no server.  The scene is recorded offline, no server process is started.
* :meth:`Viewer.play`: replay a result in the live Meshcat server at real speed
  (``speed=1``) or slower.
* :func:`watch`: live view during a simulation, through a forwarding controller
  that reports every measurement to a throttled :class:`LiveView`.  The
  simulator never knows about it.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import SlidingForceError
from ..model.robot import RobotModel
from .frames import Frames
from .geometry import _frame_y_along, _hex, _meshcat_geometry, _rgb, _safe, _stick_pose, _translation, _visual_model
from .offline import OfflineWindow

__all__ = ["ViewerUnavailable", "Viewer", "require_meshcat", "ARM_COLOR_FALLBACK", "INSTALL_HINT", "BACKGROUND_TOP",
           "BACKGROUND_BOTTOM", "FORCE_ARROW_REACH"]

INSTALL_HINT = "pip install 'sliding-force[viewer]'"
#: Colour of the arm when the URDF gives none (RGB in [0, 1]).
ARM_COLOR_FALLBACK = (0.95, 0.45, 0.10)
_PATH_COLOR = 0x1a9850
_TRACE_COLOR = 0x2166ac
_FORCE_COLOR = 0xd7191c
_SURFACE_COLOR = 0xaab4c0
#: The background's gradient (RGB in [0, 1]): a mid slate, so that white and light-grey arm meshes (most
#: URDFs colour them so), the orange fallback arm and the red force arrow all stand out from it.
BACKGROUND_TOP = (0.55, 0.60, 0.67)
BACKGROUND_BOTTOM = (0.30, 0.34, 0.40)
#: With the default ``force_scale``, the arrow of the largest force is this fraction of the arm's reach.
FORCE_ARROW_REACH = 0.3
#: The force the default scale assumes before a run's forces are known (a live view) [N].
_FORCE_REF_N = 20.0
_AXIS = {"x": 0, "y": 1, "z": 2}
#: Length of the tool frame's triad and of the desired tool axis' arrow [m].
_AXIS_LENGTH = 0.1


class ViewerUnavailable(SlidingForceError, ImportError):
    """The optional dependency ``meshcat`` is not installed."""


def require_meshcat():
    """Import and return ``meshcat``.

    Raises:
        ViewerUnavailable: If meshcat is missing; the message names the extra.
    """
    try:
        import meshcat  # noqa: F401
        import meshcat.animation  # noqa: F401
        import meshcat.geometry  # noqa: F401
    except ImportError as exc:
        raise ViewerUnavailable(
            f"the viewer needs meshcat, which is not installed ({exc}); install the extra: {INSTALL_HINT}"
        ) from exc
    return meshcat


# -- the viewer ---------------------------------------------------------------------------


class Viewer:
    """Meshcat view of one arm on one surface.

    Args:
        robot: The arm (its ``pin.Model``; its URDF's visuals when it was
            loaded with :meth:`RobotModel.from_urdf`).
        surface: The surface in task coordinates, or ``None``.
        live: ``True`` starts (or, with ``zmq_url``, joins) a Meshcat server
            on localhost; ``False`` records the scene offline (HTML export only).
            The server is our child process (:mod:`sliding_force.viz.server`),
            listening on ``host`` only, and dies with this process.
        zmq_url: Address of a running Meshcat server (``meshcat-server``); it must
            answer within ``timeout``.
        host: Address the started server listens on (default ``127.0.0.1``).
        timeout: Seconds to wait for the server to start or to answer [s].
        force_scale: Arrow length per newton [m/N]; ``None`` (default) scales it to the scene
            (the largest force of the drawn run, or 20 N, is ``FORCE_ARROW_REACH`` × the arm's reach).
        patch_size: Side of the drawn plane patch [m].
        package_dirs: Folders where ``package://`` mesh paths of the URDF are found
            (the URDF's folder and its parents are searched too).

    Raises:
        ViewerUnavailable: If meshcat is not installed.
        ConnectionTimeout: If the server does not start, or the one at ``zmq_url`` does not answer, in time.
    """

    def __init__(self, robot: RobotModel, surface=None, *, live: bool = True, zmq_url: str | None = None,
                 force_scale: float | None = None, patch_size: float = 0.5, package_dirs=(), host: str | None = None,
                 timeout: float = 10.0):
        mc = require_meshcat()
        if force_scale is not None and not force_scale > 0:
            raise ValueError(f"force_scale must be positive [m/N] (or None: scaled to the scene); got {force_scale}")
        self.robot = robot
        self.surface = surface
        self.patch_size = float(patch_size)
        self.model = robot.model
        self.data = robot.model.createData()
        #: The arm's reach [m]: the length of the chain of joint origins to the task frame, at the neutral pose.
        self.reach = self._reach()
        self._auto_force_scale = force_scale is None
        self.force_scale = float(force_scale) if force_scale is not None else FORCE_ARROW_REACH * self.reach / _FORCE_REF_N
        self.geom_model = _visual_model(robot, package_dirs)
        self.geom_data = self.geom_model.createData() if self.geom_model is not None else None
        self.server = None
        if live:
            from .server import LOOPBACK, probe, start_server

            if zmq_url is not None:
                probe(zmq_url, timeout=timeout)
            else:
                self.server, zmq_url, _ = start_server(host or LOOPBACK, timeout=max(timeout, 20.0))
            self.vis = mc.Visualizer(zmq_url=zmq_url)
        else:
            self.vis = mc.Visualizer(window=OfflineWindow())
        self.live = live
        self.root = self.vis["sliding_force"]
        self._trace: list[np.ndarray] = []
        self._drawn = False

    # -- geometry -------------------------------------------------------------------

    @property
    def url(self) -> str | None:
        """The live viewer's web address, or ``None`` offline."""
        return self.vis.url() if self.live else None

    def wait_for_browser(self) -> None:
        """Block until a browser has opened the live viewer's page.

        Meshcat 0.3.2's ``wait`` leaves its request socket unable to send the
        next command (seen here: the next ``set_transform`` never returns), so
        the socket is reconnected afterwards, as meshcat does itself after its
        ``url`` request.
        """
        if not self.live:
            raise ValueError("an offline viewer has no page to wait for; use Viewer(..., live=True)")
        self.vis.wait()
        self.vis.window.connect_zmq()

    def arm_placements(self, q) -> dict[str, np.ndarray]:
        """World placement (4×4) of each drawn arm part at ``q``."""
        q = np.asarray(q, dtype=float)
        pin.forwardKinematics(self.model, self.data, q)
        if self.geom_model is not None and self.geom_data is not None:  # both or neither (__init__)
            pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data)
            return {_safe(g.name): self.geom_data.oMg[i].homogeneous
                    for i, g in enumerate(self.geom_model.geometryObjects)}
        return {f"link{j}": self.data.oMi[j].homogeneous for j in range(1, self.model.njoints)}

    def _stick_ends(self, j):
        """Ends of the stick of joint ``j`` (its origin, its child joint or farthest frame), world [m]."""
        pin.updateFramePlacements(self.model, self.data)
        a = self.data.oMi[j].translation
        children = [k for k in range(1, self.model.njoints) if self.model.parents[k] == j]
        if children:
            b = self.data.oMi[children[0]].translation
        else:
            frames = [f for f in self.model.frames if f.parentJoint == j]
            tips = [self.data.oMf[self.model.getFrameId(f.name)].translation for f in frames]
            b = max(tips, key=lambda p: np.linalg.norm(p - a)) if tips else a + np.array([0.05, 0, 0])
        return a, b

    def _reach(self) -> float:
        pin.forwardKinematics(self.model, self.data, self.robot.neutral())
        points = [self.data.oMi[j].translation for j in range(1, self.model.njoints)]
        points.append(pin.updateFramePlacement(self.model, self.data, self.robot.frame_id).translation)
        length = float(sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:])))
        return max(length, 0.1)

    def end_effector(self, q) -> np.ndarray:
        """World position of the task frame at ``q`` [m], shape ``(3,)``."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.robot.frame_id).translation.copy()

    def lift(self, X, q, axes: str) -> np.ndarray:
        """3-D point of task coordinates ``X`` (the other axes from the end effector at ``q``)."""
        P = self.end_effector(q)
        for k, a in enumerate(axes):
            P[_AXIS[a]] = X[k]
        return P

    def draw(self, frames: Frames | None = None) -> None:
        """Send the static scene: arm parts, surface, desired path, camera."""
        mc = require_meshcat()
        g, vis = mc.geometry, self.root
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)
        self.vis["/Background"].set_property("top_color", list(BACKGROUND_TOP))
        self.vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))
        if self._auto_force_scale and frames is not None and frames.lam is not None and np.size(frames.lam):
            peak = float(np.nanmax(np.abs(np.asarray(frames.lam)[:, 0]))) if np.isfinite(frames.lam).any() else 0.0
            if peak > 0:
                self.force_scale = FORCE_ARROW_REACH * self.reach / peak
        vis["base_axes"].set_object(g.triad(0.1))
        q0 = frames.q[0] if frames is not None else self.robot.neutral()
        for name, (geometry, material, local) in self._arm_shapes().items():
            vis["arm"][name]["shape"].set_object(geometry, material)
            vis["arm"][name]["shape"].set_transform(local)
        self.show(q0)
        if frames is not None:
            self._draw_surface(frames)
            path = np.array([self.lift(x, qq, frames.axes) for x, qq in zip(frames.X_d, frames.q, strict=True)])
            # Dots (sized in metres; WebGL draws lines one pixel wide), about 2 mm apart at most.
            step = max(1, int(len(path) // max(1, np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) / 0.002)))
            dots = path[::step].T.astype(np.float32)
            colors = np.tile(_rgb(_PATH_COLOR), (dots.shape[1], 1)).T
            vis["path"].set_object(g.Points(g.PointsGeometry(dots, color=colors), g.PointsMaterial(size=0.008)))
            self._set_camera(np.vstack([path, [self.model.jointPlacements[1].translation]]))
        # The arrow's thickness follows the scene: shaft radius 1 %, head 7 % long, 2.5 % wide (of the reach).
        vis["force"]["scaled"]["shaft"].set_object(g.Cylinder(1.0, 0.01 * self.reach),
                                                   g.MeshLambertMaterial(color=_FORCE_COLOR))
        vis["force"]["scaled"]["shaft"].set_transform(_translation([0, 0.5, 0]))
        vis["force"]["head"].set_object(g.Cylinder(0.07 * self.reach, radiusTop=0.0, radiusBottom=0.025 * self.reach),
                                        g.MeshLambertMaterial(color=_FORCE_COLOR))
        vis["ee"].set_object(g.Sphere(0.012), g.MeshLambertMaterial(color=_TRACE_COLOR))
        if frames is not None and frames.tool_axis_d is not None:
            # The tool frame (a triad: x red, y green, z blue) and the desired tool axis (a thin
            # arrow of _AXIS_LENGTH ending at the end effector, the path's colour).
            self._tool_axis = frames.tool_axis_index
            vis["tool"].set_object(g.triad(_AXIS_LENGTH))
            vis["axis_d"]["shaft"].set_object(g.Cylinder(_AXIS_LENGTH, 0.003), g.MeshLambertMaterial(color=_PATH_COLOR))
            vis["axis_d"]["shaft"].set_transform(_translation([0, 0.5 * _AXIS_LENGTH, 0]))
            vis["axis_d"]["head"].set_object(g.Cylinder(0.02, radiusTop=0.0, radiusBottom=0.008),
                                             g.MeshLambertMaterial(color=_PATH_COLOR))
            vis["axis_d"]["head"].set_transform(_translation([0, _AXIS_LENGTH, 0]))
            self.show(q0, axis_d=frames.tool_axis_d[0])
        self._drawn = True

    def _arm_shapes(self):
        mc = require_meshcat()
        g = mc.geometry
        shapes = {}
        if self.geom_model is None:
            color = _hex(ARM_COLOR_FALLBACK)
            pin.forwardKinematics(self.model, self.data, self.robot.neutral())
            for j in range(1, self.model.njoints):
                a, b = self._stick_ends(j)
                b_local = self.data.oMi[j].actInv(b)  # constant in the joint's frame
                shapes[f"link{j}"] = (g.Cylinder(1.0, 0.015), g.MeshLambertMaterial(color=color),
                                      _stick_pose(np.zeros(3), b_local))
            return shapes
        for obj in self.geom_model.geometryObjects:
            color = _hex(obj.meshColor[:3]) if np.any(obj.meshColor[:3] > 0) else _hex(ARM_COLOR_FALLBACK)
            material = g.MeshLambertMaterial(color=color, opacity=float(obj.meshColor[3]) or 1.0)
            geometry, local = _meshcat_geometry(obj, g)
            if geometry is not None:
                shapes[_safe(obj.name)] = (geometry, material, local)
        return shapes

    def _draw_surface(self, frames: Frames):
        mc = require_meshcat()
        g, s, vis = mc.geometry, self.surface, self.root
        if s is None:
            return
        material = g.MeshLambertMaterial(color=_SURFACE_COLOR, opacity=0.35, transparent=True)
        axes = frames.axes
        center_task = np.mean(frames.X_d, axis=0)
        if hasattr(s, "normal") and hasattr(s, "point") and np.ndim(s.normal) == 1:
            n3 = np.zeros(3)
            for k, a in enumerate(axes):
                n3[_AXIS[a]] = s.normal[k]
            n3 /= np.linalg.norm(n3)
            c3 = self.lift(s.project(center_task) if hasattr(s, "project") else center_task, frames.q[0], axes)
            # A 4 mm slab on the environment's side, its face on the plane (lines on it stay visible).
            vis["surface"].set_object(g.Box([self.patch_size, 0.004, self.patch_size]), material)
            vis["surface"].set_transform(_frame_y_along(c3 - 0.003 * n3, n3))
        elif hasattr(s, "radius") and (hasattr(s, "center") or hasattr(s, "axis")):
            # Sphere(center, radius); Cylinder(point, axis, radius) (3-D tasks only).
            radius = float(s.radius)
            if hasattr(s, "axis"):
                a_task = np.asarray(s.axis, float)
                p_task = np.asarray(s.point, float)
                c_task = p_task + a_task * (a_task @ (center_task - p_task))
            else:
                a_task, c_task = None, np.asarray(s.center, float)
            c3 = self.lift(c_task, frames.q[0], axes)
            missing = [i for i in range(3) if "xyz"[i] not in axes]
            if a_task is None and not missing:
                vis["surface"].set_object(g.Sphere(radius), material)
                vis["surface"].set_transform(_translation(c3))
            else:
                a3 = np.zeros(3)
                if a_task is not None:
                    for k, a in enumerate(axes):
                        a3[_AXIS[a]] = a_task[k]
                else:  # a circle in a 2-D task is a cylinder along the missing axis
                    a3[missing[0]] = 1.0
                vis["surface"].set_object(g.Cylinder(self.patch_size, radius), material)
                vis["surface"].set_transform(_frame_y_along(c3, a3 / np.linalg.norm(a3)))

    def _set_camera(self, points: np.ndarray):
        lo, hi = points.min(axis=0), points.max(axis=0)
        center = 0.5 * (lo + hi)
        span = float(np.max(hi - lo)) + 0.3
        # Meshcat's orbit controls look at the world origin: move the content so that its centre is there.
        self.root.set_transform(_translation(-center))
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        if "y" in self.robot.axes_names:  # a spatial task: an oblique view
            position = [0.8 * span, 0.7 * span, 1.0 * span]  # y-up camera frame: from +x, -y, above
        else:  # a task in the x-z plane: look at it from -y (+z in the camera's y-up frame, rotated +90° about x)
            position = [0.0, 0.0, 1.1 * span]
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", position)
        self.camera_center, self.camera_distance = center, 1.1 * span
        self.camera_front = "y" not in self.robot.axes_names

    def project(self, P, width: int, height: int) -> np.ndarray:
        """Pixel ``(u, v)`` of the world point ``P`` [m] in a ``width``×``height`` page, before any orbiting.

        Meshcat's default camera is a perspective camera of vertical field of
        view 75°; :meth:`draw` puts it at distance ``d`` on −y of the scene's
        centre ``c``, looking along +y, z up::

            u = W/2 (1 + (P_x − c_x) / (δ tan(37.5°) W/H)),   v = H/2 (1 − (P_z − c_z) / (δ tan(37.5°)))

        with depth ``δ = d + P_y − c_y``.
        """
        if not getattr(self, "camera_front", False):
            raise ValueError("the camera is placed by draw(frames) (front view of an x-z task); call it first")
        P = np.asarray(P, float) - self.camera_center
        depth = self.camera_distance + P[1]
        t = np.tan(np.radians(75.0) / 2)
        return np.array([0.5 * width * (1 + P[0] / (depth * t * width / height)),
                         0.5 * height * (1 - P[2] / (depth * t))])

    # -- one frame -------------------------------------------------------------------

    def _frame_transforms(self, q, X=None, lam=None, normal=None, axes=None, axis_d=None):
        """Transforms of the moving nodes at one instant: name -> 4×4, and the force length."""
        out = {f"arm/{name}": M for name, M in self.arm_placements(q).items()}
        ee = self.end_effector(q)
        out["ee"] = _translation(ee)
        if axis_d is not None:
            out["tool"] = self.data.oMf[self.robot.frame_id].homogeneous.copy()  # end_effector() updated it
            a = np.asarray(axis_d, float)
            a = a / max(np.linalg.norm(a), 1e-12)
            # Where the tool should be: the arrow ends at the end effector, pointing along a_d (on a
            # surface target it comes from outside, like the tool's body).
            out["axis_d"] = _frame_y_along(ee - _AXIS_LENGTH * a, a)
        length = 0.0
        if lam is not None and normal is not None and axes is not None:
            n3 = np.zeros(3)
            for k, a in enumerate(axes):
                n3[_AXIS[a]] = normal[0][k]
            length = max(self.force_scale * float(lam[0]), 1e-6)
            frame = _frame_y_along(ee, n3 / max(np.linalg.norm(n3), 1e-12))
            out["force"] = frame
        return out, length

    def show(self, q, *, X=None, lam=None, normal=None, axes=None, axis_d=None) -> None:
        """Draw the arm at ``q`` (and the force arrow, if ``lam`` and ``normal`` are given; the tool
        frame and the desired tool axis, if ``axis_d`` is)."""
        moving, length = self._frame_transforms(q, X, lam, normal, axes, axis_d)
        for path, M in moving.items():
            self.root[path].set_transform(M)
        if "force" in moving:
            self.root["force/scaled"].set_property("scale", [1.0, length, 1.0])
            self.root["force/head"].set_transform(_translation([0, length, 0]))

    def add_trace_point(self, P) -> None:
        """Append a world point to the end-effector trace (live use).

        Each call sends one short segment (from the previous point), so its
        cost does not grow with the length of the trace.
        """
        mc = require_meshcat()
        g = mc.geometry
        P = np.asarray(P, float)
        if self._trace:
            pts = np.column_stack([self._trace[-1], P]).astype(np.float32)
            self.root["trace"][f"p{len(self._trace):05d}"].set_object(
                g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=_TRACE_COLOR)))
        else:
            self.root["trace"].delete()
        self._trace.append(P)

    # -- playback and export ---------------------------------------------------------------

    def animation(self, frames: Frames, *, fps: float = 30.0, trace_segments: int = 60):
        """A Meshcat animation of ``frames`` (time in the clip = simulated time).

        The trace is drawn as ``trace_segments`` pieces, each made visible when
        the end effector has drawn it.
        """
        mc = require_meshcat()
        g = mc.geometry
        self.root["trace"].delete()
        fr = frames.subsample(fps)
        anim = mc.animation.Animation(default_framerate=fps)
        ee = np.array([self.end_effector(q) for q in frames.q])
        edges = np.linspace(0, len(frames.t) - 1, trace_segments + 1).round().astype(int)
        for s in range(trace_segments):
            a, b = edges[s], edges[s + 1]
            if b <= a:
                continue
            pts = ee[a: b + 1].T.astype(np.float32)
            self.root["trace"][f"s{s:03d}"].set_object(
                g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=_TRACE_COLOR, linewidth=2)))
        t0 = fr.t[0]
        for i in range(len(fr.t)):
            frame = int(round((fr.t[i] - t0) * fps))
            moving, length = self._frame_transforms(
                fr.q[i], fr.X[i], fr.lam[i], None if fr.normal is None else fr.normal[i], fr.axes,
                None if fr.tool_axis_d is None else fr.tool_axis_d[i])
            with anim.at_frame(self.root, frame) as f:
                for path, M in moving.items():
                    f[path].set_transform(M)
                if "force" in moving:
                    f["force/scaled"].set_property("scale", "vector3", [1.0, length, 1.0])
                    f["force/head"].set_transform(_translation([0, length, 0]))
        if fr.phase is not None:  # the phase supervisor's phase as a text label, one shown at a time
            self._phase_labels(fr.phase, fr.t, ee, anim, fps, t0)
        # Reveal of the trace pieces (the first key hides, the second shows).
        last = int(round((fr.t[-1] - t0) * fps))
        for s in range(trace_segments):
            a = edges[s]
            if edges[s + 1] <= a:
                continue
            shown = int(round((frames.t[edges[s + 1]] - t0) * fps))
            with anim.at_frame(self.root, 0) as f:
                f[f"trace/s{s:03d}"].set_property("visible", "boolean", s == 0)
            with anim.at_frame(self.root, max(shown, 1)) as f:
                f[f"trace/s{s:03d}"].set_property("visible", "boolean", True)
            with anim.at_frame(self.root, max(last, shown, 1)) as f:
                f[f"trace/s{s:03d}"].set_property("visible", "boolean", True)
        return anim

    def _phase_labels(self, phase: np.ndarray, t: np.ndarray, ee: np.ndarray, anim, fps: float, t0: float) -> None:
        """One text label per phase above the start of the end effector, visible while that phase runs.

        The label is the phase's name drawn into a PNG (Pillow, matplotlib's own dependency) on a thin
        box in the x-z plane (facing the front camera).
        """
        import io as _io

        from PIL import Image, ImageDraw, ImageFont

        g = require_meshcat().geometry
        names = list(dict.fromkeys(str(p) for p in phase if p))
        at = _translation(ee[0] + np.array([0.0, 0.0, 0.15]))
        for name in names:
            img = Image.new("RGBA", (256, 64), (255, 255, 255, 0))
            ImageDraw.Draw(img).text((8, 6), name, fill=(20, 20, 20, 255), font=ImageFont.load_default(size=44))
            buf = _io.BytesIO()
            img.save(buf, format="PNG")
            node = self.root["phase"][name]
            node.set_object(g.Box([0.24, 0.001, 0.06]),
                            g.MeshLambertMaterial(map=g.ImageTexture(image=g.PngImage(buf.getvalue())),
                                                  transparent=True))
            node.set_transform(at)
        for i in range(len(t)):
            with anim.at_frame(self.root, int(round((t[i] - t0) * fps))) as f:
                for name in names:
                    f[f"phase/{name}"].set_property("visible", "boolean", str(phase[i]) == name)

    def animation_html(self, frames: Frames, *, fps: float = 30.0, play: bool = True, repetitions: int = 1) -> str:
        """The scene and its animation as one self-contained HTML page."""
        if not self._drawn:
            self.draw(frames)
        self.show(frames.q[0], lam=frames.lam[0], normal=None if frames.normal is None else frames.normal[0],
                  axes=frames.axes)
        self.vis.set_animation(self.animation(frames, fps=fps), play=play, repetitions=repetitions)
        return self.vis.static_html()

    def snapshot_html(self, frames: Frames, t: float, *, fps: float = 30.0) -> str:
        """One still page: the scene at the instant nearest ``t`` [s], the trace up to it, no animation."""
        if not self._drawn:
            self.draw(frames)
        k = int(np.argmin(np.abs(frames.t - t)))
        self._trace = []
        for q in frames.subsample(fps).q[: 1 + int(np.searchsorted(frames.subsample(fps).t, frames.t[k]))]:
            self.add_trace_point(self.end_effector(q))
        self.add_trace_point(self.end_effector(frames.q[k]))
        self.show(frames.q[k], lam=frames.lam[k], normal=None if frames.normal is None else frames.normal[k],
                  axes=frames.axes, axis_d=None if frames.tool_axis_d is None else frames.tool_axis_d[k])
        return self.vis.static_html()

    def export_html(self, frames: Frames, path: str | Path, **options) -> Path:
        """Write :meth:`animation_html` to ``path``; return the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.animation_html(frames, **options), encoding="utf-8")
        return path

    def play(self, frames: Frames, *, speed: float = 1.0, fps: float = 30.0) -> None:
        """Replay ``frames`` in the live viewer, ``speed`` times real time (``≤ 1`` is slower).

        This call sleeps between frames: that is its job.

        Raises:
            ValueError: If ``speed`` is not positive.
        """
        if not speed > 0:
            raise ValueError(f"playback speed must be positive (1 = real time, 0.5 = half speed); got {speed}")
        if not self._drawn:
            self.draw(frames)
        fr = frames.subsample(fps)
        self._trace = []
        wall0, t0 = time.perf_counter(), fr.t[0]
        for i in range(len(fr.t)):
            due = wall0 + (fr.t[i] - t0) / speed
            delay = due - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            self.show(fr.q[i], lam=fr.lam[i], normal=None if fr.normal is None else fr.normal[i], axes=fr.axes)
            self.add_trace_point(self.end_effector(fr.q[i]))
