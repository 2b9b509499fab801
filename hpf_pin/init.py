"""``hpf-pin init``: a commented, runnable scenario config for any fixed-base serial arm.

From a URDF (or an example-robot-data name) :func:`scenario_for` picks

- the tool frame (a TCP or tool frame the URDF names, else the end of the chain);
- the serial chain from the base to it; grippers, fingers and other branches are locked;
- an initial configuration q0 away from the joint limits and from singularities, with
  the tool above the base at a moderate reach, that leaves room in the effort limits;
- the task axes the arm can move along (the range of its position Jacobian at q0);
- a plane 5 mm from the tool: a table below it when the arm can press down strongly,
  else a wall across the horizontal axis it can push hardest along; and a force target
  it can hold there with margin;

and makes the scenario as hard as the shipped presets: nominal masses +-20 %, centres of
mass shifted, viscous friction and a disturbance of the paper's form. The observer's and
the controller's gains are written as ``auto`` (derived from the model when the scenario
is built). :func:`write_config` writes the commented YAML.
"""

from __future__ import annotations

import math
import os
import re
import textwrap
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin
import yaml

from . import init_sensors
from .errors import ConfigError
from .guards import MAX_URDF_BYTES, read_text, readable_file
from .limits import FLOOR, RATIO_MAX, SIZE, V_RATIO_MAX, V_TIP, Limits, judge_limits, set_limits
from .names import name_tokens, nearest_hint
from .robot import reduced

__all__ = ["InitResult", "Variant", "scenario_for", "write_config", "q_from_angles", "angles_from_q", "search_box"]

GRAVITY = (0.0, 0.0, -9.81)  # [m/s^2] world gravity of the generated scenario
MARGIN = 0.2  # q0 stays in the middle 60 % of each finite joint range
GAP = 0.005  # [m] distance of the plane from the tool at q0
STIFFNESS = 1.0e4  # [N/m]
RADIUS = 0.02  # [m] circle radius (sine amplitude for a planar arm)
FREQUENCY = 0.2  # [Hz]
SMOOTH_START = 0.5  # [s] task.smooth_start: the references start from rest, as the arm does
G_SHARE = 0.5  # |G(q0)| below 50 % of each effort limit
FORCE_SHARE = 0.3  # F_d = 0.3 F_hold ...
FORCE_MIN_SHARE = 0.1  # ... and at least 0.1 F_hold
TORQUE_BUDGET = 0.5  # |J^T d| F_d + |G| + disturbance below 50 % of each effort limit
DISTURBANCE_SHARE = 0.03  # disturbance amplitude: 3 % of the effort limit
IDLE_SHARE = 0.05  # a joint whose position-Jacobian column at q0 is below 5 % of the largest is locked
FRICTION_RATE = 20.0  # [1/s] viscous friction at most this times M_jj(q0) (and effort / 30)
DOWN_SHARE = 0.25  # push down when the arm holds there at least this share of its best axis' force
SAMPLES = 3000  # random candidates of the q0 search
REFINE = 400  # local steps after it
SEED = 0
DISTINCT = 0.25  # q0 candidates differ by at least 25 % of a joint's search range in some joint

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# frame names of a tool frame, best first (token sequences, see name_tokens)
TOOL_NAMES = [("tcp",), ("tool", "0"), ("tool", "frame"), ("tool",), ("eef",), ("end", "effector"),
              ("endeffector",), ("ee",), ("gripper", "frame"), ("grasp", "frame"), ("grasp",), ("flange",),
              ("tip",), ("effector",), ("gripper",), ("hand",), ("palm",)]
_TOOL_WORDS = {w for pattern in TOOL_NAMES for w in pattern} - {"0", "frame", "end"}
# words of a sensor's (or an indicator's) frame: never the tool frame when one comes after the name's last tool
# word ("right_hand_range_link" is a range sensor on the hand; "wrist_ft_tool_link" is the tool after the sensor)
SENSOR_WORDS = {"sensor", "sensors", "range", "rangefinder", "camera", "cam", "imu", "laser", "lidar", "depth",
                "optical", "rgb", "rgbd", "ir", "infrared", "sonar", "ultrasonic", "ultrasound", "tof", "radar",
                "ft", "fts", "wrench", "accelerometer", "accel", "gyro", "gyroscope", "magnetometer", "barometer",
                "gps", "kinect", "xtion", "realsense", "stereo", "lens", "scan", "scanner", "hokuyo", "velodyne",
                "microphone", "mic", "led", "marker", "mocap", "tactile", "taxel", "skin"}
_GRIPPER_WORDS = {"gripper", "finger", "fingers", "jaw", "thumb", "knuckle", "claw", "hand"}  # locked joints
_FINGER_WORDS = _GRIPPER_WORDS - {"gripper", "hand"}  # frames not taken as the tool frame
_PRISMATIC = re.compile(r"^JointModel(P[XYZ]|PrismaticUnaligned)$")


# ------------------------------------------------------------------ the result
@dataclass(frozen=True)
class InitResult:
    """A generated scenario: the config mapping, its commented YAML and the facts chosen."""

    data: dict  # the config, ready for yaml (yaml.safe_load(yaml_text) == data)
    yaml_text: str  # the commented YAML
    robot: str  # as given: an example-robot-data name or a URDF path
    urdf: Path
    name: str  # config name, <robot>_init
    ee_frame: str
    ee_reason: str
    joints: tuple  # actuated joints, base to tool
    locked: dict  # locked joint -> value [rad or m] (1-DOF joints; others at their neutral)
    q0: tuple  # [rad or m], one per DOF (a continuous joint's angle)
    manipulability: float  # sqrt(det(J J^T)) of the task rows at q0
    singular_values: tuple  # of the 3-D position Jacobian at q0 [m/rad]
    task_axes: tuple
    tool_position: tuple  # world position of the tool frame at q0 [m]
    normal: tuple  # (m,) the plane normal, the direction the tool pushes in (task coordinates)
    normal_axis: str  # e.g. "-z"
    F_hold: float  # [N] force the arm can hold along the normal at q0
    F_hold_axes: dict  # axis -> F_hold [N] for every task axis
    F_d: float  # [N] force target
    gravity_ratio: tuple  # |G_j(q0)| / effort_j per joint
    effort: tuple  # effort limits used [N m or N] (estimated where the URDF gives none)
    effort_given: tuple  # True where the URDF gives the effort limit
    notes: dict = field(default_factory=dict, repr=False)  # what the comments are made from


@dataclass(frozen=True)
class Variant:
    """What the bounded search of :mod:`hpf_pin.init_search` may change; the defaults are init's first
    candidate."""

    q0_rank: int = 0  # the q0 search's best distinct candidate (0), or the next-best ones (1, 2, ...)
    force_scale: float = 1.0  # F_d times this (not with --target-force)
    radius: float = RADIUS  # [m] of the circle (the sine's amplitude)
    damping_bandwidth: Optional[float] = None  # auto_gains.damping_bandwidth (None: the autogains' C_D)
    observer_bandwidth: Optional[float] = None  # auto_gains.observer_bandwidth (None: C_O)
    learning_scale: float = 1.0  # the networks' learning rates (observer.gamma, controller.gamma) times this


# ------------------------------------------------------------------ names
def _has_sequence(tokens: list[str], seq: tuple) -> bool:
    k = len(seq)
    return any(tuple(tokens[i:i + k]) == seq for i in range(len(tokens) - k + 1))


def _says_gripper(name: str) -> bool:
    return bool(_GRIPPER_WORDS & set(name_tokens(name)))


def says_sensor(name: str) -> bool:
    """A sensor's frame: a sensor word after the name's last tool word (force-torque too)."""
    tokens = name_tokens(name)
    last_tool = max((i for i, t in enumerate(tokens) if t in _TOOL_WORDS), default=-1)
    rest = tokens[last_tool + 1:]
    return bool(SENSOR_WORDS.intersection(rest)) or _has_sequence(rest, ("force", "torque"))


# ------------------------------------------------------------------ the joint tree
def _ancestors(model: pin.Model, jid: int) -> list[int]:
    """Joint ids from the base to ``jid`` (inclusive); the universe (0) left out."""
    out = []
    while jid > 0:
        out.append(jid)
        jid = model.parents[jid]
    return out[::-1]


