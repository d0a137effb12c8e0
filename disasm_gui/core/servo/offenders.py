"""Occlusion and collision along a servo trajectory (SPEC §7): the offenders O(X, t).

A trajectory ψ of (X, t) (SPEC §3) is checked at every recorded sample k against every
*obstacle*: a component or fastener with a shape that is not X and not below X (a
subassembly's geometry is that of all its members, fasteners included, so everything
below X moves with X and is no obstacle to it).

- *a occludes at (k, n)*: penetration(segment, a) > T, the segment running from the camera
  centre at sample k to X's feature point n (world frame), treated as a shape of its own
  (a capsule of radius 0), penetration as SPEC §6 words it: the length of the smallest
  translation that separates the segment from a's shape. "Passes through a's shape deeper
  than T" is read as exactly that: the line of sight would have to move by more than T to
  clear a. (docs/decisions.md says why it is not the length of the chord inside a.)
- *a collides at (k, link)*: penetration(link shape, a) > T for a robot link's collision
  shape at q_k, or for the camera's box (0.06 × 0.04 × 0.04 m centred on the camera
  frame, named ``camera``).

Per (trajectory, obstacle) the first sample is kept, and at that sample the lowest feature
index (occlusion) or the first link in the robot's geometry order, the camera box last
(collision). Distances are Coal's (GJK/EPA): ``coal.distance`` of two convex shapes is the
signed distance, minus the penetration depth when they overlap.

Speed: the narrow phase (Coal) runs only where a numpy broad phase over all samples at
once says a hit is possible: segments against each obstacle's local bounding box (slab
test in the obstacle frame, exact for a box), link and camera bounding boxes against the
obstacles' world boxes. A segment that crosses a box obstacle shrunk by T on every side
certainly penetrates by ≥ T and needs no Coal call. Each (trajectory, obstacle) stops at
its first hit. Results are per (trajectory key, obstacle key) so that a cache
(``costs.TrajectoryCache``) recomputes only the pairs an edit touches.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from typing import Optional

import coal
import numpy as np
import pinocchio as pin

from ..product.hierarchy import build_hierarchy
from ..product.model import BOX, CYLINDER, SPHERE, Product

CAMERA = "camera"  # the link name of the camera's box in messages and JSON
CAMERA_BOX = (0.06, 0.04, 0.04)  # SPEC §6, centred on the camera frame


# --------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class Occlusion:
    sample: int
    feature: int  # index into X's feature points (0-based, as in features_px)


@dataclass(frozen=True)
class Collision:
    sample: int
    link: str  # a URDF link name, or "camera" for the camera's box


@dataclass(frozen=True)
class Offence:
    """Why ``item`` is an offender of a trajectory: it occludes, collides, or both."""

    item: str
    occludes: Optional[Occlusion] = None
    collides: Optional[Collision] = None

    @property
    def sample(self) -> int:
        """The first sample at which the item occludes or collides."""
        return min(x.sample for x in (self.occludes, self.collides) if x is not None)

    def reason(self) -> str:
        """The offence in words, for plans and messages."""
        parts = []
        if self.occludes is not None:
            parts.append(
                f"the camera's view of feature {self.occludes.feature} is blocked by {self.item} "
                f"from sample {self.occludes.sample}"
            )
        if self.collides is not None:
            parts.append(f"{link_words(self.collides.link)} hits {self.item} at sample {self.collides.sample}")
        return "; ".join(parts)


def link_words(link: str) -> str:
    """'forearm_link' -> 'the forearm (link forearm_link)'; the camera box -> 'the camera'."""
    if link == CAMERA:
        return "the camera"
    nice = re.sub(r"_?link$", "", link).replace("_", " ").strip() or link
    return f"the {nice} (link {link})"


def offences_to_json(offences) -> list:
    """The ``offenders`` list of the servo and costs JSON (SPEC §7)."""
    out = []
    for o in offences:
        out.append(
            {
                "id": o.item,
                "occludes": None if o.occludes is None else {"sample": o.occludes.sample, "feature": o.occludes.feature},
                "collides": None if o.collides is None else {"sample": o.collides.sample, "link": o.collides.link},
            }
        )
    return out


def offences_text(offences) -> list:
    """One line per offender."""
    return [f"  offender {o.item}: {o.reason()}" for o in offences]


def reasons(offences) -> dict:
    """offender id -> reason text: the form planning takes (``offenders`` of Rules)."""
    return {o.item: o.reason() for o in offences}


# --------------------------------------------------------------------------------------
# obstacles (the product's shapes) and the robot's shapes


@dataclass
class Obstacle:
    id: str
    geometry: object  # coal.CollisionGeometry in the item frame
    pose: np.ndarray  # 4×4 world pose of the item frame
    lo: np.ndarray  # local bounding box of the geometry (item frame)
    hi: np.ndarray
    box: bool  # the geometry is a box: the slab test is exact and erosion is sure
    key: str  # hash of what the checks against it depend on (shape and pose)


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode("utf-8")).hexdigest()


def _coal_primitive(shape):
    if shape.kind == BOX:
        return coal.Box(*(float(a) for a in shape.size))
    if shape.kind == CYLINDER:
        return coal.Cylinder(float(shape.radius), float(shape.length))
    if shape.kind == SPHERE:
        return coal.Sphere(float(shape.radius))
    return None


def _local_box(geometry) -> tuple:
    geometry.computeLocalAABB()
    box = geometry.aabb_local
    return np.array(box.min_, dtype=float), np.array(box.max_, dtype=float)


def product_obstacles(product: Product, base_dir=None) -> list:
    """Every component and fastener with a shape and a pose, as an Obstacle (file order)."""
    out = []
    for item in list(product.components) + list(product.fasteners):
        shape = getattr(item, "shape", None)
        if shape is None or item.pose is None:
            continue
        geometry = _coal_primitive(shape)
        if geometry is None:
            geometry = _mesh_geometry(shape, base_dir)
            if geometry is None:
                continue
        lo, hi = _local_box(geometry)
        key = _digest([shape.kind, list(shape.size), shape.radius, shape.length, shape.mesh, shape.scale,
                       str(base_dir) if shape.mesh else "", list(item.pose.xyz), list(item.pose.rpy)])
        out.append(Obstacle(item.id, geometry, item.pose.matrix(), lo, hi, shape.kind == BOX, key))
    return out


def _mesh_geometry(shape, base_dir):
    """A mesh shape as a Coal convex hull (None when the mesh cannot be read)."""
    try:
        from ..geometry.shapes import coal_geometry
    except ImportError:
        return None
    try:
        return coal_geometry(shape, base_dir)
    except Exception:  # a located problem already reported by validation
        return None


@dataclass
class LinkShape:
    link: str  # the URDF link (frame) name
    joint: int  # the Pinocchio joint it moves with
    placement: np.ndarray  # 4×4 pose of the geometry in the joint frame
    geometry: object
    lo: np.ndarray
    hi: np.ndarray


def robot_link_shapes(robot) -> list:
    """The arm's link shapes: URDF ``<collision>`` elements, ``<visual>`` for a link without
    any (SPEC §6). ``robot`` is a servo.robot.RobotModel; [] for a free camera (None)."""
    if robot is None:
        return []
    model = robot.model
    out = []
    have = set()
    for kind in (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL):
        try:
            gmodel = pin.buildGeomFromUrdfString(model, robot.urdf_text, kind)
        except Exception:
            continue
        for g in gmodel.geometryObjects:
            link = model.frames[g.parentFrame].name if g.parentFrame < len(model.frames) else g.name
            if kind == pin.GeometryType.VISUAL and link in have:
                continue
            if g.geometry is None:
                continue
            lo, hi = _local_box(g.geometry)
            out.append(LinkShape(link, int(g.parentJoint), g.placement.homogeneous.copy(), g.geometry, lo, hi))
        have |= {s.link for s in out}
    return out


def joint_poses(model, Q: np.ndarray) -> np.ndarray:
    """World poses oMi (S, njoints, 4, 4) of every joint for joint vectors Q (S, nq),
    vectorised over samples for revolute and prismatic joints, Pinocchio otherwise."""
    Q = np.asarray(Q, dtype=float).reshape(-1, model.nq)
    S = Q.shape[0]
    out = np.empty((S, model.njoints, 4, 4))
    out[:, 0] = np.eye(4)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        name = joint.shortname()
        motion = np.tile(np.eye(4), (S, 1, 1))
        q = Q[:, joint.idx_q] if joint.nq == 1 else None
        if name in ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"):
            axis = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}.get(name)
            axis = np.array(axis if axis is not None else joint.extract().axis, dtype=float)
            axis = axis / np.linalg.norm(axis)
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
            motion[:, :3, :3] = np.eye(3) + s * K + (1 - c) * (K @ K)
        elif name in ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"):
            axis = {"JointModelPX": (1, 0, 0), "JointModelPY": (0, 1, 0), "JointModelPZ": (0, 0, 1)}.get(name)
            axis = np.array(axis if axis is not None else joint.extract().axis, dtype=float)
            motion[:, :3, 3] = q[:, None] * axis
        else:
            return _joint_poses_pinocchio(model, Q)
        out[:, j] = out[:, model.parents[j]] @ model.jointPlacements[j].homogeneous @ motion
    return out


def _joint_poses_pinocchio(model, Q):
    data = model.createData()
    out = np.empty((Q.shape[0], model.njoints, 4, 4))
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        for j in range(model.njoints):
            out[k, j] = data.oMi[j].homogeneous
    return out


# --------------------------------------------------------------------------------------
# the checks


def moving_ids(product: Product, item_id: str) -> set:
    """X and everything below X: what moves with X and is therefore no obstacle to it."""
    return {item_id} | set(build_hierarchy(product).descendants(item_id))


def _tf(T: np.ndarray):
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _penetration(g1, T1, g2, T2) -> float:
    """penetration(a, b) of two placed convex shapes (0 when apart), by Coal."""
    d = coal.distance(g1, _tf(T1), g2, _tf(T2), coal.DistanceRequest(), coal.DistanceResult())
    return -d if d < 0 else 0.0


def _segment(a: np.ndarray, b: np.ndarray):
    """The segment a–b as a radius-0 Coal capsule and its pose (centre, z along b − a)."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, 3] = (a + b) / 2
    if length > 0:
        z = d / length
        x = np.cross(z, (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0))
        x /= np.linalg.norm(x)
        T[:3, :3] = np.column_stack((x, np.cross(z, x), z))
    return coal.Capsule(0.0, length), T


