"""Meshcat: the live view of a run, and the replay of a saved one.

The scene, under the meshcat path ``/meshcat/hpf_pin``:

    robot/visuals   the URDF's visual geometry, or spheres at the joints and cylinders
                    between them when the URDF has none
    surface         the contact surface, a thin box on the pushing side of the plane
    force           the measured contact force F_e as an arrow whose tip is the tool
                    [length = force_scale * |F_e|, force_scale in m/N]
    target          the desired position X_d(t) (a small sphere)
    desired         the desired path X_d over the run (a line)
    trace           the end effector's actual path (a line)

The whole scene is turned so that -gravity points up in the viewer. Task coordinates
(``robot.task_axes``) become world points; the coordinates the task does not name take
the end effector's value at q0 (0 for the planar two-link arm). Joint values come as
the log holds them, one per DOF (a continuous joint's angle); the scene converts them
to configurations with :meth:`JointManifold.from_chart`.

meshcat is imported only inside the functions here, so a run without a viewer never
loads it.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import select
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pinocchio as pin

from .errors import ConfigError, ViewerError
from .manifold import JointManifold
from .robot import TASK_AXES, frame_id

__all__ = [
    "MeshcatServer",
    "Viewer",
    "RobotGeometry",
    "Scene",
    "LiveView",
    "start_server",
    "open_viewer",
    "load_robot_geometry",
    "skeleton_geometry",
    "package_dirs",
    "build_scene",
    "load_run",
    "replay",
    "DEFAULT_FPS",
]

DEFAULT_FPS = 30.0  # frames per second of simulated time
ROOT = "hpf_pin"
_TRACE_CHUNK = 100  # points per trace segment object; only the newest is re-sent
_REPLY_TIMEOUT_MS = 10000  # a meshcat server that does not answer within this is gone

_GREY = (0.6, 0.6, 0.65, 1.0)
_ORANGE = (0.95, 0.5, 0.1, 1.0)
_BLUE = (0.2, 0.35, 0.85, 1.0)
_SURFACE_COLOR = 0x8fa3b8
_FORCE_COLOR = 0xd62728
_DESIRED_COLOR = 0x2ca02c
_TRACE_COLOR = 0x1f3fbf


def _import_meshcat():
    try:
        import meshcat  # noqa: F401
        import meshcat.geometry  # noqa: F401
    except ImportError as exc:  # pragma: no cover - meshcat is a dependency
        raise ViewerError(f"the viewer needs meshcat (pip install meshcat): {exc}") from None
    return meshcat


# ------------------------------------------------------------------ the server
@dataclass
class MeshcatServer:
    """A meshcat server subprocess (see :mod:`hpf_pin.meshcat_server`)."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()


def start_server(host: str = "127.0.0.1", timeout: float = 30.0) -> MeshcatServer:
    """Start a meshcat server on ``host``: web page on the first free port from 7000,
    ZeroMQ commands on the first free port from 6000. ``timeout`` in s."""
    cmd = [sys.executable, "-u", "-m", "hpf_pin.meshcat_server", "--host", host, "--parent-pid", str(os.getpid())]
    # its own session, so that Ctrl-C in the terminal stops the run, not the viewer
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, start_new_session=True)
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    buf = b""
    try:
        while len(urls) < 2:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ViewerError(f"the meshcat server did not start within {timeout:g} s")
            ready, _, _ = select.select([proc.stdout], [], [], min(left, 0.2))
            if ready:
                chunk = os.read(proc.stdout.fileno(), 4096)
                if not chunk:
                    raise ViewerError(f"the meshcat server exited at start (exit code {proc.wait()})")
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for line in lines:
                    key, _, value = line.decode(errors="replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
            elif proc.poll() is not None:
                raise ViewerError(f"the meshcat server exited at start (exit code {proc.returncode})")
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    server = MeshcatServer(proc, urls["zmq_url"], urls["web_url"])
    atexit.register(server.close)
    return server


def _check_server(zmq_url: str, timeout_ms: int = 3000) -> str:
    """The web URL of the meshcat server at ``zmq_url``; ViewerError if none answers."""
    import zmq

    ctx = zmq.Context.instance()
    sock = ctx.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, timeout_ms)
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        return sock.recv().decode("utf-8")
    except zmq.Again:
        raise ViewerError(f"no meshcat server answers at {zmq_url} (waited {timeout_ms / 1000:g} s)") from None
    except zmq.ZMQError as exc:
        raise ViewerError(f"cannot reach a meshcat server at {zmq_url!r}: {exc}") from None
    finally:
        sock.close()