def _is_gripper_dof(model: pin.Model, jid: int) -> bool:
    """A gripper/finger/jaw joint that hangs from an arm joint (not, e.g., a finger robot's own joints)."""
    if not _says_gripper(model.names[jid]):
        return False
    return any(not _says_gripper(model.names[a]) for a in _ancestors(model, jid)[:-1])


def arm_ends(model: pin.Model) -> list[int]:
    """The last joints of the arm's chains once gripper joints are left out (one for a serial arm): of the chains
    whose end carries a tool-named frame if any do (not a leg, a head or a wheel), the longest."""
    arm = [j for j in range(1, model.njoints) if not _is_gripper_dof(model, j)]
    if not arm:
        raise ConfigError("robot: the URDF has no actuated joint (every joint is fixed)")
    leaves = [j for j in arm if not any(model.parents[k] == j for k in arm)]
    ends = [j for j in leaves if _named_tool(model, j) is not None] or leaves
    depth = {j: len(_ancestors(model, j)) for j in ends}
    return [j for j in ends if depth[j] == max(depth.values())]


def _frames_at(model: pin.Model, end: int) -> list[int]:
    """Ids of the frames fixed to joint ``end`` that could be its tool frame: named once (a name two frames
    share, a link and its fixed joint, cannot be looked up), not a sensor's, not a finger's unless all are."""
    kinds = (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT, pin.FrameType.OP_FRAME)
    count = Counter(f.name for f in model.frames)
    here = [i for i, f in enumerate(model.frames)
            if f.parentJoint == end and f.type in kinds and count[f.name] == 1 and not says_sensor(f.name)]
    return [i for i in here if not _FINGER_WORDS & set(name_tokens(model.frames[i].name))] or here


def _frame_depth(model: pin.Model, i: int) -> int:
    """Fixed links and joints between frame ``i`` and its joint: the further along, the nearer the tool."""
    depth = 0
    while model.frames[i].type != pin.FrameType.JOINT and depth < len(model.frames):
        i, depth = model.frames[i].parentFrame, depth + 1
    return depth


def _named_tool(model: pin.Model, end: int) -> Optional[tuple[int, tuple]]:
    """(frame id, the TOOL_NAMES pattern it matches) of the best-named tool frame at ``end``, or None.

    The earliest pattern wins; among its frames, the furthest along the fixed links, a link before a joint."""
    cands = _frames_at(model, end)
    for pattern in TOOL_NAMES:
        hits = [i for i in cands if _has_sequence(name_tokens(model.frames[i].name), pattern)]
        if hits:
            best = max(hits, key=lambda i: (_frame_depth(model, i), model.frames[i].type == pin.FrameType.BODY))
            return best, pattern
    return None


def tool_frame_at(model: pin.Model, end: int) -> tuple[str, str]:
    """(frame, why): the best-named tool frame fixed to joint ``end``, else its furthest body (not a sensor)."""
    named = _named_tool(model, end)
    if named is not None:
        like = re.sub(r"_(?=[0-9])", "", "_".join(named[1]))
        return (model.frames[named[0]].name,
                f"the URDF's tool frame ('{like}') at the end of the chain, fixed to {model.names[end]}")
    count = Counter(f.name for f in model.frames)
    shared = sorted({f.name for f in model.frames if f.parentJoint == end and count[f.name] > 1})
    note = f" ({', '.join(shared)} names two frames, so it cannot be looked up)" if shared else ""
    cands = _frames_at(model, end)
    bodies = [i for i in cands if model.frames[i].type == pin.FrameType.BODY] or cands
    if bodies:
        last = max(reversed(bodies), key=lambda i: _frame_depth(model, i))  # the furthest; of those, the last
        return model.frames[last].name, (f"the last body of the chain (fixed to {model.names[end]}); "
                                         f"the URDF names no tool frame{note}")
    if count[model.names[end]] == 1:
        return model.names[end], f"the last joint of the chain; the URDF names no frame after {model.names[end]}"
    raise ConfigError(f"robot.ee_frame (--ee): no frame with a unique name is fixed to {model.names[end]!r}; "
                      "name the tool frame with --ee")


def _tools_of(model: pin.Model, ends: list[int]) -> list[str]:
    """The tool frame at each end (its joint's name where none can be looked up)."""
    tools = []
    for j in ends:
        try:
            tools.append(tool_frame_at(model, j)[0])
        except ConfigError:
            tools.append(model.names[j])
    return tools


def suggested_tool_frames(model: pin.Model) -> list[str]:
    """The tool frame ``init`` takes without --ee ([one]); for a tree, the tool frame of each chain it would name."""
    ends = arm_ends(model)
    return [tool_frame_at(model, ends[0])[0]] if len(ends) == 1 else _tools_of(model, ends)


def _default_hint(model: pin.Model) -> str:
    """What init takes without --ee, for an error about a wrong --ee ("" when it takes nothing)."""
    try:
        tools = suggested_tool_frames(model)
    except ConfigError:
        return ""
    return f"; without --ee init takes {tools[0]}" if len(tools) == 1 else f"; the tool frames of its chains: {tools}"


def _given_tool_frame(model: pin.Model, ee: str) -> str:
    """``ee``, checked: a frame of the URDF, named once, moved by a joint."""
    if not model.existFrame(ee):
        near = nearest_hint(ee, [f.name for f in model.frames], "frames")
        raise ConfigError(f'--ee: frame "{ee}" is not a frame of the URDF; {near}{_default_hint(model)}')
    shared = [f for f in model.frames if f.name == ee]
    if len(shared) > 1:
        raise ConfigError(f'--ee: {len(shared)} frames of the URDF are named "{ee}" (a link and its joint); '
                          "a tool frame's name must be unique to be looked up: pick another")
    if shared[0].parentJoint == 0:
        raise ConfigError(f'--ee: frame "{ee}" is fixed to the base; no joint moves it')
    return ee


def choose_tool_frame(model: pin.Model, ee: Optional[str]) -> tuple[str, str]:
    """(tool frame name, why it was chosen): ``ee`` if given, else a named tool frame at the arm's end."""
    if ee is not None:
        return _given_tool_frame(model, ee), "given with --ee"
    ends = arm_ends(model)
    if len(ends) > 1:
        raise ConfigError(f"robot.ee_frame (--ee): the URDF is a tree with {len(ends)} chains of "
                          f"{len(_ancestors(model, ends[0]))} joints (ending at {[model.names[j] for j in ends]}); "
                          f"name the tool frame with --ee, e.g. one of {_tools_of(model, ends)}")
    return tool_frame_at(model, ends[0])


def _lock_value(model: pin.Model, jid: int) -> float:
    """0 if inside the joint's limits, else the middle of its range [rad or m]."""
    iq = model.joints[jid].idx_q
    lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi) or lo <= 0.0 <= hi:
        return 0.0
    return round(0.5 * (lo + hi), 4)


def _check_chain_joint(model: pin.Model, jid: int, tool: str, field_name: str) -> None:
    jm = model.joints[jid]
    kind = jm.shortname()
    if kind in ("JointModelFreeFlyer", "JointModelPlanar"):
        raise ConfigError(f"{field_name}: joint {model.names[jid]!r} on the chain to {tool!r} is a floating base "
                          f"({kind}); only fixed-base arms are supported")
    if jm.nv != 1 or jm.nq not in (1, 2):
        raise ConfigError(f"{field_name}: joint {model.names[jid]!r} on the chain to {tool!r} ({kind}) has "
                          f"nq={jm.nq}, nv={jm.nv}; only revolute, continuous and prismatic joints are supported")


