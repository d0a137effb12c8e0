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
    return RobotModel(
        name=name,
        urdf_path=urdf_path,
        urdf_text=urdf_text,
        model=model,
        data=model.createData(),
        tip_frame=tip,
        camera_frame_id=camera_id,
        joint_id=int(tip_frame.parentJoint),
        jMc=placement.homogeneous.copy(),
        lower=lower,
        upper=upper,
        home=home,
        joint_names=joint_names,
    )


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
