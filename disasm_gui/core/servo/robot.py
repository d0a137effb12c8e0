"""The robot arm: a URDF loaded with Pinocchio, with the camera added as a frame.

``robot.urdf`` is a bundled name (``ur5``, ``panda``: ``resources/robots/<name>.urdf``) or a
URDF path relative to the product file. The camera frame is ``tip_frame · hand_eye``.
World = the URDF root link (the robot base frame of SPEC §1).

Jacobians are Pinocchio's ``LOCAL`` ones: the 6×n map from q̇ to the frame's spatial
velocity [v; ω] expressed in the frame itself, the order vx, vy, vz, wx, wy, wz of the
interaction matrix. The manipulability ω_r = sqrt(det(J Jᵀ)) does not depend on the frame
of the last body the Jacobian is taken at (the two Jacobians differ by an adjoint, whose
determinant is 1).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin

from ..product import files, paths
from ..product.model import FREE_CAMERA, Robot
from ..product.problems import Problem
from .urdfcheck import zero_axis_problem

CAMERA_FRAME = "camera"
MAX_URDF_BYTES = 16 * 1024 * 1024


class RobotError(Exception):
    """A robot that cannot be loaded or used; the message says where and what."""


bundled_robots = paths.bundled_robots


def resolve_urdf(name: str, base_dir=None) -> Path:
    """The URDF file for ``robot.urdf``: a bundled name, or a path relative to base_dir."""
    if not name:
        raise RobotError("robot.urdf is empty")
    path = paths.find_urdf(name, base_dir)
    if path is not None:
        return path
    tried = Path(name) if Path(name).is_absolute() or base_dir is None else Path(base_dir) / name
    known = ", ".join(bundled_robots())
    raise RobotError(f"robot.urdf: '{name}' is neither a bundled robot ({known}) nor a file ({tried})")


@dataclass
class RobotModel:
    """A loaded arm: the Pinocchio model with its camera frame, limits and home.

    The methods below use the one ``data`` and are for one thread at a time; the servo loop
    makes its own Pinocchio data, so a model can be shared by computations in several threads.
    """

    name: str
    urdf_path: str
    urdf_text: str
    model: object  # pin.Model
    data: object  # pin.Data
    tip_frame: str
    camera_frame_id: int
    joint_id: int  # the joint carrying the camera frame
    jMc: np.ndarray  # 4×4 placement of the camera frame in that joint's frame
    lower: np.ndarray  # joint position limits (n,)
    upper: np.ndarray
    home: np.ndarray  # (n,)
    joint_names: list
    chain: Optional["Chain"] = None  # numpy kinematics of many q at once (None: Pinocchio only)

    @property
    def n(self) -> int:
        return int(self.model.nv)

    def digest(self) -> str:
        """A hash of the URDF text (what the kinematics depend on)."""
        return hashlib.sha256(self.urdf_text.encode("utf-8")).hexdigest()

    def kinematics(self, q) -> tuple:
        """(wMc 4×4, J_c 6×n LOCAL) for joint positions q: one forward pass."""
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getFrameJacobian(self.model, self.data, self.camera_frame_id, pin.LOCAL)
        wMj = self.data.oMi[self.joint_id].homogeneous
        return wMj @ self.jMc, J

    def camera_pose(self, q) -> np.ndarray:
        """wMc(q) = wMtip(q) · hand_eye, 4×4."""
        return self.kinematics(q)[0]

    def frame_pose(self, q, frame: str) -> np.ndarray:
        """World pose (4×4) of any frame of the model."""
        if not self.model.existFrame(frame):
            raise RobotError(f"robot has no frame '{frame}'")
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous.copy()

    def camera_jacobian(self, q) -> np.ndarray:
        """6×n Jacobian of the camera frame in the camera frame (pin.LOCAL)."""
        return self.kinematics(q)[1]

    def within_limits(self, q) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))


def manipulability(J) -> float:
    """Yoshikawa's ω_r = sqrt(det(J Jᵀ)) of a 6×n Jacobian (|det J| when n = 6)."""
    J = np.asarray(J, dtype=float)
    if J.shape[0] == J.shape[1]:
        return abs(float(np.linalg.det(J)))
    return math.sqrt(max(float(np.linalg.det(J @ J.T)), 0.0))


def load_robot(robot: Robot, base_dir=None) -> RobotModel:
    """Load ``robot`` (an arm) with Pinocchio and add the camera frame from hand_eye."""
    path = resolve_urdf(robot.urdf, base_dir)
    try:
        text = files.read_bytes(path, MAX_URDF_BYTES, "URDF").decode("utf-8")
    except files.InputFileError as exc:
        raise RobotError(f"robot.urdf: {path}: {exc}") from None
    except UnicodeDecodeError:
        raise RobotError(f"robot.urdf: cannot read {path}: not a UTF-8 text file") from None
    return build_robot(text, robot, name=robot.urdf, urdf_path=str(path))


