"""Meshcat: the live view of a run, and the replay of a saved one.

    server.py          the meshcat server subprocess and the client (Viewer) that draws into it
    meshcat_server.py  the server program itself (``python -m hpf_pin.viz.meshcat_server``)
    geometry.py        the arm's model and visual geometry from its URDF, or a skeleton
    shapes.py          rotations, transforms and tube meshes
    scene.py           the scene: arm, surface, force arrow, desired path and trace
    live.py            the live view, an ``on_step`` hook of Simulation.run
    replay.py          a saved run folder as a meshcat animation

meshcat (and ``pinocchio.visualize``) is imported only inside the functions here, so a
run without a viewer never loads it.
"""

from .geometry import RobotGeometry, load_robot_geometry, package_dirs, skeleton_geometry
from .live import LiveView, desired_path, force_reference, live_view
from .replay import replay
from .scene import DEFAULT_FPS, ROOT, Scene, build_scene
from .server import MeshcatServer, Viewer, open_viewer, start_server

__all__ = [
    "DEFAULT_FPS",
    "ROOT",
    "LiveView",
    "MeshcatServer",
    "RobotGeometry",
    "Scene",
    "Viewer",
    "build_scene",
    "desired_path",
    "force_reference",
    "live_view",
    "load_robot_geometry",
    "open_viewer",
    "package_dirs",
    "replay",
    "skeleton_geometry",
    "start_server",
]