def split_chain(model: pin.Model, tool: str, field_name: str) -> tuple[list[int], dict[str, float], list[int]]:
    """(chain joint ids base to tool, {locked 1-DOF joint: value}, ids of every joint to lock)."""
    chain = _ancestors(model, model.frames[model.getFrameId(tool)].parentJoint)
    # a fingertip named with --ee: its finger joints are locked, the arm moves it
    while len(chain) > 1 and _is_gripper_dof(model, chain[-1]):
        chain.pop()
    for j in chain:
        _check_chain_joint(model, j, tool, field_name)
    lock_ids = [j for j in range(1, model.njoints) if j not in chain]
    locked = {model.names[j]: _lock_value(model, j) for j in lock_ids if model.joints[j].nq == 1}
    return chain, locked, lock_ids


def reduced_model(model: pin.Model, lock_ids: list[int], locked: dict[str, float],
                  field_name: str = "robot") -> pin.Model:
    """The chain alone: every joint in ``lock_ids`` fixed at ``locked`` (others at their neutral)."""
    if not lock_ids:
        out = pin.Model(model)
    else:
        q_ref = pin.neutral(model)
        for name, value in locked.items():
            jm = model.joints[model.getJointId(name)]
            if _is_continuous(jm):  # an angle [rad] -> (cos, sin)
                q_ref[jm.idx_q:jm.idx_q + 2] = (math.cos(value), math.sin(value))
            else:
                q_ref[jm.idx_q] = value
        try:
            out = reduced(model, lock_ids, q_ref)
        except (ValueError, RuntimeError) as exc:  # e.g. a joint named like a link
            names = [model.names[j] for j in lock_ids]
            raise ConfigError(f"{field_name}: Pinocchio cannot lock the joints off the chain {names}: "
                              f"{str(exc).strip().splitlines()[0]}") from None
    out.gravity.linear = np.array(GRAVITY)
    return out


# ------------------------------------------------------------------ configurations
def _is_continuous(jm) -> bool:
    return jm.nq == 2 and jm.nv == 1


def q_from_angles(model: pin.Model, angles) -> np.ndarray:
    """Pinocchio configuration (nq) from one value per DOF (nv): cos/sin for continuous joints."""
    angles = np.asarray(angles, dtype=float)
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        a = angles[jm.idx_v]
        if _is_continuous(jm):
            q[jm.idx_q:jm.idx_q + 2] = (math.cos(a), math.sin(a))
        else:
            q[jm.idx_q] = a
    return q


def angles_from_q(model: pin.Model, q) -> np.ndarray:
    """One value per DOF from a Pinocchio configuration: atan2(sin, cos) for continuous joints."""
    out = np.zeros(model.nv)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if _is_continuous(jm):
            out[jm.idx_v] = math.atan2(q[jm.idx_q + 1], q[jm.idx_q])
        else:
            out[jm.idx_v] = q[jm.idx_q]
    return out


def search_box(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, limited) per DOF of the q0 search [rad or m].

    A finite range keeps its middle 60 %, and at most one turn around its middle; a
    continuous or unlimited revolute joint gets [-pi, pi]. ``limited`` marks the DOFs
    whose URDF limits bound them.
    """
    lo, hi, limited = np.zeros(model.nv), np.zeros(model.nv), np.zeros(model.nv, dtype=bool)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        iv, iq = jm.idx_v, jm.idx_q
        a, b = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if _is_continuous(jm) or not (np.isfinite(a) and np.isfinite(b) and a < b):
            half = 0.1 if _PRISMATIC.match(jm.shortname()) else math.pi
            lo[iv], hi[iv] = -half, half
            continue
        mid, span = 0.5 * (a + b), b - a
        lo[iv] = max(a + MARGIN * span, mid - math.pi)
        hi[iv] = min(b - MARGIN * span, mid + math.pi)
        limited[iv] = True
    return lo, hi, limited


# ------------------------------------------------------------------ the arm at a configuration
@dataclass(frozen=True)
class _Pose:
    angles: np.ndarray  # (n,) [rad or m]
    p: np.ndarray  # (3,) tool position [m]
    J: np.ndarray  # (3, n) position Jacobian, LOCAL_WORLD_ALIGNED [m/rad]
    G: np.ndarray  # (n,) gravity torque [N m]
    min_joint_height: float  # [m] lowest joint origin above the base
    approach: np.ndarray  # (3,) unit direction the tool points in


class _Arm:
    """The chain model with its tool frame: what q0, the axes and the force are chosen from."""

    def __init__(self, model: pin.Model, tool: str):
        self.model, self.data = model, model.createData()
        self.fid = model.getFrameId(tool)
        self.n = model.nv
        e = np.asarray(model.effortLimit, dtype=float).copy()
        self.effort_given = np.isfinite(e) & (e > 0)
        self._e = np.where(self.effort_given, e, 0.0)
        self.lo, self.hi, self.limited = search_box(model)
        self.range_lo = np.where(self.limited, _dof_limits(model)[0], 0.0)
        self.range_hi = np.where(self.limited, _dof_limits(model)[1], 1.0)
        g = np.asarray(GRAVITY)
        self.up = -g / np.linalg.norm(g)
        self.reach = max_reach(model, self.fid)  # [m]
        pin.forwardKinematics(model, self.data, pin.neutral(model))
        self.base = self.data.oMi[1].translation.copy()  # the first joint's origin, fixed [m]

    def effort(self, G: np.ndarray) -> np.ndarray:
        """Effort limits [N m or N]: the URDF's, or 2 |G| + 1 where it gives none."""
        return np.where(self.effort_given, self._e, 2.0 * np.abs(G) + 1.0)

    def pose(self, angles: np.ndarray) -> _Pose:
        model, data, fid = self.model, self.data, self.fid
        q = q_from_angles(model, angles)
        pin.computeJointJacobians(model, data, q)
        oMf = pin.updateFramePlacement(model, data, fid)
        J = pin.getFrameJacobian(model, data, fid, _LWA)[:3].copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        heights = [float(self.up @ data.oMi[j].translation) for j in range(1, model.njoints)]
        return _Pose(np.array(angles, dtype=float), oMf.translation.copy(), J, G, min(heights), self._approach(oMf))

    def _approach(self, oMf: pin.SE3) -> np.ndarray:
        """Unit direction the tool points in: from the nearest joint origin 1 cm or more
        upstream to the tool (its z axis if there is none)."""
        p = oMf.translation
        for j in range(self.model.njoints - 1, 0, -1):
            v = p - self.data.oMi[j].translation
            if np.linalg.norm(v) >= 0.01:
                return v / np.linalg.norm(v)
        return oMf.rotation[:, 2].copy()

    def radial(self, p: np.ndarray) -> np.ndarray:
        """Horizontal vector from the first joint's vertical axis to ``p`` [m]."""
        v = p - self.base
        return v - (v @ self.up) * self.up


def _dof_limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if not _is_continuous(jm):
            lo[jm.idx_v], hi[jm.idx_v] = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
    return lo, hi


def max_reach(model: pin.Model, fid: int) -> float:
    """Length of the chain from the first joint to the tool frame [m] (prismatic travel included)."""
    length = float(np.linalg.norm(model.frames[fid].placement.translation))
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if j > 1:
            length += float(np.linalg.norm(model.jointPlacements[j].translation))
        if _PRISMATIC.match(jm.shortname()):
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            length += float(max(abs(lo), abs(hi))) if np.isfinite(lo) and np.isfinite(hi) else 0.1
    return max(length, 1e-3)


# ------------------------------------------------------------------ q0
#: Constraints of the q0 search, tightest first; the first level some candidate meets is used:
#: (max |G|/effort, min tool height / reach, joints above the base, reach band / max reach).
LEVELS = [
    (0.4, 0.1, True, (0.4, 0.8)),
    (0.4, 0.1, False, (0.3, 0.9)),
    (0.4, None, False, (0.2, 0.95)),
    (G_SHARE, None, False, (0.0, 1.0)),
]


@dataclass(frozen=True)
class _Search:
    pose: _Pose
    rank: int  # rank of the position Jacobian over the samples
    w: float  # product of its `rank` largest singular values at q0
    level: int  # index into LEVELS
    samples: int
    vertical: bool  # the arm can move its tool up and down (the height rules apply)