def build_robot(urdf_text: str, robot: Robot, name: str = "robot", urdf_path: str = "") -> RobotModel:
    """A RobotModel from URDF text and the product's robot settings."""
    where = urdf_path or name
    try:
        model = pin.buildModelFromXML(urdf_text)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad XML
        raise RobotError(f"{where}: not a usable URDF ({_first_line(exc)})")
    zero_axis = zero_axis_problem(urdf_text)
    if zero_axis:
        raise RobotError(f"{where}: {zero_axis}")
    if model.nq != model.nv:
        raise RobotError(
            f"{where}: only revolute and prismatic joints are supported "
            f"(continuous or floating joints found)"
        )
    if model.nv == 0:
        raise RobotError(f"{where}: the URDF has no movable joint")
    tip = robot.tip_frame
    if not model.existFrame(tip):
        names = ", ".join(f.name for f in model.frames if f.name != "universe")
        raise RobotError(f"robot.tip_frame: '{tip}' is not a frame of {where} (frames: {names})")
    tip_id = model.getFrameId(tip)
    tip_frame = model.frames[tip_id]
    hand_eye = pin.SE3(robot.hand_eye.matrix())
    placement = tip_frame.placement * hand_eye
    camera_id = model.addFrame(
        pin.Frame(CAMERA_FRAME, tip_frame.parentJoint, tip_id, placement, pin.FrameType.OP_FRAME)
    )
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    home = np.asarray(robot.home, dtype=float).reshape(-1)
    if home.shape[0] != model.nv:
        raise RobotError(
            f"robot.home: {home.shape[0]} values for a robot with {model.nv} joints ({where})"
        )
    if not np.all(np.isfinite(home)):
        raise RobotError("robot.home: values must be finite")
    joint_names = [model.names[i] for i in range(1, model.njoints)]
    jMc = placement.homogeneous.copy()
    chain = kinematic_chain(model, int(tip_frame.parentJoint), jMc)
    return RobotModel(
        name=name,
        urdf_path=urdf_path,
        urdf_text=urdf_text,
        model=model,
        data=model.createData(),
        tip_frame=tip,
        camera_frame_id=camera_id,
        joint_id=int(tip_frame.parentJoint),
        jMc=jMc,
        lower=lower,
        upper=upper,
        home=home,
        joint_names=joint_names,
        chain=chain,
    )


# --------------------------------------------------------------------------------------
# numpy kinematics of the joint chain, for many joint vectors at once


@dataclass
class Chain:
    """The joints from the base to the joint carrying the camera, for ``chain_kinematics``.

    Each joint frame is re-expressed in a frame whose z axis is the joint axis (a constant
    rotation Q_k per joint, a permutation of the axes when the axis is one of them): joint k
    then moves its frame by ``placement[k] · Rz(θ)`` (revolute) or ``placement[k] · Tz(θ)``
    (prismatic), with ``placement[k] = Q_{k−1}ᵀ · (URDF placement) · Q_k``, and its axis in
    the world is the z column of its frame. Joints off the chain (another branch of the tree)
    do not move the camera: their Jacobian columns are zero.
    """

    q_index: np.ndarray  # (c,) position in q of each chain joint
    placement: np.ndarray  # (c, 4, 4), in the axis-aligned frames
    revolute: np.ndarray  # (c,) bool; False: prismatic
    n: int  # joints of the model (columns of J)
    jMc: np.ndarray  # 4×4 camera frame in the last chain joint's (axis-aligned) frame


