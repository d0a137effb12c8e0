"""The 3D scene of a servo trajectory (the paper's Figure 1), headless: what a 3D view draws.

For every sample k of a trajectory: the pose of every robot shape (SPEC §6 robot geometry,
``robotgeometry``), the bare-link segments, the camera pose and its frustum, the feature
points and the lines of sight from the camera centre to them; once per trajectory: the goal
camera pose and its frustum, the camera path. For the product: every component and fastener
with a shape as triangles in its item frame (``core.geometry.shapes.triangles``) at its pose,
and which items are present after a part of a plan (extracted items hidden, or moved out
along their extraction direction).

Everything is arrays; nothing here draws. Frames: world = the robot base frame (SPEC §1);
the camera frame is OpenCV's (z forward, x right, y down). The frustum's corners are the
image corners (0, 0), (W, 0), (W, H), (0, H) back-projected to depth Z in the camera frame:
X = (u − cx)/fx · Z, Y = (v − cy)/fy · Z.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from ..geometry.shapes import triangles  # the one tessellation of SPEC §6 shapes
from ..product.hierarchy import build_hierarchy
from ..product.model import DEFAULT_EXTRACT, Camera, Product
from . import camera as cam
from .robotgeometry import RobotGeometry, camera_poses, joint_poses, segment_points, shape_poses

HIDE = "hide"
MOVE_OUT = "move"
MOVE_MARGIN = 0.05  # m: how far past the product's box a moved-out item is put


def image_corners(camera: Camera) -> np.ndarray:
    """The four image corners (4, 2) in pixels, clockwise from the top-left one."""
    W, H = float(camera.width), float(camera.height)
    return np.array([[0.0, 0.0], [W, 0.0], [W, H], [0.0, H]])


def frustum_corners(camera: Camera, wMc: np.ndarray, depth: float) -> np.ndarray:
    """World points (…, 4, 3) that the image corners show at depth ``depth`` (camera z)."""
    xy = cam.to_normalized(camera, image_corners(camera))  # (4, 2)
    local = np.concatenate([xy * depth, np.full((4, 1), float(depth))], axis=1)  # (4, 3)
    wMc = np.asarray(wMc, dtype=float)
    return np.matmul(local, np.swapaxes(wMc[..., :3, :3], -1, -2)) + wMc[..., None, :3, 3]


@dataclass
class TrajectoryScene:
    """One trajectory, every sample: arrays indexed by sample first."""

    item: str
    tool: str
    camera: Camera
    camera_poses: np.ndarray  # (N, 4, 4)
    points_w: np.ndarray  # (P, 3) feature points
    goal: np.ndarray  # 4×4 wMc*
    depth: float  # frustum depth (m)
    frustums: np.ndarray  # (N, 4, 3) world corners
    goal_frustum: np.ndarray  # (4, 3)
    q: Optional[np.ndarray] = None  # (N, n) joints; None: free camera
    link_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 4, 4)))  # (N, S, 4, 4)
    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 2, 3)))  # (N, K, 2, 3)

    @property
    def samples(self) -> int:
        return int(self.camera_poses.shape[0])

    @property
    def path(self) -> np.ndarray:
        """Camera centres (N, 3) along the trajectory."""
        return self.camera_poses[:, :3, 3]

    def lines_of_sight(self, k: int) -> np.ndarray:
        """Segments (P, 2, 3) from the camera centre at sample k to each feature point."""
        c = self.camera_poses[k, :3, 3]
        return np.stack([np.broadcast_to(c, self.points_w.shape), self.points_w], axis=1)

    def goal_lines_of_sight(self) -> np.ndarray:
        c = self.goal[:3, 3]
        return np.stack([np.broadcast_to(c, self.points_w.shape), self.points_w], axis=1)


def default_depth(points_w: np.ndarray, goal: np.ndarray) -> float:
    """The mean depth of the feature points seen from the goal pose (the tool's standoff for
    the usual goal), or 0.1 m when that is not positive."""
    if points_w.shape[0] == 0:
        return 0.1
    Z = cam.to_camera_frame(goal, points_w)[:, 2]
    d = float(np.mean(Z))
    return d if d > 1e-6 else 0.1


def trajectory_scene(traj, task, geometry: Optional[RobotGeometry] = None,
                     depth: Optional[float] = None) -> TrajectoryScene:
    """The scene of ``traj`` (a servo Trajectory) of ``task`` (its ServoTask).

    Arm: camera and link poses from the trajectory's joint vectors through Pinocchio
    (``geometry`` = the arm's ``robot_geometry``; without it, camera poses only). Free camera:
    the trajectory's own camera poses.
    """
    points = np.asarray(task.points_w, dtype=float)
    goal = np.asarray(task.goal, dtype=float)
    d = float(depth) if depth is not None else default_depth(points, goal)
    q = None
    links = np.zeros((0, 0, 4, 4))
    segs = np.zeros((0, 0, 2, 3))
    if traj.q is not None and task.robot is not None:
        q = np.asarray(traj.q, dtype=float)
        oMi = joint_poses(task.robot, q) if q.shape[0] else np.zeros((0, task.robot.model.njoints, 4, 4))
        if geometry is not None:
            links = shape_poses(geometry, oMi)
            segs = segment_points(geometry, oMi)
            wMc = camera_poses(geometry, oMi)
        else:
            wMc = oMi[:, task.robot.joint_id] @ task.robot.jMc
    else:
        wMc = np.asarray(traj.camera_poses, dtype=float).reshape(-1, 4, 4)
    return TrajectoryScene(
        item=traj.item,
        tool=traj.tool,
        camera=task.camera,
        camera_poses=wMc,
        points_w=points,
        goal=goal,
        depth=d,
        frustums=frustum_corners(task.camera, wMc, d) if wMc.shape[0] else np.zeros((0, 4, 3)),
        goal_frustum=frustum_corners(task.camera, goal, d),
        q=q,
        link_poses=links,
        segments=segs,
    )


def arm_at(robot, geometry: RobotGeometry, q) -> np.ndarray:
    """World poses (S, 4, 4) of the arm's shapes at one joint vector (for the start and goal
    ghosts)."""
    return shape_poses(geometry, joint_poses(robot, np.asarray(q, dtype=float)[None]))[0]


# --------------------------------------------------------------------------------------
# the product


@dataclass
class ItemMesh:
    """A component's or fastener's solid for drawing: triangles in the item frame, its pose,
    the world box of its vertices at that pose."""

    id: str
    kind: str  # "component" | "fastener"
    V: np.ndarray  # (m, 3) item frame
    F: np.ndarray  # (k, 3)
    pose: np.ndarray  # 4×4
    lo: np.ndarray
    hi: np.ndarray


def _product_dir(product: Product, base_dir) -> Optional[str]:
    if base_dir is not None:
        return str(base_dir)
    return str(Path(product.source).resolve().parent) if product.source else None


def product_meshes(product: Product, base_dir=None) -> dict:
    """id → ItemMesh for every component and fastener with a shape and a pose (file order,
    components first). Raises what ``triangles`` raises for an unreadable mesh (MeshError)."""
    base = _product_dir(product, base_dir)
    out = {}
    for kind, group in (("component", product.components), ("fastener", product.fasteners)):
        for it in group:
            if it.shape is None or it.pose is None:
                continue
            V, F = triangles(it.shape, base)
            V = np.asarray(V, dtype=float)
            pose = it.pose.matrix()
            W = V @ pose[:3, :3].T + pose[:3, 3]
            out[it.id] = ItemMesh(it.id, kind, V, np.asarray(F, dtype=np.int64), pose, W.min(axis=0), W.max(axis=0))
    return out


def present_items(product: Product, extracted=(), removed=()) -> set:
    """The components and fasteners present (SPEC §7 words): not extracted, not inside an
    extracted subassembly, and, for a fastener, not removed."""
    h = build_hierarchy(product)
    extracted = set(extracted)
    out = set()
    for it in list(product.components) + list(product.fasteners):
        if it.id in extracted or any(a in extracted for a in h.ancestors(it.id)):
            continue
        if it.id in removed:
            continue
        out.add(it.id)
    return out


def extraction_direction(product: Product, item_id: str) -> np.ndarray:
    """The world direction an extracted item leaves along: a component's first ``extract``
    direction (file order) turned by its pose; a subassembly's or fastener's item +z (the
    default of SPEC §6); for an item without a pose, that direction as a world one."""
    item = product.item(item_id)
    local = np.array(DEFAULT_EXTRACT["z"], dtype=float)
    if hasattr(item, "extract_directions"):
        dirs = item.extract_directions()
        if dirs:
            local = next(iter(dirs.values()))
    if item.pose is None:
        return local
    return item.pose.matrix()[:3, :3] @ local


def _clearing_length(lo, hi, d, all_lo, all_hi) -> float:
    """Least s >= 0 such that the box [lo, hi] moved by s·d is clear of [all_lo, all_hi] on
    some axis (the boxes then do not overlap)."""
    best = np.inf
    for i in range(3):
        if d[i] > 1e-12:
            best = min(best, (all_hi[i] - lo[i]) / d[i])
        elif d[i] < -1e-12:
            best = min(best, (all_lo[i] - hi[i]) / d[i])
    return max(float(best), 0.0) if np.isfinite(best) else 0.0


def item_poses(product: Product, meshes: dict, extracted=(), removed=(), mode: str = HIDE) -> dict:
    """id → world pose (4×4) of each drawn item after a part of a plan, or None when hidden.

    ``mode`` HIDE: extracted items and removed fasteners are hidden. MOVE_OUT: every item of an
    extracted X (X itself or everything inside it) is moved along X's extraction direction
    until its group's box clears the box of the whole product, plus MOVE_MARGIN; removed
    fasteners that are not inside an extracted item are hidden.
    """
    present = present_items(product, extracted, removed)
    out = {i: (m.pose if i in present else None) for i, m in meshes.items()}
    if mode != MOVE_OUT or not meshes:
        return out
    h = build_hierarchy(product)
    all_lo = np.min([m.lo for m in meshes.values()], axis=0)
    all_hi = np.max([m.hi for m in meshes.values()], axis=0)
    extracted = set(extracted)
    # the outermost extracted item holding each drawn item
    groups = {}
    for i in meshes:
        chain = h.chain(i)
        top = next((x for x in chain if x in extracted), None)
        if top is not None:
            groups.setdefault(top, []).append(i)
    for top, ids in groups.items():
        d = extraction_direction(product, top)
        d = d / np.linalg.norm(d)
        lo = np.min([meshes[i].lo for i in ids], axis=0)
        hi = np.max([meshes[i].hi for i in ids], axis=0)
        s = _clearing_length(lo, hi, d, all_lo, all_hi) + MOVE_MARGIN
        for i in ids:
            T = meshes[i].pose.copy()
            T[:3, 3] += s * d
            out[i] = T
    return out


def item_markers(product: Product, skip=()) -> dict:
    """id → ItemMesh for the components and fasteners with a pose that are not in ``skip``
    (pass the ids that have a shape, ``product_meshes``' keys): the flat polygon of the item's
    feature points (a fan of triangles in the item frame), so an item without a shape is
    still seen and picked where the camera looks at it."""
    out = {}
    for kind, group in (("component", product.components), ("fastener", product.fasteners)):
        for it in group:
            if it.pose is None or it.id in skip:
                continue
            V = np.asarray(it.feature_points(), dtype=float)
            if V.shape[0] < 3:
                continue
            n = V.shape[0]
            F = np.array([[0, i, i + 1] for i in range(1, n - 1)], dtype=np.int64)
            pose = it.pose.matrix()
            W = V @ pose[:3, :3].T + pose[:3, 3]
            out[it.id] = ItemMesh(it.id, kind, V, F, pose, W.min(axis=0), W.max(axis=0))
    return out


def ray_hits(origin, direction, V, F) -> np.ndarray:
    """Distances t >= 0 along the ray origin + t·direction to each triangle it crosses
    (Möller–Trumbore, both faces), inf where it misses. V (m, 3), F (k, 3) -> (k,)."""
    o = np.asarray(origin, dtype=float)
    d = np.asarray(direction, dtype=float)
    if F.shape[0] == 0:
        return np.zeros(0)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = o - a
    u = np.einsum("ij,ij->i", s, p) * inv
    qv = np.cross(s, e1)
    v = (qv @ d) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
    return np.where(hit, t, np.inf)


def pick(origin, direction, meshes: dict, poses: dict):
    """(id, distance) of the nearest drawn item the ray origin + t·direction (world) meets,
    or None. ``poses``: id → 4×4 world pose, None for a hidden item (``item_poses``)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    best = None
    for i, m in meshes.items():
        T = poses.get(i)
        if T is None:
            continue
        R, t = T[:3, :3], T[:3, 3]
        o_local = R.T @ (np.asarray(origin, dtype=float) - t)
        hits = ray_hits(o_local, R.T @ d, m.V, m.F)  # distances are kept by a rotation
        if hits.size and np.isfinite(hits.min()) and (best is None or hits.min() < best[1]):
            best = (i, float(hits.min()))
    return best