def _features(arm: _Arm, pose: _Pose, rank: int) -> dict:
    s = np.linalg.svd(pose.J, compute_uv=False)
    e = arm.effort(pose.G)
    g_ratio = float(np.max(np.where(arm.effort_given, np.abs(pose.G) / e, 0.0)))
    u = np.where(arm.limited, (2 * pose.angles - arm.range_lo - arm.range_hi) / (arm.range_hi - arm.range_lo), 0.0)
    f_lim = float(np.exp(np.mean(np.log(np.clip(1.0 - u**2, 1e-9, None)))))
    radial = arm.radial(pose.p)
    rho = float(np.linalg.norm(radial))
    out_dir = radial / rho if rho > 1e-9 else np.zeros(3)
    f_dir = 0.8 + 0.2 * max(0.0, float(-arm.up @ pose.approach), 0.7 * float(out_dir @ pose.approach))
    w = float(np.prod(s[:rank]))
    return {"w": w, "g_ratio": g_ratio, "height": float(arm.up @ pose.p),
            "min_joint_height": pose.min_joint_height, "rho": rho,
            "score": w * f_lim * f_dir * (1.0 - g_ratio)}


def _feasible(f: dict, level: int, reach: float, vertical: bool) -> bool:
    g_max, h_min, joints_above, (r_lo, r_hi) = LEVELS[level]
    if f["g_ratio"] >= g_max or not (r_lo * reach <= f["rho"] <= r_hi * reach):
        return False
    if vertical and h_min is not None and f["height"] < h_min * reach:
        return False
    return not (vertical and joints_above and f["min_joint_height"] < -0.01 * reach)


def _ranked(arm: _Arm, ok: list[int], feats: list[dict], poses: list) -> list[int]:
    """The candidates ``ok`` by score, best first, each differing from every better one by at least
    DISTINCT of a joint's search range in some joint."""
    span = np.where(arm.hi > arm.lo, arm.hi - arm.lo, 1.0)
    out: list[int] = []
    for i in sorted(ok, key=lambda k: -feats[k]["score"]):
        if all(np.max(np.abs(poses[i].angles - poses[j].angles) / span) >= DISTINCT for j in out):
            out.append(i)
    return out


def search_q0(arm: _Arm, samples: int = SAMPLES, refine: int = REFINE, seed: int = SEED,
              field_name: str = "robot", pick: int = 0) -> _Search:
    """Seeded search of the box for the best score among the candidates that meet the tightest level;
    ``pick`` > 0 starts from the next-best distinct candidates instead (LookupError past the last)."""
    rng = np.random.default_rng(seed)
    span = arm.hi - arm.lo
    poses = [arm.pose(a) for a in rng.uniform(arm.lo, arm.hi, (samples, arm.n))]
    tol = 1e-4 * arm.reach
    rank = max(int(np.sum(np.linalg.svd(p.J, compute_uv=False) > tol)) for p in poses)
    if rank == 0:
        raise ConfigError(f"{field_name}: the tool frame does not move with the chain's joints")
    heights = [float(arm.up @ p.p) for p in poses]
    vertical = max(heights) - min(heights) > 0.05 * arm.reach  # the arm can move its tool up and down
    feats = [_features(arm, p, rank) for p in poses]
    for level in range(len(LEVELS)):
        ok = [i for i, f in enumerate(feats) if _feasible(f, level, arm.reach, vertical)]
        if ok:
            break
    else:
        raise ConfigError(f"{field_name}: no configuration in the middle 60 % of the joint ranges holds the arm's "
                          f"weight with |G| below {G_SHARE:.0%} of the effort limits")
    if pick == 0:
        i = max(ok, key=lambda k: feats[k]["score"])
    else:
        ranked = _ranked(arm, ok, feats, poses)
        if pick >= len(ranked):
            raise LookupError(f"{len(ranked)} distinct q0 candidates")
        i = ranked[pick]
    best, score = poses[i], feats[i]["score"]
    for k in range(refine):  # local steps, shrinking from 10 % to 0.5 % of each range
        sigma = 0.1 * (1.0 - k / refine) + 0.005
        cand = arm.pose(np.clip(best.angles + rng.normal(0.0, sigma, arm.n) * span, arm.lo, arm.hi))
        f = _features(arm, cand, rank)
        if f["score"] > score and _feasible(f, level, arm.reach, vertical):
            best, score = cand, f["score"]
    q0 = np.clip(np.round(best.angles, 4), np.ceil(arm.lo * 1e4) / 1e4, np.floor(arm.hi * 1e4) / 1e4) + 0.0
    pose = arm.pose(q0)
    return _Search(pose, rank, _features(arm, pose, rank)["w"], level, samples + refine, vertical)


def lock_idle(full: pin.Model, arm: "_Arm", found: "_Search", chain: list[int], locked: dict[str, float],
              lock_ids: list[int], tool: str, field_name: str):
    """Lock the chain joints that do not move the tool point at q0 (a position task cannot use them).

    Their position-Jacobian column is below IDLE_SHARE of the largest (a last joint whose axis
    runs through the tool point, say): only the null-space term would hold them, and they are
    usually the lightest joints of the arm. Returns (arm, search, chain, lock_ids, idle names).
    """
    col = np.linalg.norm(found.pose.J, axis=0)
    idle = [k for k in range(arm.n) if col[k] < IDLE_SHARE * col.max()]
    if not idle or arm.n - len(idle) < 2:  # keep at least two actuated joints
        return arm, found, chain, lock_ids, []
    idle_ids = [chain[k] for k in idle]
    for k, jid in zip(idle, idle_ids):
        locked[full.names[jid]] = round(float(found.pose.angles[k]), 4) + 0.0
    chain = [j for j in chain if j not in idle_ids]
    lock_ids = sorted(lock_ids + idle_ids)
    arm = _Arm(reduced_model(full, lock_ids, locked, field_name), tool)
    keep = [k for k in range(len(found.pose.angles)) if k not in idle]
    pose = arm.pose(found.pose.angles[keep])
    rank = int(np.sum(np.linalg.svd(pose.J, compute_uv=False) > 1e-4 * arm.reach))
    found = replace(found, pose=pose, rank=rank, w=_features(arm, pose, rank)["w"])
    return arm, found, chain, lock_ids, [full.names[j] for j in idle_ids]


# ------------------------------------------------------------------ axes, plane, force
def task_axes_at(J: np.ndarray) -> tuple[tuple[str, ...], np.ndarray]:
    """(world axes the tool can move along, singular values of J [m/rad]).

    m = the number of significant singular values (above 1e-3 of the largest), capped by
    n; the axes are the m world axes nearest to the range of J.
    """
    U, s, _ = np.linalg.svd(J)
    m = min(int(np.sum(s > 1e-3 * s[0])), J.shape[1])
    along = np.linalg.norm(U[:, :m], axis=1)  # |projection| of each world axis onto the range
    rows = sorted(np.argsort(-along, kind="stable")[:m])
    return tuple("xyz"[r] for r in rows), s


def holding_force(J: np.ndarray, G: np.ndarray, effort: np.ndarray, d: np.ndarray) -> float:
    """Force [N] the arm can hold along the unit world direction ``d``: min_j (effort_j - |G_j|) / |(J^T d)_j|."""
    Jd = np.abs(J.T @ d)
    moving = Jd > 1e-9
    if not np.any(moving):
        return 0.0
    return float(max(0.0, np.min((effort[moving] - np.abs(G[moving])) / Jd[moving])))


def _unit(axis: str) -> np.ndarray:
    d = np.zeros(3)
    d["xyz".index(axis)] = 1.0
    return d


def choose_normal(arm: _Arm, pose: _Pose, axes: tuple) -> tuple[str, dict]:
    """(signed axis the tool pushes along, e.g. "-z", {axis: F_hold [N]}).

    Down (-z) when the arm holds there at least a quarter of its best force along any task axis;
    otherwise the horizontal task axis it holds most along, pushing away from the base.
    """
    effort = arm.effort(pose.G)
    F = {a: holding_force(pose.J, pose.G, effort, _unit(a)) for a in axes}
    horizontal = [a for a in axes if a != "z"]
    if "z" in axes and (not horizontal or F["z"] >= DOWN_SHARE * max(F.values())):
        return "-z", F
    a = max(horizontal, key=lambda k: F[k])
    out = arm.radial(pose.p)["xyz".index(a)]
    return ("+" if out >= 0 else "-") + a, F