def _slab(A, B, lo, hi):
    """Does segment A→B (…, 3) meet the box [lo, hi] (…, 3)? Exact slab test, numpy."""
    d = B - A
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (lo - A) * inv
        t2 = (hi - A) * inv
    flat = d == 0
    inside = (A >= lo) & (A <= hi)
    tnear = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    tfar = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    t0 = np.maximum(tnear.max(-1), 0.0)
    t1_ = np.minimum(tfar.min(-1), 1.0)
    return t0 <= t1_


@dataclass
class Sweep:
    """One trajectory's moving geometry: segments, link and camera poses."""

    camera_centres: np.ndarray  # (S, 3)
    points_w: np.ndarray  # (N, 3)
    shape_poses: np.ndarray  # (S, L, 4, 4): robot link shapes then the camera box, world


def sweep_of(traj, points_w, links: list, robot) -> Sweep:
    """The sweep of a computed trajectory (``links`` from robot_link_shapes)."""
    poses = np.asarray(traj.camera_poses, dtype=float).reshape(-1, 4, 4)
    S = poses.shape[0]
    L = len(links)
    shape_poses = np.empty((S, L + 1, 4, 4))
    if L and S:
        oMi = joint_poses(robot.model, traj.q)
        for i, s in enumerate(links):
            shape_poses[:, i] = oMi[:, s.joint] @ s.placement
    shape_poses[:, L] = poses
    return Sweep(poses[:, :3, 3].copy(), np.asarray(points_w, dtype=float).reshape(-1, 3), shape_poses)