@dataclass
class Viewer:
    """A meshcat client, and the server it started (None when it connected to one)."""

    vis: object  # meshcat.Visualizer
    server: Optional[MeshcatServer]

    @property
    def url(self) -> str:
        return self.vis.url()

    def wait_for_browser(self) -> None:
        """Block until a browser has the viewer page open."""
        import zmq

        sock = self.vis.window.zmq_socket
        sock.setsockopt(zmq.RCVTIMEO, -1)
        try:
            self.vis.wait()
        finally:
            sock.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)

    def static_html(self) -> str:
        """The current scene (and its animation) as one self-contained HTML page."""
        return self.vis.static_html()

    def close(self) -> None:
        try:
            self.vis.window.zmq_socket.close(linger=0)
        except Exception:  # the socket may already be unusable
            pass
        if self.server is not None:
            self.server.close()


def open_viewer(zmq_url: Optional[str] = None) -> Viewer:
    """Start a meshcat server (or connect to the one at ``zmq_url``) and a client of it."""
    meshcat = _import_meshcat()
    import zmq

    server = None
    if zmq_url is None:
        server = start_server()
        zmq_url = server.zmq_url
    else:
        _check_server(zmq_url)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            vis = meshcat.Visualizer(zmq_url=zmq_url)
        vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)
        vis.window.zmq_socket.setsockopt(zmq.LINGER, 0)
    except BaseException:
        if server is not None:
            server.close()
        raise
    return Viewer(vis, server)


# ------------------------------------------------------------ robot geometry
def package_dirs(urdf_path: str | Path) -> list[str]:
    """Folders where ``package://`` mesh URIs of a URDF may resolve: the URDF's
    ancestors, and example-robot-data's folders when it is installed."""
    from .descriptions import package_dirs_for

    dirs = [str(p) for p in Path(urdf_path).resolve().parents]
    return dirs + [d for d in package_dirs_for(urdf_path) if d not in dirs]


@dataclass
class RobotGeometry:
    """The viewer's Pinocchio model of the arm and its visual geometry."""

    model: pin.Model
    visual_model: pin.GeometryModel
    ee_frame_id: int
    skeleton: bool  # True when the shapes are spheres and cylinders made up here
    note: str = ""  # why the skeleton is shown, if it is


def _reach(model: pin.Model, ee_frame_id: int) -> float:
    """A length scale of the arm: the sum of its joint offsets [m] (at least 0.1)."""
    total = sum(float(np.linalg.norm(model.jointPlacements[i].translation)) for i in range(1, model.njoints))
    total += float(np.linalg.norm(model.frames[ee_frame_id].placement.translation))
    return max(total, 0.1)


def _rotation_from_z(d: np.ndarray) -> np.ndarray:
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), d).toRotationMatrix()


def skeleton_geometry(model: pin.Model, ee_frame_id: int, radius: Optional[float] = None) -> pin.GeometryModel:
    """Spheres at the joints and the end-effector frame, cylinders between them [radius m]."""
    import coal

    r = 0.02 * _reach(model, ee_frame_id) if radius is None else radius
    gm = pin.GeometryModel()

    def add(name, joint, placement, shape, rgba):
        obj = pin.GeometryObject(name, joint, placement, shape)
        obj.meshColor = np.array(rgba, dtype=float)
        gm.addGeometryObject(obj)

    def segment(name, joint, p):
        length = float(np.linalg.norm(p))
        if length < 1e-6:
            return
        add(name, joint, pin.SE3(_rotation_from_z(p / length), 0.5 * p), coal.Cylinder(0.6 * r, length), _GREY)

    for j in range(1, model.njoints):
        add(f"joint_{model.names[j]}", j, pin.SE3.Identity(), coal.Sphere(1.5 * r), _ORANGE)
        segment(f"link_to_{model.names[j]}", model.parents[j], model.jointPlacements[j].translation)
    frame = model.frames[ee_frame_id]
    segment(f"link_to_{frame.name}", frame.parentJoint, frame.placement.translation)
    add(f"frame_{frame.name}", frame.parentJoint, frame.placement, coal.Sphere(1.2 * r), _BLUE)
    return gm