def _signed_unit(axis: str) -> np.ndarray:
    return (-1.0 if axis[0] == "-" else 1.0) * _unit(axis[1])


def round_sig(x: float, digits: int = 2, up: bool = False) -> float:
    """``x`` rounded (or, with ``up``, rounded up) to ``digits`` significant digits."""
    if x == 0 or not np.isfinite(x):
        return float(x)
    if not up:
        return float(f"{x:.{digits}g}")
    unit = 10.0 ** (math.floor(math.log10(abs(x))) - digits + 1)
    return float(f"{math.ceil(x / unit - 1e-9) * unit:.{digits}g}")


def force_target(F_hold: float, Jd: np.ndarray, G: np.ndarray, effort: np.ndarray, A: np.ndarray,
                 target: Optional[float] = None) -> tuple[float, str]:
    """(F_d [N], why): 0.3 F_hold, capped so |J^T d| F_d + |G| + A < 50 % of each effort, at least 0.1 F_hold."""
    if target is not None:
        if not (np.isfinite(target) and target > 0):
            raise ConfigError(f"--target-force: must be a force > 0 [N], got {target:g}")
        if target > F_hold:
            raise ConfigError(f"--target-force: {target:g} N exceeds the {F_hold:.3g} N the arm can hold "
                              "along the plane normal at q0")
        return float(target), "given with --target-force"
    moving = np.abs(Jd) > 1e-9
    room = TORQUE_BUDGET * effort[moving] - np.abs(G[moving]) - A[moving]
    cap = float(np.min(room / np.abs(Jd[moving])))
    F = FORCE_SHARE * F_hold
    why = f"{FORCE_SHARE:g} x the holding force"
    if cap < F:
        F, why = cap, (f"capped so |J^T d| F_d + |G| + disturbance stays below {TORQUE_BUDGET:.0%} "
                       "of every effort limit")
    if F < FORCE_MIN_SHARE * F_hold:
        F, why = FORCE_MIN_SHARE * F_hold, f"{FORCE_MIN_SHARE:g} x the holding force (the effort budget is tight)"
    F_d = round_sig(F)
    if F_d < FORCE_MIN_SHARE * F_hold:  # rounding must not take it below the floor
        F_d = round_sig(FORCE_MIN_SHARE * F_hold, up=True)
    return F_d, why


# ------------------------------------------------------------------ the config sections
def _link_masses(xml: str) -> dict[str, float]:
    """URDF link name -> mass [kg]."""
    out = {}
    for link in ET.fromstring(xml).iter("link"):
        mass = link.find("inertial/mass")
        try:
            out[link.get("name")] = float(mass.get("value", 0.0)) if mass is not None else 0.0
        except ValueError:
            out[link.get("name")] = 0.0
    return out


def perturbed_links(full: pin.Model, chain: list[int], xml: str) -> list[str]:
    """Links with mass > 0 in the URDF that the chain moves, base to tool (the URDF's names)."""
    masses, moving, out = _link_masses(xml), set(chain), []
    for f in full.frames:
        if f.type == pin.FrameType.BODY and f.name not in out and masses.get(f.name, 0.0) > 0.0 \
                and moving & set(_ancestors(full, f.parentJoint)):
            out.append(f.name)
    return out


def nominal_section(links: list[str]) -> dict:
    """Masses +-20 % alternating, every centre of mass shifted 1 cm along x of its link frame."""
    out = {"all_links": {"com_shift": [0.01, 0.0, 0.0]}}
    if links:
        out["links"] = {name: {"mass_scale": 1.2 if i % 2 == 0 else 0.8} for i, name in enumerate(links)}
    return out


def plant_section(effort: np.ndarray, given: np.ndarray, G: np.ndarray,
                  M_diag: np.ndarray) -> tuple[dict, np.ndarray]:
    """(plant config, disturbance amplitudes A [N m]): viscous effort/30 in [0.05, 5] N m s/rad, but at
    most FRICTION_RATE M_jj(q0) (a light joint gets light friction: its rate b/M stays at 20 1/s or below);
    the paper's -A cos(5t), A sin(5t), ... with A = 3 % of the effort limit (of |G(q0)| without one)."""
    viscous = [round_sig(float(min(np.clip(e / 30.0, 0.05, 5.0), FRICTION_RATE * m)))
               for e, m in zip(effort, M_diag)]
    A = np.array([round_sig(DISTURBANCE_SHARE * float(e if g else abs(t))) for e, g, t in zip(effort, given, G)])
    dist = []
    for j, a in enumerate(A):
        if j % 2 == 0:  # -A cos(5 t)
            dist.append({"type": "sine", "amplitude": -float(a) + 0.0, "omega": 5.0, "phase": "pi/2"})
        else:  # A sin(5 t)
            dist.append({"type": "sine", "amplitude": float(a), "omega": 5.0})
    return {"viscous": viscous, "disturbance": dist, "substeps": 2, "integrator": "rk4"}, A


def task_section(X0: list[float], point: list[float], axes: tuple, normal_axis: str, F_d: float,
                 radius: float = RADIUS) -> dict:
    """A 1 s force ramp to F_d, then held; a circle of ``radius`` [m] (2 cm) at 0.2 Hz through X0 in the
    plane (a sine of that amplitude along the one in-plane axis of a planar arm); the normal coordinate
    constant."""
    k = axes.index(normal_axis[1])
    in_plane = [i for i in range(len(axes)) if i != k]
    position = []
    for i in range(len(axes)):
        if i == k:
            position.append({"type": "constant", "value": point[k]})
        elif len(in_plane) == 2 and i == in_plane[0]:  # R cos(w t) + X0 - R
            position.append({"type": "sine", "amplitude": radius, "frequency": FREQUENCY, "phase": "pi/2",
                             "offset": round(X0[i] - radius, 4) + 0.0})
        else:  # R sin(w t) + X0
            position.append({"type": "sine", "amplitude": radius, "frequency": FREQUENCY, "offset": X0[i]})
    force = [{"type": "ramp", "start": 0.0, "end": F_d, "t0": 0.0, "t1": 1.0}]
    return {"force": force, "position": position, "smooth_start": SMOOTH_START}


def methods_sections(n: int, m: int) -> tuple[dict, dict]:
    """The paper's NNO and HPFTC, every model-dependent gain ``auto``; K_np only for a redundant arm."""
    rbf = {"layout": "ranges", "nodes": 20, "width": 0.5, "q_ranges": "auto", "v_range": "auto"}
    observer = {"type": "nno", "K1": "auto", "K2": "auto", "gamma": 50.0, "psi_M": 1.0e-8, "rho": "auto",
                "robust": {"type": "sat", "phi": "auto"}, "rbf": dict(rbf), "integrator": "semi_implicit",
                "innovation": "current"}
    controller = {"type": "hpftc", "K_pp": "auto", "K_fp": "auto", "K_d": "auto", "gamma": 50.0, "rho": "auto",
                  "robust": {"type": "sat", "phi": "auto"}, "rbf": dict(rbf)}
    if n > m:
        controller["K_np"] = "auto"
    return observer, controller


SIMULATION = {"duration": 10.0, "dt": 0.001, "settle_time": 2.0, "settle_from": "contact",
              "controller_kinematics": "actual", "clip_torque": False}


# ------------------------------------------------------------------ YAML with comments
COMMENT_COLUMN = 40
_BLOCK = {"nominal.links", "observer.rbf"}  # nested mappings written as blocks (others in flow style)
_ANCHORS = {"observer.rbf": "rbf"}
_ALIASES = {"controller.rbf": "observer.rbf"}


def flow(value) -> str:
    """``value`` as one line of YAML (flow style), quoted where YAML needs it."""
    text = yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=1 << 20, allow_unicode=True)
    text = text.strip()
    return text[:-3].rstrip() if text.endswith("\n...") else text


LINE_WIDTH = 100  # a comment that makes its line longer goes above it, wrapped
_wrap = partial(textwrap.wrap, break_long_words=False, break_on_hyphens=False)


