"""The arm's shapes (SPEC §6) and where they are for many joint vectors at once.

Robot geometry = the links' URDF ``<collision>`` elements, ``<visual>`` for a link that has
none, read with Pinocchio (``pin.buildGeomFromUrdf``; meshes are found relative to the URDF's
folder, ``package://`` names in it and its two parents). A link with neither is drawn as a
line between its joint frames (``segments``). The camera is a box
``CAMERA_BOX`` = 0.06 × 0.04 × 0.04 m centred on the camera frame.

Poses are 4×4 world matrices (world = the URDF root link). ``joint_poses`` runs Pinocchio's
forward kinematics once per joint vector; every shape, segment and camera pose then follows
for all samples at once as a product of stacked matrices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
import pinocchio as pin

from .robot import RobotError, RobotModel

CAMERA_BOX = (0.06, 0.04, 0.04)
COLLISION = "collision"
VISUAL = "visual"


@dataclass(frozen=True)
class LinkShape:
    """One primitive or mesh of a link, placed in the frame of the joint that moves it.

    ``size``: box (sx, sy, sz) full edge lengths; cylinder and capsule (radius, length) along
    the shape's z; sphere (radius,); mesh: the URDF scale (sx, sy, sz), file in ``mesh_path``.
    """

    name: str
    link: str
    kind: str  # box | cylinder | sphere | capsule | mesh
    size: tuple
    joint: int  # Pinocchio joint index (0 = the fixed base)
    placement: np.ndarray = field(repr=False)  # 4×4 in the joint frame
    mesh_path: str = ""
    rgba: tuple = (0.7, 0.7, 0.7, 1.0)
    source: str = COLLISION  # which URDF element it comes from


@dataclass(frozen=True)
class Segment:
    """A link without geometry: the line from ``a`` to ``b`` (points in the joint frame)."""

    link: str
    joint: int
    a: tuple
    b: tuple


@dataclass
class RobotGeometry:
    """The arm's shapes, its bare links as segments, and the Pinocchio geometry model of the
    shapes (for Coal distance queries: ``geometry_model.geometryObjects[i]`` is ``shapes[i]``)."""

    shapes: list
    segments: list
    geometry_model: object  # pin.GeometryModel
    camera_joint: int
    camera_placement: np.ndarray  # 4×4 camera frame in camera_joint's frame
    camera_box: tuple = CAMERA_BOX

    def links(self) -> list:
        """The link names that carry shapes, in URDF order."""
        return list(dict.fromkeys(s.link for s in self.shapes))


def _package_dirs(urdf_path: str) -> list:
    if not urdf_path:
        return []
    folder = Path(urdf_path).resolve().parent
    return [str(p) for p in (folder, folder.parent, folder.parent.parent)]


def _read_geometry(robot: RobotModel, kind, package_dirs: list):
    where = robot.urdf_path or robot.name
    try:
        if robot.urdf_path and Path(robot.urdf_path).is_file():
            return pin.buildGeomFromUrdf(robot.model, robot.urdf_path, kind, package_dirs=package_dirs)
        return pin.buildGeomFromUrdfString(robot.model, robot.urdf_text, kind, package_dirs=package_dirs)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError for a mesh it cannot find or read
        text = str(exc).strip().splitlines()
        raise RobotError(f"{where}: robot geometry: {text[0] if text else type(exc).__name__}")


def _shape_of(obj, link: str, source: str) -> LinkShape:
    g = obj.geometry
    name = type(g).__name__
    if name == "Box":
        kind, size = "box", tuple(float(2.0 * h) for h in g.halfSide)
    elif name == "Cylinder":
        kind, size = "cylinder", (float(g.radius), float(2.0 * g.halfLength))
    elif name == "Capsule":
        kind, size = "capsule", (float(g.radius), float(2.0 * g.halfLength))
    elif name == "Sphere":
        kind, size = "sphere", (float(g.radius),)
    elif obj.meshPath and name.startswith("BVH"):
        kind, size = "mesh", tuple(float(s) for s in obj.meshScale)
    else:
        raise RobotError(f"link '{link}': {source} geometry of type {name} is not supported")
    return LinkShape(
        name=obj.name,
        link=link,
        kind=kind,
        size=size,
        joint=int(obj.parentJoint),
        placement=obj.placement.homogeneous.copy(),
        mesh_path=str(obj.meshPath) if kind == "mesh" else "",
        rgba=tuple(float(c) for c in obj.meshColor),
        source=source,
    )


def robot_geometry(robot: RobotModel, package_dirs: Optional[list] = None) -> RobotGeometry:
    """The arm's shapes: per link its ``<collision>`` elements, else its ``<visual>`` ones.

    Raises RobotError (with the URDF named) when a mesh cannot be found or read.
    """
    dirs = list(package_dirs or []) + _package_dirs(robot.urdf_path)
    model = robot.model
    chosen = {}  # link name -> [(GeometryObject, source)]
    for kind, source in ((pin.GeometryType.COLLISION, COLLISION), (pin.GeometryType.VISUAL, VISUAL)):
        per_link = {}
        for obj in _read_geometry(robot, kind, dirs).geometryObjects:
            per_link.setdefault(model.frames[obj.parentFrame].name, []).append((obj, source))
        for link, objs in per_link.items():
            chosen.setdefault(link, objs)
    geometry_model = pin.GeometryModel()
    shapes = []
    for frame in model.frames:  # URDF order of the links
        for obj, source in chosen.get(frame.name, []):
            shapes.append(_shape_of(obj, frame.name, source))
            geometry_model.addGeometryObject(obj)
    return RobotGeometry(
        shapes=shapes,
        segments=_bare_segments(robot, {s.joint for s in shapes}),
        geometry_model=geometry_model,
        camera_joint=robot.joint_id,
        camera_placement=np.array(robot.jMc, dtype=float),
    )


def _bare_segments(robot: RobotModel, joints_with_shapes: set) -> list:
    """Lines for the links without geometry: from each such joint's origin to the origins of
    its child joints, and to the tip frame when the tip's joint carries no shape."""
    model = robot.model
    out = []
    for j in range(1, model.njoints):
        p = int(model.parents[j])
        if p in joints_with_shapes:
            continue
        b = tuple(float(v) for v in model.jointPlacements[j].translation)
        if any(abs(v) > 1e-12 for v in b):
            out.append(Segment(link=_link_of_joint(model, p), joint=p, a=(0.0, 0.0, 0.0), b=b))
    if robot.joint_id not in joints_with_shapes:
        tip = model.frames[model.getFrameId(robot.tip_frame)].placement.translation
        b = tuple(float(v) for v in tip)
        if any(abs(v) > 1e-12 for v in b):
            out.append(Segment(link=robot.tip_frame, joint=robot.joint_id, a=(0.0, 0.0, 0.0), b=b))
    return out