def load_robot_geometry(urdf_path: str | Path, ee_frame: str, joints: Optional[Sequence[str]] = None,
                        locked: Optional[dict] = None) -> RobotGeometry:
    """The arm's model and visual geometry from a URDF file; meshes resolve through
    :func:`package_dirs`. ``joints`` and ``locked`` select the actuated joints as the
    config's ``robot`` section does. Without visual geometry (or with meshes that cannot
    be found) the arm is drawn as a skeleton (:func:`skeleton_geometry`)."""
    from .robot import lock_plan

    urdf_path = Path(urdf_path)
    if not urdf_path.is_file():
        raise ViewerError(f"URDF file {str(urdf_path)!r} does not exist")
    try:
        model = pin.buildModelFromUrdf(str(urdf_path))
    except Exception as exc:
        raise ViewerError(f"URDF {str(urdf_path)!r} does not parse: {str(exc).strip().splitlines()[:1]}") from None
    if not model.existFrame(ee_frame):
        raise ViewerError(f'frame "{ee_frame}" is not a frame of {urdf_path.name}')
    plan = lock_plan(model, joints, dict(locked or {}))
    note = ""
    try:
        visual = pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.VISUAL,
                                       package_dirs=package_dirs(urdf_path))
    except Exception as exc:  # typically a mesh file that is not found
        visual = None
        note = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if plan is not None:
        if visual is not None:
            model, visual = pin.buildReducedModel(model, visual, *plan)
        else:
            model = pin.buildReducedModel(model, *plan)
    fid = frame_id(model, ee_frame)
    if visual is not None and visual.ngeoms > 0:
        return RobotGeometry(model, visual, fid, False)
    return RobotGeometry(model, skeleton_geometry(model, fid), fid, True, note or "the URDF has no visual geometry")


# ------------------------------------------------------------------ the scene
def _up_rotation(gravity: Sequence[float]) -> np.ndarray:
    """Rotation that turns -gravity into +z (identity without gravity)."""
    g = np.asarray(gravity, dtype=float)
    norm = np.linalg.norm(g)
    if norm == 0.0:
        return np.eye(3)
    return pin.Quaternion.FromTwoVectors(-g / norm, np.array([0.0, 0.0, 1.0])).toRotationMatrix()