def _line(text: str, comment: Optional[str]) -> str:
    if not comment:
        return text
    line = f"{text:<{COMMENT_COLUMN}}# {comment}" if len(text) < COMMENT_COLUMN else f"{text}  # {comment}"
    if len(line) <= LINE_WIDTH:
        return line
    pad = " " * (len(text) - len(text.lstrip()))
    wrapped = _wrap(comment, LINE_WIDTH - len(pad) - 2)
    return "\n".join([f"{pad}# {w}" for w in wrapped] + [text])


def _emit(out: list[str], mapping: dict, path: str, indent: int, comments: dict, root: dict) -> None:
    pad = "  " * indent
    for key, value in mapping.items():
        p = f"{path}.{key}" if path else key
        if indent == 0 and isinstance(value, dict):
            out.append("")
        before = comments.get(p + ":before")
        if before:
            out.extend(f"{pad}# {w}" for w in _wrap(before, LINE_WIDTH - len(pad) - 2))
        c = comments.get(p)
        if p in _ALIASES and value == _lookup(root, _ALIASES[p]):
            out.append(_line(f"{pad}{key}: *{_ANCHORS[_ALIASES[p]]}", c))
        elif isinstance(value, dict) and (indent == 0 or p in _BLOCK):
            anchor = f" &{_ANCHORS[p]}" if p in _ANCHORS else ""
            out.append(_line(f"{pad}{key}:{anchor}", c))
            _emit(out, value, p, indent + 1, comments, root)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            out.append(_line(f"{pad}{key}:", c))
            out.extend(_line(f"{pad}  - {flow(v)}", comments.get(f"{p}.{i}")) for i, v in enumerate(value))
        else:
            out.append(_line(f"{pad}{key}: {flow(value)}", c))


def _lookup(data: dict, path: str):
    for key in path.split("."):
        data = data.get(key) if isinstance(data, dict) else None
    return data


def render_yaml(data: dict, header: list[str], comments: dict) -> str:
    """The config as YAML: ``header`` lines first, then each key with its comment.

    ``comments`` maps a dotted key (``robot.q0``, ``task.position.2``) to its line's
    comment (put above the line, wrapped, when it would make the line too long), and
    ``key:before`` to a paragraph above it.
    """
    out = [f"# {h}" if h else "#" for h in header]
    _emit(out, data, "", 0, comments, data)
    text = "\n".join(out).rstrip() + "\n"
    if yaml.safe_load(text) != data:  # pragma: no cover - a bug in the emitter, not in the input
        raise RuntimeError("hpf_pin.init: the written YAML does not read back as the config")
    return text


# ------------------------------------------------------------------ the generator
def _resolve(robot: str) -> tuple[Path, dict, str, str, str]:
    """(URDF path, robot.name or robot.urdf entry, field name, label, where it comes from)."""
    from .descriptions import find_robot, robots_dir

    path = Path(robot)
    if robot.endswith(".urdf") or os.sep in robot or "/" in robot or path.is_file():
        path = readable_file(path, "robot: URDF file", "URDF", MAX_URDF_BYTES).resolve()
        return path, {"urdf": str(path)}, "robot.urdf", path.stem, str(path)
    path = find_robot(robot)
    try:
        where = f"example-robot-data's {path.relative_to(robots_dir()).as_posix()}"
    except ValueError:
        where = str(path)
    return path, {"name": robot}, "robot.name", robot, where


def _load(path: Path, field_name: str) -> tuple[pin.Model, str]:
    from .errors import ModelError
    from .robot import parse_urdf

    try:
        xml = read_text(path, f"{field_name}: file", "URDF", MAX_URDF_BYTES)
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{field_name}: {str(path)!r}: cannot be read as text ({exc})") from None
    try:
        model = parse_urdf(xml, f"{field_name}: the URDF {str(path)!r}")
        ET.fromstring(xml)
    except ModelError as exc:
        raise ConfigError(str(exc)) from None
    except ET.ParseError as exc:
        raise ConfigError(f"{field_name}: the URDF {str(path)!r} does not parse: {exc}") from None
    return model, xml


def _with_limits(full: pin.Model, arm: "_Arm", limits: Limits, lock_ids: list[int], locked: dict,
                 tool: str, field_name: str) -> tuple[pin.Model, "_Arm"]:
    """(full model, chain) with the physics-based limits (3 significant digits) written in place of the
    URDF's where those are placeholders or missing (see hpf_pin.limits); unchanged otherwise."""
    if not (limits.effort_replaced or limits.velocity_replaced):
        return full, arm
    full = pin.Model(full)
    rounded = lambda x: np.array([round_sig(float(v), 3) for v in x])  # noqa: E731
    e_new = limits.effort_placeholder | ~np.isfinite(limits.effort_urdf)
    effort = np.where(e_new, rounded(limits.effort_physics), limits.effort_urdf)
    velocity = np.where(limits.velocity_placeholder, rounded(limits.velocity_physics), limits.velocity_urdf)
    set_limits(full, list(arm.model.names)[1:], effort if limits.effort_replaced else None,
               velocity if limits.velocity_replaced else None)
    return full, _Arm(reduced_model(full, lock_ids, locked, field_name), tool)


def _choose(robot: str, ee: Optional[str], target_force: Optional[float], variant: Variant = Variant()) -> dict:
    """Every choice of the scenario, as plain facts."""
    urdf, source, field_name, label, where = _resolve(robot)
    full, xml = _load(urdf, field_name)
    tool, ee_reason = choose_tool_frame(full, ee)
    chain, locked, lock_ids = split_chain(full, tool, field_name)
    if len(chain) < 2:
        raise ConfigError(f"--ee: the chain from the base to {tool!r} has {len(chain)} joint; hpf-pin needs at least "
                          "two actuated joints: name a frame further down the arm with --ee")
    arm = _Arm(reduced_model(full, lock_ids, locked, field_name), tool)
    limits = judge_limits(arm.model, arm.fid)
    limit_joints = list(arm.model.names)[1:]
    full, arm = _with_limits(full, arm, limits, lock_ids, locked, tool, field_name)
    found = search_q0(arm, field_name=field_name, pick=variant.q0_rank)
    arm, found, chain, lock_ids, idle = lock_idle(full, arm, found, chain, locked, lock_ids, tool, field_name)
    pose = found.pose
    axes, s = task_axes_at(pose.J)
    normal_axis, F_axes = choose_normal(arm, pose, axes)
    d = _signed_unit(normal_axis)
    effort = arm.effort(pose.G)
    M_diag = np.diag(pin.crba(arm.model, arm.data, q_from_angles(arm.model, pose.angles)))
    plant, A = plant_section(effort, arm.effort_given, pose.G, M_diag)
    F_hold = F_axes[normal_axis[1]]
    F_d, force_why = force_target(F_hold, pose.J.T @ d, pose.G, effort, A, target_force)
    if target_force is None and variant.force_scale != 1.0:
        F_d = round_sig(F_d * variant.force_scale)
        force_why = f"{force_why}, then x {variant.force_scale:g} (init's trial)"
    rows = ["xyz".index(a) for a in axes]
    X0 = [round(float(pose.p[r]), 4) + 0.0 for r in rows]
    normal = [float(d[r]) + 0.0 for r in rows]
    point = [round(x + GAP * nk, 4) + 0.0 for x, nk in zip(X0, normal)]
    J_task = pose.J[rows]
    return dict(
        robot=robot, urdf=urdf, source=source, field=field_name, label=label, where=where,
        full=full, xml=xml, tool=tool, ee_reason=ee_reason, chain=chain, locked=locked, lock_ids=lock_ids,
        arm=arm, found=found, pose=pose, idle=idle, axes=axes, s=s, normal_axis=normal_axis, F_axes=F_axes,
        effort=effort, plant=plant, A=A, F_hold=F_hold, F_d=F_d, force_why=force_why, X0=X0, normal=normal,
        point=point, manipulability=float(np.sqrt(max(np.linalg.det(J_task @ J_task.T), 0.0))),
        torque_ratio=float(np.max((np.abs(pose.J.T @ d) * F_d + np.abs(pose.G)) / effort)),
        g_ratio=np.abs(pose.G) / effort,
        joints=[full.names[j] for j in chain],
        links=perturbed_links(full, chain, xml),
        limits=limits, limit_joints=limit_joints, variant=variant,
    )