_CAMERA_GEOMETRY = coal.Box(*CAMERA_BOX)
_CAMERA_LO = -np.array(CAMERA_BOX) / 2
_CAMERA_HI = np.array(CAMERA_BOX) / 2


def check_sweep(sweep: Sweep, links: list, obstacles: list, tolerance: float) -> dict:
    """obstacle id -> (Occlusion or None, Collision or None) for one trajectory's sweep,
    for every obstacle given (the caller leaves out X and what moves with it)."""
    T = float(tolerance)
    out = {o.id: (None, None) for o in obstacles}
    S, N = sweep.camera_centres.shape[0], sweep.points_w.shape[0]
    if S == 0 or N == 0 or not obstacles:
        return out
    occ = _occlusions(sweep, obstacles, T)
    col = _collisions(sweep, links, obstacles, T)
    for m, o in enumerate(obstacles):
        out[o.id] = (occ[m], col[m])
    return out


def _world_boxes(poses, lo, hi):
    """World axis-aligned boxes of local boxes [lo, hi] (…, 3) placed at poses (…, 4, 4)."""
    c = (lo + hi) / 2
    e = (hi - lo) / 2
    R = poses[..., :3, :3]
    wc = np.einsum("...ij,...j->...i", R, c) + poses[..., :3, 3]
    we = np.einsum("...ij,...j->...i", np.abs(R), e)
    return wc - we, wc + we