def _link_of_joint(model, joint: int) -> str:
    """The name of the body (link) frame a joint carries."""
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and int(frame.parentJoint) == joint:
            return frame.name
    return model.names[joint]


_AXES = {"RX": (1, 0, 0), "RY": (0, 1, 0), "RZ": (0, 0, 1), "PX": (1, 0, 0), "PY": (0, 1, 0), "PZ": (0, 0, 1)}


def joint_motion(joint):
    """(type name, axis) of a Pinocchio joint that is revolute or prismatic about any axis
    ("RZ", "RevoluteUnaligned", "PX", …; the axis as in the joint's frame, not normalised),
    or None for another type."""
    name = joint.shortname().replace("JointModel", "")
    if name in ("RevoluteUnaligned", "PrismaticUnaligned"):
        return name, np.array(joint.extract().axis, dtype=float)
    if name in _AXES:
        return name, np.array(_AXES[name], dtype=float)
    return None


def joint_poses(robot: RobotModel, Q) -> np.ndarray:
    """World poses (N, njoints, 4, 4) of every Pinocchio joint frame for joint vectors Q (N, n)
    (joint 0 is the fixed base: the identity). Revolute and prismatic joints (any axis) are
    composed for all N at once in numpy; another joint type falls back to Pinocchio's
    forward kinematics vector by vector (tests check both against Pinocchio)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if Q.shape[1] != robot.model.nq:
        raise RobotError(f"joint vectors of length {Q.shape[1]} for a robot with {robot.model.nq} joints")
    model = robot.model
    N = Q.shape[0]
    out = np.empty((N, model.njoints, 4, 4))
    out[:, 0] = np.eye(4)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        motion = joint_motion(joint)
        if motion is None:
            return _joint_poses_pinocchio(model, Q)
        name, axis = motion
        q = Q[:, joint.idx_q]
        # X = parent pose · joint placement (one 2-D product for all N), then X · motion(q):
        # a rotation exp(q [axis]×) = I + sin q K + (1 − cos q) K², or a translation q·axis
        X = (out[:, model.parents[j]].reshape(-1, 4) @ model.jointPlacements[j].homogeneous).reshape(N, 4, 4)
        if name.startswith("R"):
            axis = axis / np.linalg.norm(axis)
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            R = X[:, :, :3].reshape(-1, 3)
            XK = (R @ K).reshape(N, 4, 3)
            XKK = (R @ (K @ K)).reshape(N, 4, 3)
            X[:, :, :3] += np.sin(q)[:, None, None] * XK + (1.0 - np.cos(q))[:, None, None] * XKK
        else:
            X[:, :, 3] += q[:, None] * (X[:, :, :3] @ axis)
        out[:, j] = X
    return out


def _joint_poses_pinocchio(model, Q) -> np.ndarray:
    data = model.createData()
    out = np.empty((Q.shape[0], model.njoints, 4, 4))
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        for j in range(model.njoints):
            out[k, j] = data.oMi[j].homogeneous
    return out


def shape_poses(geometry: RobotGeometry, oMi: np.ndarray) -> np.ndarray:
    """World poses (N, S, 4, 4) of the S shapes, from joint poses (N, njoints, 4, 4)."""
    if not geometry.shapes:
        return np.zeros((oMi.shape[0], 0, 4, 4))
    joints = np.array([s.joint for s in geometry.shapes])
    placements = np.stack([s.placement for s in geometry.shapes])  # (S, 4, 4)
    return np.matmul(oMi[:, joints], placements[None])


def segment_points(geometry: RobotGeometry, oMi: np.ndarray) -> np.ndarray:
    """World end points (N, K, 2, 3) of the K bare-link segments."""
    if not geometry.segments:
        return np.zeros((oMi.shape[0], 0, 2, 3))
    joints = np.array([s.joint for s in geometry.segments])
    ends = np.array([[s.a, s.b] for s in geometry.segments])  # (K, 2, 3)
    T = oMi[:, joints]  # (N, K, 4, 4)
    return np.einsum("nkij,kej->nkei", T[..., :3, :3], ends) + T[:, :, None, :3, 3]


def camera_poses(geometry: RobotGeometry, oMi: np.ndarray) -> np.ndarray:
    """World poses (N, 4, 4) of the camera frame (= the camera box's centre and axes)."""
    return oMi[:, geometry.camera_joint] @ geometry.camera_placement