def _safe_name(text: str) -> str:
    out = re.sub(r"[^A-Za-z0-9_.+-]", "_", text) or "arm"
    return out if out[0].isalnum() else "r" + out


def _describe(f: dict) -> str:
    push = "down" if f["normal_axis"] == "-z" else f"along {f['normal_axis']}"
    cm = f"{f['variant'].radius * 100:g} cm"
    motion = (f"a {cm} circle" if len(f["axes"]) == 3 else
              f"a {cm} sine along {[a for a in f['axes'] if a != f['normal_axis'][1]][0]}"
              if len(f["axes"]) == 2 else "a fixed point")
    return (f"{f['label']} presses {f['F_d']:g} N {push} on a plane (k = 1e4 N/m) and tracks {motion} "
            f"at 0.2 Hz (written by hpf-pin init)")


def _config(f: dict) -> dict:
    """The scenario mapping from the facts."""
    arm, pose = f["arm"], f["pose"]
    robot = dict(f["source"])
    robot["ee_frame"] = f["tool"]
    if f["lock_ids"]:
        robot["joints"] = list(f["joints"])
        if f["locked"]:
            robot["locked"] = dict(f["locked"])
    robot.update(gravity=list(GRAVITY), task="position", task_axes=list(f["axes"]),
                 q0=[float(a) for a in pose.angles], v0=[0.0] * arm.n)
    if f["limits"].effort_replaced:
        robot["effort_limit"] = [float(x) for x in arm.model.effortLimit]
    if f["limits"].velocity_replaced:
        robot["velocity_limit"] = [float(x) for x in arm.model.velocityLimit]
    observer, controller = methods_sections(arm.n, len(f["axes"]))
    for section in (observer, controller):
        section["gamma"] = round_sig(section["gamma"] * f["variant"].learning_scale, 3)
    environment = {"type": "plane", "point": f["point"], "normal": f["normal"], "stiffness": STIFFNESS,
                   "unilateral": True}
    return {
        "name": f"{_safe_name(f['label'])}_init",
        "description": _describe(f),
        "robot": robot,
        "nominal": nominal_section(f["links"]),
        "environment": environment,
        "plant": f["plant"],
        "task": task_section(f["X0"], f["point"], f["axes"], f["normal_axis"], f["F_d"], f["variant"].radius),
        "observer": observer,
        "controller": controller,
        "simulation": dict(SIMULATION),
        **_auto_gains_section(f["variant"]),
    }


def _auto_gains_section(variant: Variant) -> dict:
    """``auto_gains`` when the search changed a bandwidth (else nothing: the autogains' constants)."""
    out = {k: getattr(variant, k) for k in ("damping_bandwidth", "observer_bandwidth")
           if getattr(variant, k) is not None}
    return {"auto_gains": out} if out else {}


def _n(x: float) -> str:
    """``x`` to 3 significant digits, without an exponent for forces like 1030 N."""
    return f"{round_sig(float(x), 3):g}"


def _g3(values) -> str:
    return ", ".join(_n(v) for v in values)


def _pointing(arm: _Arm, pose: _Pose) -> str:
    a, radial = pose.approach, arm.radial(pose.p)
    rho = np.linalg.norm(radial)
    if -arm.up @ a > 0.7:
        return "pointing down"
    if rho > 1e-9 and radial @ a / rho > 0.7:
        return "pointing forward"
    return f"pointing along ({_g3(a)})"


def _robot_comments(f: dict) -> dict:
    arm, pose, found = f["arm"], f["pose"], f["found"]
    m, s = len(f["axes"]), f["s"]
    dropped = ["", " No candidate kept every joint above the base, so that rule was dropped.",
               " No candidate met the height rule, so it was dropped.",
               " No candidate met the reach band or the height rule, so they were dropped."][found.level]
    g_max, _, _, (r_lo, r_hi) = LEVELS[found.level]
    rho = np.linalg.norm(arm.radial(pose.p))
    above = ", and above the base" if found.vertical and LEVELS[found.level][1] is not None else ""
    missing = sorted(set("xyz") - set(f["axes"]))
    return {
        "robot.name": f["where"],
        "robot.urdf": "the URDF (a relative path is relative to this file)",
        "robot.ee_frame": f["ee_reason"],
        "robot.joints": "the chain from the base to the tool frame",
        "robot.locked": ("off the chain (gripper, fingers, other branches): held inside their limits [rad or m]"
                         + (f"; {', '.join(f['idle'])}: on the chain but not moving the tool point at q0 (Jacobian "
                            f"column below {IDLE_SHARE:.0%} of the largest), so a position task cannot use "
                            "them: held at q0" if f["idle"] else "")),
        "robot.gravity": "[m/s^2]",
        "robot.task_axes": (f"m = {m}: the position Jacobian at q0 has rank {m} (singular values "
                            f"{_g3(s[:m])} m/rad)" + (f"; the arm cannot move along {missing}" if m < 3 else "")),
        "robot.q0:before": (
            f"q0 [rad{', m' if any(_PRISMATIC.match(j.shortname()) for j in arm.model.joints[1:]) else ''}]: "
            f"the best of {found.samples} seeded candidates in the middle 60 % of each joint range (one turn "
            "for continuous joints), scored by the manipulability sqrt(det(J J^T)) of the position Jacobian "
            f"({f['manipulability']:.3g} here) times a joint-limit factor. The tool is at ({_g3(pose.p)}) m, "
            f"{_pointing(arm, pose)}, at {rho / arm.reach:.0%} of the chain's length ({arm.reach:.3g} m) from "
            f"the base axis (kept within {r_lo:.0%}-{r_hi:.0%}{above}). |G(q0)| is at most "
            f"{np.max(f['g_ratio']):.0%} of an effort limit (kept below {g_max:.0%}).{dropped}"),
        "robot.v0": "[rad/s]",
    }


def _scaled(f: dict) -> str:
    scale = f["variant"].learning_scale
    return "" if scale == 1.0 else f" (x {scale:g}: init's trial lowered the learning rate)"


def _limit_comments(f: dict) -> dict:
    """Comments on robot.effort_limit and robot.velocity_limit: the rule that replaced the URDF's values."""
    L, out = f["limits"], {}
    k = [f["limit_joints"].index(j) for j in f["joints"]]
    if L.effort_placeholder:
        out["robot.effort_limit"] = (
            f"[N m or N] the URDF's effort limits ({_g3(L.effort_urdf[k])}) are placeholders: even the relatively "
            f"weakest joint's is {_n(L.min_ratio)} x the largest gravity torque on it over the workspace "
            f"({_g3(L.holding[k])}), above the {RATIO_MAX:g} x of docs/gains.md; here {L.safety:.3g} x that torque "
            f"({SIZE:g} m / the reach, {L.reach:.3g} m), at least {FLOOR:.1%} of the largest")
    elif L.effort_replaced:
        missing = [j for j, e in zip(f["joints"], L.effort_urdf[k]) if not np.isfinite(e)]
        out["robot.effort_limit"] = (
            f"[N m or N] the URDF gives no effort limit for {missing}: {L.safety:.3g} x the largest gravity torque "
            f"on the joint over the workspace stands in (at least {FLOOR:.1%} of the largest; docs/gains.md); the "
            "others are the URDF's")
    if L.velocity_replaced:
        names = [j for j, p in zip(f["joints"], L.velocity_placeholder[k]) if p]
        given = ", ".join("none" if not np.isfinite(v) else _n(v) for v in L.velocity_urdf[k])
        out["robot.velocity_limit"] = (
            f"[rad/s or m/s] the URDF's velocity limits ({given}) of {names} are placeholders (absent, or above "
            f"{V_RATIO_MAX:g} x the stand-in): min({V_TIP:g} m/s / the tool's largest distance from the joint's "
            "axis, 2 pi rad/s) stands in (docs/gains.md)")
    return out