def _occlusions(sweep: Sweep, obstacles: list, T: float) -> list:
    """Per obstacle, the first (sample, feature) whose line of sight it penetrates by > T."""
    M = len(obstacles)
    S, N = sweep.camera_centres.shape[0], sweep.points_w.shape[0]
    R = np.array([o.pose[:3, :3] for o in obstacles])  # (M, 3, 3)
    t = np.array([o.pose[:3, 3] for o in obstacles])  # (M, 3)
    lo = np.array([o.lo for o in obstacles])[:, None, None, :]
    hi = np.array([o.hi for o in obstacles])[:, None, None, :]
    A = np.einsum("msi,mij->msj", sweep.camera_centres[None] - t[:, None], R)[:, :, None, :]  # (M, S, 1, 3)
    B = np.einsum("mni,mij->mnj", sweep.points_w[None] - t[:, None], R)[:, None, :, :]  # (M, 1, N, 3)
    A, B = np.broadcast_arrays(A, B)
    possible = _slab(A, B, lo, hi).reshape(M, S * N)  # sample-major, then feature
    erodable = np.array([o.box and bool(np.all(o.hi - o.lo > 2 * T)) for o in obstacles])
    sure = np.zeros_like(possible)
    if erodable.any():
        sel = erodable & possible.any(1)
        if sel.any():
            sure[sel] = _slab(A[sel], B[sel], lo[sel] + T, hi[sel] - T).reshape(-1, S * N)
    out = [None] * M
    for m in np.flatnonzero(possible.any(1)):
        ob = obstacles[m]
        for k in np.flatnonzero(possible[m]):
            s, n = divmod(int(k), N)
            if sure[m, k]:
                out[m] = Occlusion(s, n)
                break
            seg, Ts = _segment(sweep.camera_centres[s], sweep.points_w[n])
            if _penetration(seg, Ts, ob.geometry, ob.pose) > T:
                out[m] = Occlusion(s, n)
                break
    return out


def _collisions(sweep: Sweep, links: list, obstacles: list, T: float) -> list:
    """Per obstacle, the first (sample, link) whose shape penetrates it by > T."""
    geoms = [s.geometry for s in links] + [_CAMERA_GEOMETRY]
    names = [s.link for s in links] + [CAMERA]
    los = np.array([s.lo for s in links] + [_CAMERA_LO])
    his = np.array([s.hi for s in links] + [_CAMERA_HI])
    wlo, whi = _world_boxes(sweep.shape_poses, los, his)  # (S, L+1, 3)
    olo, ohi = _world_boxes(np.array([o.pose for o in obstacles]),
                            np.array([o.lo for o in obstacles]), np.array([o.hi for o in obstacles]))  # (M, 3)
    possible = np.all((wlo[None] <= ohi[:, None, None]) & (whi[None] >= olo[:, None, None]), axis=-1)  # (M, S, L+1)
    out = [None] * len(obstacles)
    for m in np.flatnonzero(possible.any((1, 2))):
        ob = obstacles[m]
        for k, i in zip(*np.nonzero(possible[m])):
            if _penetration(geoms[i], sweep.shape_poses[k, i], ob.geometry, ob.pose) > T:
                out[m] = Collision(int(k), names[i])
                break
    return out


def offences_from(checks: dict, obstacle_order: list) -> list:
    """The Offence list (obstacle file order) of one trajectory's per-obstacle results."""
    out = []
    for oid in obstacle_order:
        occ, col = checks.get(oid, (None, None))
        if occ is not None or col is not None:
            out.append(Offence(oid, occ, col))
    return out


def geometry_applies(product: Product) -> bool:
    """SPEC §7 checks run when servo.geometry is on and some component or fastener has a shape."""
    if not getattr(product.servo, "geometry", True):
        return False
    return any(getattr(x, "shape", None) is not None and x.pose is not None
               for x in list(product.components) + list(product.fasteners))