def _homogeneous(R: np.ndarray, p: np.ndarray, scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R @ np.diag(scale)
    T[:3, 3] = p
    return T


def _xyzw(R: np.ndarray) -> list[float]:
    c = pin.Quaternion(R).coeffs()  # x, y, z, w
    return [float(x) for x in c]


def _tube(points: np.ndarray, radius: float, sides: int = 6):
    """(vertices, faces) of a tube of ``radius`` [m] along a polyline (k, 3) [m], or None."""
    P = np.asarray(points, dtype=float)
    if len(P) >= 2:
        keep = np.r_[True, np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9]
        P = P[keep]
    if len(P) < 2:
        return None
    seg = np.diff(P, axis=0)
    seg /= np.linalg.norm(seg, axis=1)[:, None]
    T = np.vstack([seg[:1], seg[:-1] + seg[1:], seg[-1:]])  # tangents at the points
    T /= np.maximum(np.linalg.norm(T, axis=1), 1e-12)[:, None]
    ref = np.array([0.0, 0.0, 1.0]) if abs(T[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    N = np.empty_like(P)
    n = ref - T[0] * float(T[0] @ ref)
    for i in range(len(P)):  # parallel transport of the normal, so the tube does not twist
        n = n - T[i] * float(T[i] @ n)
        if np.linalg.norm(n) < 1e-9:
            n = np.cross(T[i], ref if abs(T[i] @ ref) < 0.9 else np.array([0.0, 1.0, 0.0]))
        n /= np.linalg.norm(n)
        N[i] = n
    B = np.cross(T, N)
    a = 2.0 * np.pi * np.arange(sides) / sides
    V = P[:, None, :] + radius * (np.cos(a)[None, :, None] * N[:, None, :] + np.sin(a)[None, :, None] * B[:, None, :])
    i = np.arange(len(P) - 1)[:, None] * sides
    j = np.arange(sides)[None, :]
    j1 = (j + 1) % sides
    a0, a1, b0, b1 = i + j, i + j1, i + sides + j, i + sides + j1
    F = np.concatenate([np.stack([a0, b0, a1], -1), np.stack([a1, b0, b1], -1)], axis=1).reshape(-1, 3)
    return V.reshape(-1, 3), F


def _rgba_int(rgba) -> int:
    return int(rgba[0] * 255) << 16 | int(rgba[1] * 255) << 8 | int(rgba[2] * 255)


_E_Y = np.array([0.0, 1.0, 0.0])


class Scene:
    """The arm, its contact surface, the force arrow and the paths, drawn in one viewer.

    ``desired`` holds points of the desired path in task coordinates (k, m) [m];
    ``force_ref`` [N] is the force magnitude drawn as an arrow of 0.25 * reach. Every q
    here (``q0`` too) is one value per DOF, in the chart.
    """

    def __init__(self, viewer: Viewer, geometry: RobotGeometry, task_axes: Sequence[str],
                 gravity: Sequence[float], X_e: np.ndarray, U_s: np.ndarray, q0: np.ndarray,
                 desired: np.ndarray, force_ref: float):
        _import_meshcat()
        import meshcat.animation
        import meshcat.geometry as mg
        from pinocchio.visualize import MeshcatVisualizer

        self.viewer = viewer
        self.geometry = geometry
        self.rows = np.array([TASK_AXES.index(a) for a in task_axes], dtype=int)
        model, self.fid = geometry.model, geometry.ee_frame_id
        self.model, self.data = model, model.createData()
        self.manifold = JointManifold(model)
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (model.nv,):
            raise ViewerError(f"the viewer's model has {model.nv} joints, the run has {q0.size}")
        self.reach = _reach(model, self.fid)
        self.base = self.ee_position(q0)  # fills the task's missing coordinates
        self.R_up = _up_rotation(gravity)
        self.force_scale = 0.25 * self.reach / max(float(force_ref), 1.0)  # [m/N]

        vis = viewer.vis
        vis.delete()  # a fresh scene, also on a server that showed another run,
        vis.set_animation(meshcat.animation.Animation(), play=False)  # and no replay left over
        self.root = vis[ROOT]
        self.root.set_transform(_homogeneous(self.R_up, np.zeros(3)))
        vis["/Background"].set_property("top_color", [0.96, 0.96, 0.97])
        vis["/Background"].set_property("bottom_color", [0.78, 0.8, 0.84])

        self.robot = MeshcatVisualizer(model, None, geometry.visual_model, data=self.data)
        self.robot.initViewer(viewer=self.root)
        with _quiet_warnings():
            self.robot.loadViewerModel(rootNodeName="robot")
        self.robot.display(self.manifold.from_chart(q0))

        desired = np.asarray(desired, dtype=float).reshape(-1, len(self.rows))
        self.desired_world = self.to_world(desired[np.all(np.isfinite(desired), axis=1)])

        # the contact surface: a plane when one force direction is controlled
        r = 0.012 * self.reach  # arrow shaft radius [m]
        X_e3 = self.to_world(np.asarray(X_e, dtype=float)[None, :])[0]
        U_s = np.asarray(U_s, dtype=float)
        self._arrow_tail = np.zeros((0, 3))  # where the arrow of force_ref starts, for the camera
        if U_s.shape[1] == 1:
            n = np.zeros(3)
            n[self.rows] = U_s[:, 0]
            n /= np.linalg.norm(n)
            self._arrow_tail = (self.base - 0.25 * self.reach * n)[None, :]
            R = self._surface_axes(n)
            # centred on where the tool starts and is asked to go, projected on the plane
            pts = np.vstack([self.base[None, :], self.desired_world])
            pts = pts - np.outer((pts - X_e3) @ n, n)
            lo, hi = (pts @ R[:, :2]).min(axis=0), (pts @ R[:, :2]).max(axis=0)
            centre = pts[0] + R[:, :2] @ (0.5 * (lo + hi) - R[:, :2].T @ pts[0])
            width = list(np.maximum(1.5 * self.reach, 1.3 * (hi - lo)))
            if len([i for i in range(3) if i not in self.rows]) == 1:  # planar task: a narrow wall
                width[1] = 0.4 * self.reach
            thick = 0.02 * self.reach
            self.root["surface"].set_object(
                mg.Box([width[0], width[1], thick]),
                mg.MeshLambertMaterial(color=_SURFACE_COLOR, opacity=0.45, transparent=True))
            self.root["surface"].set_transform(_homogeneous(R, centre + 0.5 * thick * n))
        else:  # several force directions: mark the rest position only
            self.root["surface"].set_object(mg.Box([4 * r] * 3), mg.MeshLambertMaterial(color=_SURFACE_COLOR))
            self.root["surface"].set_transform(_homogeneous(np.eye(3), X_e3))

        # the force arrow: a unit-length shaft scaled along y, and a cone head
        self._head_len = 6.0 * r
        force = self.root["force"]
        force["shaft"].set_object(mg.Cylinder(1.0, r), mg.MeshLambertMaterial(color=_FORCE_COLOR))
        force["head"].set_object(mg.Cylinder(self._head_len, radiusTop=0.0, radiusBottom=2.5 * r),
                                 mg.MeshLambertMaterial(color=_FORCE_COLOR))
        self._force_visible = True

        # the desired path and the target on it
        if len(self.desired_world) >= 2:
            self._line("desired", self.desired_world, _DESIRED_COLOR)
        self.root["target"].set_object(mg.Sphere(1.5 * r), mg.MeshLambertMaterial(color=_DESIRED_COLOR))
        if len(self.desired_world):
            self.root["target"].set_transform(_homogeneous(np.eye(3), self.desired_world[0]))
        self._trace: list[np.ndarray] = []
        self._chunks = 0
        self.set_camera()

    # --------------------------------------------------------------- geometry
    def _surface_axes(self, n: np.ndarray) -> np.ndarray:
        """Rotation whose z is the normal n and whose y is the task's missing axis
        (when there is one and it lies in the plane)."""
        missing = [i for i in range(3) if i not in self.rows]
        if len(missing) == 1:
            u = np.zeros(3)
            u[missing[0]] = 1.0
            u -= n * float(n @ u)
            if np.linalg.norm(u) > 1e-6:
                u /= np.linalg.norm(u)
                return np.column_stack([np.cross(u, n), u, n])
        return _rotation_from_z(n)

    def to_world(self, X: np.ndarray) -> np.ndarray:
        """Task points (k, m) [m] as world points (k, 3) [m]."""
        P = np.tile(self.base, (len(X), 1))
        P[:, self.rows] = X[:, : len(self.rows)]
        return P

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """World position of the end-effector frame at q (n,) [m]."""
        pin.forwardKinematics(self.model, self.data, self.manifold.from_chart(q))
        return pin.updateFramePlacement(self.model, self.data, self.fid).translation.copy()

    def _line(self, name: str, points: np.ndarray, color: int):
        """A polyline through world points (k, 3) [m], drawn as a thin tube (WebGL draws
        line objects one pixel wide, too thin to see next to the arm)."""
        import meshcat.geometry as mg

        tube = _tube(points, 0.004 * self.reach)
        if tube is None:
            return
        self.root[name].set_object(mg.TriangularMeshGeometry(*tube), mg.MeshBasicMaterial(color=color))

    def _arrow(self, tip: np.ndarray, F_e: np.ndarray):
        """(shaft position, shaft scale, head position, head scale, rotation) of the force arrow."""
        F = np.zeros(3)
        F[self.rows] = F_e[: len(self.rows)]
        L = self.force_scale * float(np.linalg.norm(F))
        if not np.isfinite(L) or L < 1e-4 * self.reach:
            return None
        d = F / np.linalg.norm(F)
        R = pin.Quaternion.FromTwoVectors(_E_Y, d).toRotationMatrix()
        s = min(1.0, L / (2.0 * self._head_len))  # short arrows get a smaller head
        h = s * self._head_len
        shaft_len = L - h
        return (tip - d * (h + 0.5 * shaft_len), (1.0, shaft_len, 1.0), tip - d * 0.5 * h, (s, s, s), R)

    def set_camera(self):
        """Centre the view on the arm, the paths and the force arrow (as long as at the
        largest desired force); look along the missing axis of a planar task. meshcat's
        camera always aims at the viewer's origin, so the scene is shifted to put its
        centre there (and meshcat's grid and axes are hidden)."""
        joints = [self.data.oMi[j].translation for j in range(1, self.model.njoints)]
        pts = [np.zeros(3), self.base, np.array(joints), self._arrow_tail]
        pts += [self.desired_world] if len(self.desired_world) else []
        P = np.vstack(pts) @ self.R_up.T
        centre = 0.5 * (P.min(axis=0) + P.max(axis=0))
        extent = max(float(np.max(P.max(axis=0) - P.min(axis=0))), 0.5 * self.reach)
        missing = [i for i in range(3) if i not in self.rows]
        if len(missing) == 1:
            e = np.zeros(3)
            e[missing[0]] = 1.0
            d = self.R_up @ e
            if abs(d[2]) > 0.9:  # it would look straight down: tilt
                d = d + np.array([0.0, -0.5, 0.0])
            elif d[1] > 0:
                d = -d  # look from -y, so that +x points right
            d = d / np.linalg.norm(d) + np.array([-0.3, 0.0, 0.2])  # a little from the side and above
            d /= np.linalg.norm(d)
        else:
            d = np.array([1.0, -1.2, 0.7])
            d /= np.linalg.norm(d)
        offset = d * 1.2 * extent
        shift = _homogeneous(np.eye(3), -centre)
        self.root.set_transform(shift @ _homogeneous(self.R_up, np.zeros(3)))
        vis = self.viewer.vis
        for node in ("/Grid", "/Axes"):  # the world is turned and shifted; they would mislead
            vis[node].set_property("visible", False)
        vis["/Cameras/default"].set_transform(np.eye(4))
        # the camera position is in three.js coordinates (y up): (x, z, -y)
        vis["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])

    # ------------------------------------------------------------------ frames
    def draw(self, q: np.ndarray, F_e: np.ndarray, X_d: Optional[np.ndarray] = None) -> np.ndarray:
        """Show the arm at q (n,) [rad] and the force F_e [N]; returns the tool's world position [m]."""
        self.robot.display(self.manifold.from_chart(q))
        tip = pin.updateFramePlacement(self.model, self.data, self.fid).translation.copy()
        arrow = self._arrow(tip, F_e)
        force = self.root["force"]
        if arrow is None:
            if self._force_visible:
                force.set_property("visible", False)
                self._force_visible = False
        else:
            p_shaft, s_shaft, p_head, s_head, R = arrow
            force["shaft"].set_transform(_homogeneous(R, p_shaft, s_shaft))
            force["head"].set_transform(_homogeneous(R, p_head, s_head))
            if not self._force_visible:
                force.set_property("visible", True)
                self._force_visible = True
        if X_d is not None and np.all(np.isfinite(X_d)):
            self.root["target"].set_transform(_homogeneous(np.eye(3), self.to_world(np.asarray(X_d)[None, :])[0]))
        return tip

    def add_trace_point(self, p: np.ndarray) -> None:
        """Extend the end-effector trace by one world point [m]; re-sends only the newest chunk."""
        self._trace.append(p)
        if len(self._trace) >= 2:
            self._line(f"trace/{self._chunks}", np.array(self._trace), _TRACE_COLOR)
        if len(self._trace) >= _TRACE_CHUNK:
            self._chunks += 1
            self._trace = [p]

    def show_trace(self, points: np.ndarray) -> None:
        """Draw the whole end-effector trace (k, 3) [m] at once."""
        self.root["trace"].delete()
        if len(points) >= 2:
            self._line("trace/0", points, _TRACE_COLOR)

    def animation(self, q: np.ndarray, F_e: np.ndarray, X_d: np.ndarray, fps: float):
        """A meshcat Animation, one key per row of q (n-vectors, in the chart) [rad], F_e [N], X_d [m]."""
        import meshcat.animation

        anim = meshcat.animation.Animation(default_framerate=fps)
        vm, vd = self.geometry.visual_model, self.robot.visual_data
        names = [self.robot.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in vm.geometryObjects]
        X_d_world = self.to_world(X_d)
        q = self.manifold.from_chart(q)  # (k, nq) configurations
        for i in range(len(q)):
            with anim.at_frame(self.root, i) as frame:
                pin.forwardKinematics(self.model, self.data, q[i])
                pin.updateGeometryPlacements(self.model, self.data, vm, vd)
                for gid, name in enumerate(names):
                    M = vd.oMg[gid]
                    frame[name].set_property("position", "vector3", [float(x) for x in M.translation])
                    frame[name].set_property("quaternion", "quaternion", _xyzw(M.rotation))
                tip = pin.updateFramePlacement(self.model, self.data, self.fid).translation.copy()
                arrow = self._arrow(tip, F_e[i])
                if arrow is None:  # shrink to nothing
                    arrow = (tip, (1e-6, 1e-6, 1e-6), tip, (1e-6, 1e-6, 1e-6), np.eye(3))
                p_shaft, s_shaft, p_head, s_head, R = arrow
                for part, p, s in (("shaft", p_shaft, s_shaft), ("head", p_head, s_head)):
                    node = frame["force"][part]
                    node.set_property("position", "vector3", [float(x) for x in p])
                    node.set_property("quaternion", "quaternion", _xyzw(R))
                    node.set_property("scale", "vector3", [float(x) for x in s])
                if np.all(np.isfinite(X_d_world[i])):
                    frame["target"].set_property("position", "vector3", [float(x) for x in X_d_world[i]])
        return anim


@contextlib.contextmanager
def _quiet_warnings():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def build_scene(viewer: Viewer, cfg, desired: np.ndarray, force_ref: float) -> Scene:
    """The Scene of a scenario config: its robot, environment and task axes."""
    from .scenario import build_environment
    from .schema import as_vector

    rc = cfg.robot
    geometry = load_robot_geometry(cfg.urdf_path(), rc.ee_frame, rc.joints, rc.locked)
    if geometry.skeleton:
        print(f"hpf-pin: viewer: drawing the arm as spheres and cylinders ({geometry.note})", file=sys.stderr)
    # a pose task's first three coordinates are the tool position; the viewer shows those
    axes = ["x", "y", "z"] if rc.task == "pose" else rc.task_axes
    env = build_environment(cfg, 6 if rc.task == "pose" else len(axes))
    k = len(axes)
    q0 = as_vector(rc.q0, geometry.model.nv, "robot.q0")  # one value per DOF
    desired = np.asarray(desired, dtype=float)
    desired = desired.reshape(len(desired), -1)[:, :k] if desired.size else desired
    return Scene(viewer, geometry, axes, rc.gravity, env.X_e[:k], env.U_s[:k], q0, desired, force_ref)


# ------------------------------------------------------------------ live view
@dataclass
class LiveView:
    """``on_step`` hook that streams a run to a Scene.

    Every ``stride`` periods (``fps`` frames per simulated second) it draws one frame;
    the other periods cost one modulo. With ``realtime`` it sleeps before a frame until
    the wall clock catches up with the simulated time, so the run plays at real speed.
    A viewer that stops answering is dropped with one warning; the run goes on.
    """

    scene: Scene
    dt: float  # control period [s]
    fps: float = DEFAULT_FPS  # frames per simulated second
    realtime: bool = True
    stride: int = field(init=False)
    frames: int = field(default=0, init=False)  # frames drawn
    draw_time: float = field(default=0.0, init=False)  # wall time spent drawing [s]
    broken: Optional[str] = field(default=None, init=False)
    _t0: Optional[float] = field(default=None, init=False)
    _last: int = field(default=-1, init=False)

    def __post_init__(self):
        if not self.fps > 0:
            raise ConfigError(f"viewer frame rate must be > 0 frames/s, got {self.fps}")
        self.stride = max(1, int(round(1.0 / (self.fps * self.dt))))

    def __call__(self, k: int, log: dict) -> None:
        if k % self.stride or self.broken is not None:
            return
        if self.realtime:
            now = time.perf_counter()
            if self._t0 is None:
                self._t0 = now - (k + 1) * self.dt
            wait = self._t0 + (k + 1) * self.dt - now
            if wait > 0:
                time.sleep(wait)
        self.draw(k, log)

    def draw(self, k: int, log: dict) -> None:
        """Draw row k of the log."""
        if self.broken is not None or k == self._last:
            return
        c0 = time.perf_counter()
        try:
            tip = self.scene.draw(log["q"][k], log["F_e"][k], log["X_d"][k])
            self.scene.add_trace_point(tip)
        except KeyboardInterrupt:
            self.broken = "interrupted"
            raise
        except Exception as exc:
            self.broken = f"{type(exc).__name__}: {exc}"
            print(f"hpf-pin: viewer stopped drawing: {self.broken}", file=sys.stderr)
            return
        self._last = k
        self.frames += 1
        self.draw_time += time.perf_counter() - c0

    def finish(self, result) -> None:
        """Draw the last logged period (the run's end, or where it stopped)."""
        if result.steps and self.broken is None:
            self.draw(result.steps - 1, result.arrays)


def desired_path(refs, duration: float, points: int = 400) -> np.ndarray:
    """X_d(t) [m] at ``points`` times over [0, duration] s, shape (points, m)."""
    return np.array([refs.position(t)[0] for t in np.linspace(0.0, duration, points)])


def force_reference(refs, duration: float, points: int = 400) -> float:
    """The largest desired force magnitude over the run [N]."""
    return float(max(np.linalg.norm(refs.force(t)[0]) for t in np.linspace(0.0, duration, points)))


def live_view(viewer: Viewer, cfg, sim, fps: float = DEFAULT_FPS, realtime: bool = True) -> LiveView:
    """A LiveView of ``sim`` (built from ``cfg``); pass it as ``Simulation.run(on_step=...)``."""
    duration = float(sim.duration)
    scene = build_scene(viewer, cfg, desired_path(sim.refs, duration), force_reference(sim.refs, duration))
    return LiveView(scene, sim.dt, fps, realtime)


# ------------------------------------------------------------------ replay
def load_run(run_dir: str | Path):
    """(config, arrays) of a run saved by ``hpf-pin run``: DIR/config.yaml and DIR/log.npz."""
    from .config import load_config

    run_dir = Path(run_dir)
    cfg_path, log_path = run_dir / "config.yaml", run_dir / "log.npz"
    for p in (cfg_path, log_path):
        if not p.is_file():
            raise ConfigError(f"{run_dir} is not a saved run: {p.name} is missing")
    cfg = load_config(cfg_path)
    with np.load(log_path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    for key in ("t", "q", "F_e", "X_d", "X"):
        if key not in arrays:
            raise ConfigError(f"{log_path}: array {key!r} is missing")
    return cfg, arrays


def replay(viewer: Viewer, run_dir: str | Path, fps: float = DEFAULT_FPS) -> Scene:
    """Load a saved run into the viewer as an animation (play and scrub in the viewer's
    controls), ``fps`` frames per simulated second, played back at real speed."""
    if not fps > 0:
        raise ConfigError(f"--fps must be > 0 frames/s, got {fps}")
    cfg, a = load_run(run_dir)
    n = len(a["t"])
    if n == 0:
        raise ConfigError(f"{run_dir}: the log is empty")
    dt = float(a["t"][1] - a["t"][0]) if n > 1 else float(cfg.simulation.dt)
    stride = max(1, int(round(1.0 / (fps * dt))))
    idx = np.unique(np.r_[np.arange(0, n, stride), n - 1])
    F_d = a.get("F_d")
    force_ref = float(np.nanmax(np.abs(F_d))) if F_d is not None and np.any(np.isfinite(F_d)) else 1.0
    scene = build_scene(viewer, cfg, a["X_d"], force_ref)
    scene.draw(a["q"][0], a["F_e"][0], a["X_d"][0])
    scene.root["force"].set_property("visible", True)  # the animation scales it instead
    tips = []
    for q in a["q"][:: max(1, stride // 2)]:
        tips.append(scene.ee_position(q))
    tips.append(scene.ee_position(a["q"][-1]))
    scene.show_trace(np.array(tips))
    anim = scene.animation(a["q"][idx], a["F_e"][idx], a["X_d"][idx], fps=1.0 / (stride * dt))
    viewer.vis.set_animation(anim, play=True, repetitions=1)
    return scene