def _surface_comment(f: dict) -> str:
    F = f["F_axes"]
    if f["normal_axis"] == "-z":
        best = max(F, key=F.get)
        return (f"a table {GAP * 1e3:g} mm below the tool at q0: pushing down it holds {_n(F['z'])} N, at "
                f"least {DOWN_SHARE:.0%} of what it holds along its best axis ({_n(F[best])} N along {best})")
    down = f"; down only {_n(F['z'])} N" if "z" in F else ""
    return (f"a wall {GAP * 1e3:g} mm from the tool at q0, across the horizontal axis it can push hardest "
            f"along, away from the base ({_n(F[f['normal_axis'][1]])} N{down})")


def _command(f: dict) -> str:
    """The `hpf-pin init` command line that writes this scenario (--ee and --target-force where given)."""
    ee = f" --ee {f['tool']}" if f["ee_reason"] == "given with --ee" else ""
    force = f" --target-force {f['F_d']:g}" if f["force_why"] == "given with --target-force" else ""
    return f"hpf-pin init {f['robot']}{ee}{force}{init_sensors.flag(f.get('profile'))}"


def _comments(f: dict, data: dict) -> tuple[list[str], dict]:
    """(header lines, comments by dotted key) that say why each value was chosen."""
    push = "down" if f["normal_axis"] == "-z" else f"along {f['normal_axis']}"
    motion = _describe(f).split(" tracks ")[1].replace(" (written by hpf-pin init)", "")
    cm = f"{f['variant'].radius * 100:g} cm"
    header = _wrap(
        f"Written by `{_command(f)}` from {f['where']}. The tool ({f['tool']}) presses "
        f"{f['F_d']:g} N {push} on a plane {GAP * 100:g} cm from it at q0 (k = 1e4 N/m) while it tracks "
        f"{motion} on it. Observer and controller are the paper's NNO + HPFTC; their gains are `auto`, "
        f"derived from the model when the scenario is built.{init_sensors.header(f.get('profile'))} Every other "
        "value was chosen from the URDF at q0; the comments say how. Edit any of them.", LINE_WIDTH - 2)
    holds = ", ".join(f"{a}: {_n(F)} N" for a, F in f["F_axes"].items())
    no_limit = [n for n, g in zip(f["joints"], f["arm"].effort_given) if not g]
    c = _robot_comments(f)
    c.update(_limit_comments(f))
    c.update({
        "nominal": "masses +-20 % alternating on every link with mass that the chain moves; every centre of "
                   "mass shifted 1 cm along x of its link frame",
        "environment": _surface_comment(f),
        "environment.point": f"[m] the tool at q0, plus {GAP * 1e3:g} mm along the normal",
        "environment.normal": f"the tool pushes {push}; it can hold, along each axis at q0: {holds}",
        "environment.stiffness": "[N/m]",
        "plant:before": (
            "Viscous friction effort/30 clipped to [0.05, 5] N m s/rad per joint, and a bounded disturbance "
            "of the paper's form (-A cos 5t, A sin 5t, ... alternating) with A = 3 % of each effort limit."
            + (f" The URDF gives no effort limit for {no_limit}: 2 |G(q0)| + 1 N m stands in, and A = 3 % of "
               "|G(q0)|." if no_limit else "")),
        "plant.viscous": "[N m s/rad]",
        "plant.disturbance": "[N m]",
        "task.force": (f"F_d = {f['F_d']:g} N by a 1 s ramp, then held: {f['force_why']}. The arm holds "
                       f"{_n(f['F_hold'])} N along the normal at q0; |J^T d| F_d + |G| reaches "
                       f"{f['torque_ratio']:.0%} of an effort limit"),
        "task.position": (f"a circle of radius {cm} at 0.2 Hz in the plane, through the start point"
                          if len(f["axes"]) == 3 else f"a {cm} sine at 0.2 Hz in the plane, from the start point"),
        f"task.position.{f['axes'].index(f['normal_axis'][1])}": "along the normal: force-controlled, not tracked",
        "task.smooth_start": (f"[s] the references' clock starts at rest, as the arm does, and reaches full rate "
                              f"at {SMOOTH_START:g} s (they then run {SMOOTH_START / 2:g} s late). Without it the "
                              "circle's and the ramp's initial rates meet the arm at rest as a step in s^, which K_d "
                              "turns into a step of the first torque. 0: off"),
        "observer": "the paper's NNO; `auto`: derived from the nominal model and dt when the scenario is built",
        "observer.gamma": "Gamma_o^-1" + _scaled(f),
        "observer.innovation": "x~1 from the newest q",
        "controller": "the paper's HPFTC; `auto`: derived from the nominal model, k and dt when built",
        "controller.gamma": "Gamma_c^-1" + _scaled(f),
        "controller.K_np": f"hold the initial posture in the null space (n = {f['arm'].n} > m = {len(f['axes'])})",
        "simulation.settle_from": "metrics over t >= contact + 2 s",
        "simulation.clip_torque": "limits are reported; set true to clip to them",
    })
    c.update(init_sensors.comments(f.get("profile")))
    return header, c


def scenario_for(robot: str, ee: Optional[str] = None, target_force: Optional[float] = None,
                 variant: Variant = Variant(), sensors: Optional[str] = None) -> InitResult:
    """A commented scenario for ``robot`` (an example-robot-data name or a URDF path).

    ``ee`` names the tool frame (default: chosen from the URDF); ``target_force`` [N]
    overrides the force target (it must be > 0 and at most what the arm can hold);
    ``variant``: what init's bounded search changed (hpf_pin.init_search); ``sensors``: a
    sensor profile's name (hpf_pin.init_sensors).
    """
    profile = init_sensors.read(sensors)
    f = _choose(robot, ee, target_force, variant)
    f["profile"] = profile
    data = init_sensors.apply(_config(f), profile)
    header, comments = _comments(f, data)
    pose, arm = f["pose"], f["arm"]
    notes = {"search_level": f["found"].level, "samples": f["found"].samples, "rank": f["found"].rank,
             "torque_ratio": f["torque_ratio"], "force_why": f["force_why"], "reach": arm.reach,
             "approach": tuple(float(x) for x in pose.approach), "header": header, "comments": comments,
             "limits": f["limits"], "limit_joints": f["limit_joints"], "variant": variant}
    return InitResult(
        data=data, yaml_text=render_yaml(data, header, comments), robot=robot, urdf=f["urdf"],
        name=data["name"], ee_frame=f["tool"], ee_reason=f["ee_reason"], joints=tuple(f["joints"]),
        locked=dict(f["locked"]) if f["lock_ids"] else {}, q0=tuple(float(a) for a in pose.angles),
        manipulability=f["manipulability"], singular_values=tuple(float(x) for x in f["s"]),
        task_axes=tuple(f["axes"]), tool_position=tuple(float(x) for x in pose.p), normal=tuple(f["normal"]),
        normal_axis=f["normal_axis"], F_hold=float(f["F_hold"]),
        F_hold_axes={a: float(F) for a, F in f["F_axes"].items()}, F_d=float(f["F_d"]),
        gravity_ratio=tuple(float(x) for x in f["g_ratio"]), effort=tuple(float(x) for x in f["effort"]),
        effort_given=tuple(bool(np.isfinite(f["limits"].effort_urdf[f["limit_joints"].index(j)]))
                           for j in f["joints"]), notes=notes,
    )


def write_config(result: InitResult, path: str | Path, overwrite: bool = False) -> Path:
    """Write ``result``'s YAML to ``path``; an existing file is kept unless ``overwrite``.

    A ``robot.urdf`` path is written relative to the config's folder when that is short
    (at most two ``..``), as the config loader resolves it against that folder.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise ConfigError(f"--out: {str(path)!r} exists; pass --overwrite to replace it")
    text = result.yaml_text
    urdf = result.data["robot"].get("urdf")
    if urdf is not None:
        rel = os.path.relpath(urdf, path.resolve().parent)
        if Path(rel).parts[:3].count("..") < 3:
            text = text.replace(f"  urdf: {flow(urdf)}", f"  urdf: {flow(Path(rel).as_posix())}", 1)
    from .runfolder import write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, text)  # atomically