def _z_to(a: np.ndarray) -> np.ndarray:
    """A rotation (4×4) taking e_z to the unit vector a (an exact permutation for ±e_x, ±e_y, ±e_z)."""
    Q = np.eye(4)
    exact = {(1, 0, 0): [[0, 0, 1], [1, 0, 0], [0, 1, 0]], (0, 1, 0): [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
             (0, 0, 1): [[1, 0, 0], [0, 1, 0], [0, 0, 1]], (-1, 0, 0): [[0, 0, -1], [-1, 0, 0], [0, 1, 0]],
             (0, -1, 0): [[0, -1, 0], [0, 0, -1], [1, 0, 0]], (0, 0, -1): [[1, 0, 0], [0, -1, 0], [0, 0, -1]]}
    key = tuple(int(round(x)) for x in a)
    if key in exact and np.array_equal(np.array(key, dtype=float), a):
        Q[:3, :3] = exact[key]
        return Q
    z = a / np.linalg.norm(a)
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    Q[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return Q


def kinematic_chain(model, joint_id: int, jMc: np.ndarray) -> Optional[Chain]:
    """The Chain to ``joint_id``, or None when a joint on it is not a plain 1-DoF revolute or
    prismatic joint, or the chain does not reproduce Pinocchio (the servo then asks Pinocchio,
    joint vector by joint vector)."""
    joints = [int(j) for j in model.supports[joint_id]][1:]  # without the universe
    q_index, placements, revolute = [], [], []
    prev = np.eye(4)
    for j in joints:
        joint = model.joints[j]
        if joint.nq != 1 or joint.nv != 1 or "Mimic" in joint.shortname():
            return None
        data = joint.createData()
        joint.calc(data, np.zeros(model.nq))
        S = np.array(data.S, dtype=float).reshape(6)  # motion subspace [v; ω] in the joint frame
        lin, ang = S[:3], S[3:]
        if not lin.any() and abs(np.linalg.norm(ang) - 1.0) < 1e-12:
            axis, rev = ang, True
        elif not ang.any() and abs(np.linalg.norm(lin) - 1.0) < 1e-12:
            axis, rev = lin, False
        else:
            return None
        Q = _z_to(axis)
        placements.append(prev.T @ model.jointPlacements[j].homogeneous @ Q)
        prev = Q
        q_index.append(joint.idx_q)
        revolute.append(rev)
    c = len(joints)
    chain = Chain(q_index=np.array(q_index, dtype=int), placement=np.array(placements).reshape(c, 4, 4),
                  revolute=np.array(revolute, dtype=bool), n=int(model.nv), jMc=prev.T @ np.asarray(jMc, float))
    # a safety net: the chain must reproduce Pinocchio (the reference) at a few joint vectors
    data = model.createData()
    qs = np.random.default_rng(0).uniform(-3.0, 3.0, size=(4, model.nq))
    wMc, J = chain_kinematics(chain, qs)
    Xc = pin.SE3(np.asarray(jMc, float)).toActionMatrixInverse()
    for i, q in enumerate(qs):
        pin.computeJointJacobians(model, data, q)
        pose = data.oMi[joint_id].homogeneous @ jMc
        Jc = Xc @ pin.getJointJacobian(model, data, joint_id, pin.LOCAL)  # the camera frame's
        if not (np.allclose(wMc[i], pose, rtol=0, atol=1e-9) and np.allclose(J[i], Jc, rtol=0, atol=1e-9)):
            return None
    return chain


def chain_kinematics(chain: Chain, q: np.ndarray) -> tuple:
    """(wMc (b, 4, 4), J (b, 6, n) LOCAL, as Pinocchio's) for joint vectors q (b, n)."""
    b = q.shape[0]
    c = len(chain.q_index)
    theta = q[:, chain.q_index]  # (b, c)
    P = chain.placement
    # each joint's motion in its parent's frame, M_k = placement_k · Rz(θ_k) (or · Tz(θ_k)):
    # only columns 0, 1 (a turn) or 3 (a slide) of the placement change
    R2 = np.empty((b, c, 2, 2))
    if chain.revolute.all():
        cos, sin = np.cos(theta), np.sin(theta)
    else:
        cos = np.where(chain.revolute, np.cos(theta), 1.0)
        sin = np.where(chain.revolute, np.sin(theta), 0.0)
    R2[..., 0, 0] = cos
    R2[..., 0, 1] = -sin
    R2[..., 1, 0] = sin
    R2[..., 1, 1] = cos
    M = np.empty((b, c, 4, 4))
    np.matmul(P[..., :2], R2, out=M[..., :2])
    M[..., 2:] = P[..., 2:]
    if not chain.revolute.all():
        for k in np.flatnonzero(~chain.revolute):
            M[:, k, :, 3] += theta[:, k, None] * P[k, :, 2]
    T = np.empty((b, c, 4, 4))  # joint frames (axis-aligned) in the world
    T[:, 0] = M[:, 0]
    for k in range(1, c):
        np.matmul(T[:, k - 1], M[:, k], out=T[:, k])
    wMc = np.matmul(T[:, -1], chain.jMc)
    # joint axes (z columns) and origins in the camera frame, as rows: x_cam = (x_world − p_c) R_c
    Y = np.empty((b, 2 * c, 3))
    Y[:, :c] = T[:, :, :3, 2]
    np.subtract(T[:, :, :3, 3], wMc[:, None, :3, 3], out=Y[:, c:])
    Y = np.matmul(Y, wMc[:, :3, :3])
    w, p = Y[:, :c], Y[:, c:]
    J = np.zeros((b, 6, chain.n))
    cols = chain.q_index
    # revolute: v = ω × (p_c − p_k) = p × ω (camera frame), ω = axis; prismatic: v = axis, ω = 0
    J[:, 0, cols] = p[..., 1] * w[..., 2] - p[..., 2] * w[..., 1]
    J[:, 1, cols] = p[..., 2] * w[..., 0] - p[..., 0] * w[..., 2]
    J[:, 2, cols] = p[..., 0] * w[..., 1] - p[..., 1] * w[..., 0]
    J[:, 3:, cols] = w.transpose(0, 2, 1)
    if not chain.revolute.all():
        prism = cols[~chain.revolute]
        J[:, :3, prism] = J[:, 3:, prism]
        J[:, 3:, prism] = 0.0
    return wMc, J


def _first_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def robot_problems(product, base_dir=None) -> list:
    """What only loading the arm shows (a tip frame the URDF lacks, a home of the wrong
    length, a URDF Pinocchio cannot read), as located problems."""
    if product.robot.type == FREE_CAMERA:
        return []
    try:
        load_robot(product.robot, base_dir)
    except RobotError as exc:
        text = str(exc)
        head, sep, rest = text.partition(": ")
        if sep and head.startswith("robot.") and " " not in head:
            return [Problem(rest, head)]
        return [Problem(text, "robot.urdf")]
    return []
