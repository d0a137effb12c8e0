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

Speed: the narrow phase (Coal) runs only where a broad phase over all samples says a hit
is possible: lines of sight against each obstacle piece's bounding sphere (around the axis
from the camera to the features' centroid) and, by time blocks, its bounding box, then the
exact separating-axis depth of each line of sight into that box (no Coal call for a piece
that is its box); link and camera bounding spheres against the pieces' world boxes. Each
(trajectory, obstacle) stops at its first hit. When numba loads, the broad phase runs
compiled (checkkernel.py), sample by sample, with the same culls, depths and order of Coal
calls, so the same results; the numpy one here is its fallback. Results are per
(trajectory key, obstacle key) so that a cache (``costs.TrajectoryCache``) recomputes only
the pairs an edit touches.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import coal
import numpy as np

from ..geometry.meshes import MeshError
from ..geometry.shapes import coal_pieces, mesh_path
from ..product.hierarchy import build_hierarchy
from ..product.model import MESH, Product
from . import checkkernel, kernel
from .robotgeometry import joint_poses, robot_geometry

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
    pieces: tuple  # convex Coal geometries in the item frame (core.geometry.shapes.coal_pieces)
    pose: np.ndarray  # 4×4 world pose of the item frame
    lo: np.ndarray  # local bounding box of the pieces (item frame)
    hi: np.ndarray
    box: bool  # one box: the separating-axis depths are exact, no Coal call needed
    key: str  # hash of what the checks against it depend on (shape and pose)
    parts: tuple  # its pieces as _Part, for the checks (made once, here)


class ObstacleError(ValueError):
    """A shape that cannot be turned into Coal geometry (a bad mesh, a size <= 0)."""


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode("utf-8")).hexdigest()


def _local_box(geometry) -> tuple:
    geometry.computeLocalAABB()
    box = geometry.aabb_local
    return np.array(box.min_, dtype=float), np.array(box.max_, dtype=float)


def _mesh_stamp(shape, base_dir) -> list:
    """What a mesh file's content is known by: its path, size and modification time."""
    if shape.kind != MESH:
        return []
    try:
        path = mesh_path(shape, base_dir)
        st = path.stat()
        return [str(path), st.st_size, st.st_mtime_ns]
    except (OSError, ValueError):
        return [shape.mesh, str(base_dir)]


def product_obstacles(product: Product, base_dir=None) -> list:
    """Every component and fastener with a shape and a pose, as an Obstacle (components
    first, file order, as ``core.geometry.shapes.item_geometries``). Raises ObstacleError."""
    if base_dir is None and product.source:
        base_dir = str(Path(product.source).resolve().parent)
    out = []
    for item in list(product.components) + list(product.fasteners):
        shape = getattr(item, "shape", None)
        if shape is None or item.pose is None:
            continue
        try:
            pieces = tuple(coal_pieces(shape, base_dir))
        except (MeshError, ValueError, OSError) as exc:
            raise ObstacleError(f"{item.id}: shape: {exc}") from None
        boxes = [_local_box(g) for g in pieces]
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        key = _digest([shape.kind, list(shape.size), shape.radius, shape.length, shape.mesh, shape.scale,
                       _mesh_stamp(shape, base_dir), list(item.pose.xyz), list(item.pose.rpy)])
        box = len(pieces) == 1 and isinstance(pieces[0], coal.Box)
        pose = item.pose.matrix()
        parts = tuple(_part(piece, pose, b[0], b[1]) for piece, b in zip(pieces, boxes))
        out.append(Obstacle(item.id, pieces, pose, lo, hi, box, key, parts))
    return out


@dataclass
class LinkShape:
    link: str  # the URDF link (frame) name
    joint: int  # the Pinocchio joint it moves with
    placement: np.ndarray  # 4×4 pose of the geometry in the joint frame
    geometry: object  # Coal geometry
    lo: np.ndarray  # its local bounding box
    hi: np.ndarray


def robot_link_shapes(robot) -> list:
    """The arm's link shapes as ``robotgeometry.robot_geometry`` reads them (URDF
    ``<collision>``, ``<visual>`` for a link without), with their Coal geometry and local
    boxes; [] for a free camera (None). Raises RobotError for a mesh it cannot read."""
    if robot is None:
        return []
    rg = robot_geometry(robot)
    out = []
    for shape, obj in zip(rg.shapes, rg.geometry_model.geometryObjects):
        lo, hi = _local_box(obj.geometry)
        out.append(LinkShape(shape.link, int(shape.joint), np.asarray(shape.placement, dtype=float),
                             obj.geometry, lo, hi))
    return out


# --------------------------------------------------------------------------------------
# the checks


def moving_ids(product: Product, item_id: str, hierarchy=None) -> set:
    """X and everything below X: what moves with X and is therefore no obstacle to it
    (``hierarchy``: the product's, when the caller has it)."""
    h = hierarchy if hierarchy is not None else build_hierarchy(product)
    return {item_id} | set(h.descendants(item_id))


def _tf(T: np.ndarray):
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _penetration(g1, T1, g2, T2) -> float:
    """penetration(a, b) of two placed convex shapes (0 when apart), by Coal."""
    d = coal.distance(g1, _tf(T1), g2, _tf(T2), coal.DistanceRequest(), coal.DistanceResult())
    return -d if d < 0 else 0.0


def _segment(a: np.ndarray, b: np.ndarray):
    """The segment a–b as a radius-0 Coal capsule and its pose (centre, z along b − a)."""
    d = b - a
    length = float(np.sqrt(d @ d))
    T = np.eye(4)
    T[:3, 3] = (a + b) / 2
    if length > 0:
        z = d / length
        # any unit x ⟂ z, then y = z × x
        x = np.array([z[1], -z[0], 0.0]) if abs(z[2]) < 0.9 else np.array([0.0, z[2], -z[1]])
        x /= np.sqrt(x @ x)
        y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
        T[:3, 0], T[:3, 1], T[:3, 2] = x, y, z
    return coal.Capsule(0.0, length), T


@dataclass
class Sweep:
    """The moving geometry of J trajectories, their K recorded samples end to end.

    The numpy checks take every shape's pose at every sample (``shape_poses``); the compiled
    ones (checkkernel.py) only each shape's bounding-sphere centre (``centres``), and the
    few poses Coal needs are recomputed from ``q``."""

    camera_centres: np.ndarray  # (K, 3)
    traj: np.ndarray  # (K,) trajectory index j of each sample
    sample: np.ndarray  # (K,) sample index within its trajectory
    points: np.ndarray  # (J, N, 3) feature points of each trajectory's item (padded)
    valid: np.ndarray  # (J, N) which of them are real
    shape_poses: Optional[np.ndarray]  # (K, L+1, 4, 4): robot link shapes then the camera box, world
    centres: Optional[np.ndarray] = None  # (K, L+1, 3): their bounding-sphere centres (compiled checks)
    camera_poses: Optional[np.ndarray] = None  # (K, 4, 4)
    q: Optional[np.ndarray] = None  # (K, n) the arm's joint vectors (None: a free camera)
    robot: object = None
    starts: Optional[np.ndarray] = None  # (J + 1,) where each trajectory's samples begin (and the end)


WORTH_LOADING = 2_000_000  # samples × obstacle pieces: the numpy checks of that many take ~0.25 s


def compiled_pays(samples: int, pieces: int) -> bool:
    """Whether to use the compiled checks, loading them from numba's cache when that pays
    (never a first compile: core/numbacache.py): they are loaded, or numba runs in this
    process already (the servo kernel was loaded) or the numpy checks of this many samples
    against this many obstacle pieces would take about as long as importing numba (~0.3 s)."""
    if checkkernel.loaded():
        return True
    return (kernel.loaded() or samples * pieces >= WORTH_LOADING) and checkkernel.ready()


def sweep_of(trajectories: list, points: list, links: list, robot, compiled: Optional[bool] = None) -> Sweep:
    """The sweep of computed trajectories with their items' world feature points (N_j, 3).

    ``compiled``: make it for the compiled checks (checkkernel.py, compiled now if need be),
    or for the numpy ones; None: the compiled ones when they are ready (loaded, or in numba's
    cache) and the kernel models the robot's joints."""
    J = len(trajectories)
    counts = [int(np.asarray(t.camera_poses).reshape(-1, 4, 4).shape[0]) for t in trajectories]
    poses = np.concatenate([np.asarray(t.camera_poses, dtype=float).reshape(-1, 4, 4) for t in trajectories]
                           + [np.zeros((0, 4, 4))])
    K = poses.shape[0]
    traj = np.repeat(np.arange(J), counts)
    starts = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
    sample = np.arange(K) - np.repeat(starts[:-1], counts)
    n_max = max([np.asarray(p).reshape(-1, 3).shape[0] for p in points] + [1])
    P = np.zeros((J, n_max, 3))
    valid = np.zeros((J, n_max), bool)
    for j, p in enumerate(points):
        p = np.asarray(p, dtype=float).reshape(-1, 3)
        P[j, : p.shape[0]] = p
        valid[j, : p.shape[0]] = True
    L = len(links)
    Q = None
    if L and K:
        Q = np.concatenate([np.asarray(t.q, dtype=float).reshape(-1, robot.n) for t in trajectories])
    model = None
    use = checkkernel.load() if compiled is True else compiled is None and checkkernel.ready()
    if use:
        model = checkkernel.joint_model(robot) if L else ()
    if compiled is True and model is None:
        raise ValueError("the compiled checks cannot be used here (numba or the robot's joints)")
    if model is not None:
        centres = np.empty((K, L + 1, 3))
        if L and K:
            joints = np.array([s.joint for s in links], dtype=np.int64)
            # each shape's bounding-sphere centre in its joint's frame
            local = np.array([s.placement[:3, :3] @ ((s.lo + s.hi) / 2) + s.placement[:3, 3] for s in links])
            centres[:, :L] = checkkernel.shape_centres(model, Q, joints, local)
        centres[:, L] = poses[:, :3, 3]
        return Sweep(poses[:, :3, 3].copy(), traj, sample, P, valid, None, centres, poses, Q, robot, starts)
    shape_poses = np.empty((K, L + 1, 4, 4))
    if L and K:
        oMi = joint_poses(robot, Q)
        for i, s in enumerate(links):  # (K·4, 4) @ (4, 4): one 2-D product per shape
            shape_poses[:, i] = (oMi[:, s.joint].reshape(-1, 4) @ s.placement).reshape(K, 4, 4)
    shape_poses[:, L] = poses
    return Sweep(poses[:, :3, 3].copy(), traj, sample, P, valid, shape_poses, None, poses, Q, robot, starts)


_CAMERA_GEOMETRY = coal.Box(*CAMERA_BOX)
_BLOCK = checkkernel.BLOCK  # samples per time block of the occlusion cull
_WINDOWS = ((0, 1), (1, 4), (4, 16), (16, 64), (64, np.inf))  # sample windows of the occlusion checks
_CAMERA_LO = -np.array(CAMERA_BOX) / 2
_CAMERA_HI = np.array(CAMERA_BOX) / 2


def check_sweep(sweep: Sweep, links: list, wanted: list, tolerance: float) -> list:
    """Per trajectory j, {obstacle id: (Occlusion or None, Collision or None)} for the
    obstacles ``wanted[j]`` (the caller leaves out X and what moves with it).

    Each obstacle is checked piece by piece (an item penetrates by > T where one of its
    convex pieces does, SPEC §6 via core.geometry.shapes): the first hit of an item is the
    earliest of its pieces' (sample, then feature or shape index)."""
    T = float(tolerance)
    obstacles, index = [], {}
    for group in wanted:
        for o in group:
            if o.id not in index:
                index[o.id] = len(obstacles)
                obstacles.append(o)
    parts, owner = [], []
    for m, o in enumerate(obstacles):
        for part in o.parts:
            parts.append(part)
            owner.append(m)
    owner = np.array(owner, dtype=int)
    J = len(wanted)
    allowed = np.zeros((J, len(obstacles)), bool)
    for j, group in enumerate(wanted):
        allowed[j, [index[o.id] for o in group]] = True
    occ, col = {}, {}
    if parts and sweep.camera_centres.shape[0]:
        if sweep.centres is not None:
            found = (_occlusions_compiled(sweep, parts, allowed[:, owner], T),
                     _collisions_compiled(sweep, links, parts, allowed[:, owner], T))
        else:
            found = (_occlusions(sweep, parts, allowed[:, owner], T), _collisions(sweep, links, parts, allowed[:, owner], T))
        for source, target in zip(found, (occ, col)):
            for (j, p), hit in source.items():
                key = (j, int(owner[p]))
                if key not in target or hit < target[key]:
                    target[key] = hit
    names = [s.link for s in links] + [CAMERA]
    out = [{o.id: (None, None) for o in group} for group in wanted]
    for (j, m), a in occ.items():  # (the checks found hits only where allowed: in wanted[j])
        oid = obstacles[m].id
        out[j][oid] = (Occlusion(*a), out[j][oid][1])
    for (j, m), b in col.items():
        oid = obstacles[m].id
        out[j][oid] = (out[j][oid][0], Collision(b[0], names[b[1]]))
    return out


@dataclass
class _Part:
    """One convex piece of an obstacle, for the checks."""

    pieces: tuple  # (the piece,)
    pose: np.ndarray
    lo: np.ndarray  # the piece's local bounding box
    hi: np.ndarray
    box: bool  # the piece is its bounding box (a box, or a hull of its 8 corners)


def _part(piece, pose, lo, hi) -> _Part:
    """One convex piece placed at ``pose`` with its local box [lo, hi]."""
    exact = isinstance(piece, coal.Box)
    if not exact and type(piece).__name__.startswith("Convex"):
        pts = np.array(piece.points(), dtype=float).reshape(-1, 3)
        # np.isclose(pts, lo or hi, atol=1e-12) (rtol 1e-5), written out: it is much slower
        at_lo = np.abs(pts - lo) <= 1e-12 + 1e-5 * np.abs(lo)
        at_hi = np.abs(pts - hi) <= 1e-12 + 1e-5 * np.abs(hi)
        corners = {tuple(row) for row in at_hi.tolist()}
        exact = bool((at_lo | at_hi).all()) and len(corners) == 8
    return _Part((piece,), pose, lo, hi, exact)


def _world_boxes(poses, lo, hi):
    """World axis-aligned boxes of local boxes [lo, hi] (…, 3) placed at poses (…, 4, 4)."""
    c = np.broadcast_to((lo + hi) / 2, poses.shape[:-2] + (3,))
    e = np.broadcast_to((hi - lo) / 2, poses.shape[:-2] + (3,))
    R = poses[..., :3, :3]
    wc = poses[..., :3, 3].copy()
    we = np.zeros_like(wc)
    for a in range(3):
        wc += R[..., :, a] * c[..., None, a]
        we += np.abs(R[..., :, a]) * e[..., None, a]
    return wc - we, wc + we


def _occlusions(sweep: Sweep, obstacles: list, allowed: np.ndarray, T: float) -> dict:
    """(j, m) -> the first (sample, feature) of trajectory j occluded by part m.

    1. cull (obstacle, sample) pairs: every line of sight of a sample lies within r_f (the
       features' spread about their centroid) of the axis from the camera centre to the
       centroid, so an obstacle whose bounding sphere is farther than its radius + r_f
       from that axis meets none of them;
    2. the penetration depth of each remaining segment into the part's bounding box
       (separating axes, ``segment_box_depths``; exact for a box, and an upper bound of the
       depth into any shape inside the box: support functions grow with the set), with a
       cull by time blocks, window by window of samples; a part that is not its box
       confirms the segments deeper than T into its box with Coal, in (sample, feature)
       order, until the first confirmed one.
    """
    C = sweep.camera_centres
    lo, hi, poses = _part_arrays(obstacles)
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    centre_w, radius = _part_spheres(lo, hi, R, t)  # (M, 3), (M,)
    counts = sweep.valid.sum(1)
    pbar_j = (sweep.points * sweep.valid[..., None]).sum(1) / np.maximum(counts, 1)[:, None]  # (J, 3)
    spread = np.where(sweep.valid, np.sqrt(((sweep.points - pbar_j[:, None]) ** 2).sum(-1)), 0.0)
    r_f = spread.max(1)[sweep.traj]  # (K,)
    pbar = pbar_j[sweep.traj]  # (K, 3)
    # squared distance of each bounding-sphere centre to each axis C_k → pbar_k, by matmuls
    d = pbar - C
    dd = np.maximum(np.einsum("ki,ki->k", d, d), 1e-300)
    wd = centre_w @ d.T - np.einsum("ki,ki->k", C, d)  # w·d with w = centre − C: (M, K)
    ww = np.einsum("mi,mi->m", centre_w, centre_w)[:, None] - 2.0 * (centre_w @ C.T) + np.einsum("ki,ki->k", C, C)
    u = np.clip(wd / dd, 0.0, 1.0)
    gap2 = ww - 2.0 * u * wd + u * u * dd
    # each trajectory's lines of sight lie in the box of its camera centres and feature
    # points: parts outside it are out for that trajectory
    J = sweep.points.shape[0]
    tlo = np.full((J, 3), np.inf)
    thi = np.full((J, 3), -np.inf)
    np.minimum.at(tlo, sweep.traj, C)
    np.maximum.at(thi, sweep.traj, C)
    pts = np.where(sweep.valid[..., None], sweep.points, np.nan)
    tlo, thi = np.fmin(tlo, np.nanmin(pts, 1)), np.fmax(thi, np.nanmax(pts, 1))
    wlo, whi = _world_boxes(poses, lo, hi)  # (M, 3)
    reach = np.all((tlo[:, None] <= whi[None]) & (thi[:, None] >= wlo[None]), axis=-1) & allowed  # (J, M)
    near = (gap2 <= (radius[:, None] + r_f) ** 2 + 1e-12) & reach[sweep.traj].T  # (M, K)
    mm, kk = np.nonzero(near)
    out = {}
    if mm.size == 0:
        return out
    is_box = np.array([o.box for o in obstacles])
    kb = np.ones(mm.size, bool)
    # box obstacles, time blocks of _BLOCK samples: the lines of sight of a block stay within
    # ρ (how far the camera gets from the block's first sample) of those of its first
    # sample, so a block whose first lines of sight all clear a box by more than ρ (the
    # separating-axis gap is a lower bound on the distance) is clear of it
    ib = np.flatnonzero(kb)
    if ib.size:
        starts = sweep.sample % _BLOCK == 0
        first = np.flatnonzero(starts)
        block = np.cumsum(starts) - 1  # (K,)
        moved = np.sqrt(((C - C[first[block]]) ** 2).sum(1))
        rho = np.maximum.reduceat(moved, first)  # (blocks,)
        keys = mm[ib] * first.size + block[kk[ib]]
        ukeys, inverse = np.unique(keys, return_inverse=True)
        um, ub = ukeys // first.size, ukeys % first.size
        k0 = first[ub]
        c0 = ((lo + hi) / 2)[um][:, None, :]
        A = (C[k0] - t[um])[:, None, :] @ R[um] - c0
        B = (sweep.points[sweep.traj[k0]] - t[um][:, None, :]) @ R[um] - c0
        depth = segment_box_depths(np.broadcast_to(A, B.shape), B, ((hi - lo) / 2)[um][:, None, :])
        depth = np.where(sweep.valid[sweep.traj[k0]], depth, -np.inf).max(1)
        clear = depth < -rho[ub]
        keep = np.ones(mm.size, bool)
        keep[ib[clear[inverse.reshape(-1)]]] = False
        mm, kk, kb = mm[keep], kk[keep], kb[keep]
    # box obstacles, window by window of samples (most offenders hide X from the start, and
    # a (trajectory, obstacle) pair is done at its first hit), in blocks of segments
    jj, samp = sweep.traj[kk], sweep.sample[kk]
    resolved = np.zeros(allowed.shape, bool)
    for a, b in _WINDOWS:
        idx_b = np.flatnonzero(kb & (samp >= a) & (samp < b) & ~resolved[jj, mm])
        hits_m, hits_k, hits_n = [], [], []
        for lo_i in range(0, idx_b.size, 32768):
            sel = idx_b[lo_i: lo_i + 32768]
            m, k = mm[sel], kk[sel]
            Rm, tm = R[m], t[m]
            c0 = ((lo + hi) / 2)[m][:, None, :]
            h = ((hi - lo) / 2)[m][:, None, :]
            A = (C[k] - tm)[:, None, :] @ Rm - c0
            B = (sweep.points[sweep.traj[k]] - tm[:, None, :]) @ Rm - c0
            depth = segment_box_depths(np.broadcast_to(A, B.shape), B, h)  # (b, N)
            r, n = np.nonzero((depth > T) & sweep.valid[sweep.traj[k]])
            hits_m.append(m[r])
            hits_k.append(k[r])
            hits_n.append(n)
        if hits_m:
            hm, hk, hn = np.concatenate(hits_m), np.concatenate(hits_k), np.concatenate(hits_n)
            loose = ~is_box[hm]
            if loose.any():  # confirm with Coal, in order, the first per (trajectory, part)
                keep = ~loose
                order = np.flatnonzero(loose)
                order = order[np.lexsort((hn[order], hk[order], hm[order], sweep.traj[hk[order]]))]
                done = set()
                for r in order:
                    key = (int(sweep.traj[hk[r]]), int(hm[r]))
                    if key in done:
                        continue
                    if _segment_penetration(C[hk[r]], sweep.points[key[0], hn[r]], obstacles[hm[r]]) > T:
                        keep[r] = True
                        done.add(key)
                hm, hk, hn = hm[keep], hk[keep], hn[keep]
            hits_m, hits_k, hits_n = [hm], [hk], [hn]
            found = {}
            _first_hits(found, sweep, np.concatenate(hits_m), np.concatenate(hits_k), np.concatenate(hits_n),
                        lambda sample, n: (sample, n))
            out.update(found)
            for j, m in found:
                resolved[j, m] = True
    return out


def _first_hits(out, sweep, m, k, n, make):
    """out[(j, m)] = make(sample, n) for the first hit (by sample, then n) of each (j, m)."""
    if m.size == 0:
        return
    j = sweep.traj[k]
    order = np.lexsort((n, k, m, j))
    j, m, k, n = j[order], m[order], k[order], n[order]
    firsts = np.flatnonzero(np.r_[True, (j[1:] != j[:-1]) | (m[1:] != m[:-1])])
    for i in firsts:
        out[(int(j[i]), int(m[i]))] = make(int(sweep.sample[k[i]]), int(n[i]))


def segment_box_depths(A, B, h):
    """Penetration depth (SPEC §6) of segments A→B (…, 3) into boxes [−h, h] (…, 3), 0 or
    negative when apart, in the box frame: the least overlap of their projections on the
    separating axes of a segment and a box: the box axes and the segment × each box axis
    (the face normals of their Minkowski difference, so the least overlap is the depth)."""
    lo_s = np.minimum(A, B)
    hi_s = np.maximum(A, B)
    face = np.minimum(hi_s + h, h - lo_s).min(-1)  # box axes
    d = B - A
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    ax, ay, az = A[..., 0], A[..., 1], A[..., 2]
    hx, hy, hz = h[..., 0], h[..., 1], h[..., 2]
    depth = face
    # n = d × e_x = (0, dz, −dy), d × e_y = (−dz, 0, dx), d × e_z = (dy, −dx, 0)
    for n1, n2, p, r in (
        (dz, -dy, ay * dz - az * dy, hy * np.abs(dz) + hz * np.abs(dy)),
        (-dz, dx, -ax * dz + az * dx, hx * np.abs(dz) + hz * np.abs(dx)),
        (dy, -dx, ax * dy - ay * dx, hx * np.abs(dy) + hy * np.abs(dx)),
    ):
        norm = np.sqrt(n1 * n1 + n2 * n2)
        with np.errstate(divide="ignore", invalid="ignore"):
            overlap = np.where(norm > 1e-12 * (1 + np.abs(d).sum(-1)), (r - np.abs(p)) / norm, np.inf)
        depth = np.minimum(depth, overlap)
    return depth


def _segment_penetration(a, b, ob) -> float:
    seg, Ts = _segment(a, b)
    return _obstacle_penetration(seg, Ts, ob)


def _obstacle_penetration(g, T, ob) -> float:
    """penetration(g at T, ob): the deepest over ob's convex pieces (core.geometry.shapes)."""
    return max(_penetration(g, T, piece, ob.pose) for piece in ob.pieces)


def _collisions(sweep: Sweep, links: list, obstacles: list, allowed: np.ndarray, T: float) -> dict:
    """(j, m) -> the first (sample, shape index) of trajectory j colliding with part m:
    world boxes per shape over the sweep, then per sample, cull; Coal decides, in sample
    order and shape order (the camera last), until the first hit."""
    geoms, los, his = _moving_shapes(links)
    # each shape's world box per sample from its bounding sphere (centre R·c + t, radius |e|):
    # looser than the rotated box, and cheap
    c = (los + his) / 2
    r = np.linalg.norm(his - los, axis=1)[None, :, None] / 2
    P = sweep.shape_poses
    wc = P[..., :3, 3] + P[..., :3, 0] * c[None, :, 0:1] + P[..., :3, 1] * c[None, :, 1:2] + P[..., :3, 2] * c[None, :, 2:3]
    wlo, whi = wc - r, wc + r  # (K, L+1, 3)
    lo, hi, poses = _part_arrays(obstacles)
    olo, ohi = _world_boxes(poses, lo, hi)  # (M, 3)
    # shapes that never come near an obstacle over the whole sweep are out at once
    glo, ghi = wlo.min(0), whi.max(0)  # (L+1, 3)
    pair_ok = np.all((glo[:, None] <= ohi[None]) & (ghi[:, None] >= olo[None]), axis=-1)  # (L+1, M)
    cand_m, cand_k, cand_i = [], [], []
    allowed_k = allowed[sweep.traj]  # (K, M)
    for i in np.flatnonzero(pair_ok.any(1)):
        ms = np.flatnonzero(pair_ok[i])
        lo_i, hi_i = wlo[:, i, None, :], whi[:, i, None, :]  # (K, 1, 3)
        ov = np.all((lo_i <= ohi[ms][None]) & (hi_i >= olo[ms][None]), axis=-1) & allowed_k[:, ms]  # (K, M_i)
        ks, js = np.nonzero(ov)
        if ks.size:
            cand_m.append(ms[js])
            cand_k.append(ks)
            cand_i.append(np.full(ks.size, i))
    out = {}
    if not cand_m:
        return out
    mm, kk, ii = np.concatenate(cand_m), np.concatenate(cand_k), np.concatenate(cand_i)
    order = np.lexsort((ii, kk, mm, sweep.traj[kk]))  # trajectory, obstacle, sample, shape
    for r in order:
        key = (int(sweep.traj[kk[r]]), int(mm[r]))
        if key in out:
            continue
        ob, k, i = obstacles[mm[r]], kk[r], ii[r]
        if _obstacle_penetration(geoms[i], sweep.shape_poses[k, i], ob) > T:
            out[key] = (int(sweep.sample[k]), int(i))
    return out


def _part_arrays(parts: list) -> tuple:
    """(lo, hi, poses) of the parts: their local boxes (M, 3) and world poses (M, 4, 4)."""
    lo = np.array([o.lo for o in parts])
    hi = np.array([o.hi for o in parts])
    poses = np.array([o.pose for o in parts])
    return lo, hi, poses


def _part_spheres(lo, hi, R, t) -> tuple:
    """World centres (M, 3) and radii (M,) of the spheres around the parts' boxes."""
    return (R @ ((lo + hi) / 2)[:, :, None])[:, :, 0] + t, np.linalg.norm(hi - lo, axis=1) / 2


def _moving_shapes(links: list) -> tuple:
    """(Coal geometries, local box lows, local box highs) of the robot's link shapes and,
    last, the camera's box."""
    geoms = [s.geometry for s in links] + [_CAMERA_GEOMETRY]
    los = np.array([s.lo for s in links] + [_CAMERA_LO])
    his = np.array([s.hi for s in links] + [_CAMERA_HI])
    return geoms, los, his


def _occlusions_compiled(sweep: Sweep, parts: list, allowed: np.ndarray, T: float) -> dict:
    """``_occlusions`` by the compiled loops (checkkernel.occlusions): the same culls and
    depths sample by sample; Coal confirms the lines of sight deeper than T into the box of
    a part that is not its box, in (sample, feature) order, until the first confirmed."""
    lo, hi, poses = _part_arrays(parts)
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    c0 = (lo + hi) / 2
    centre_w, radius = _part_spheres(lo, hi, R, t)
    wlo, whi = _world_boxes(poses, lo, hi)
    is_box = np.array([o.box for o in parts])
    C = sweep.camera_centres
    hits, rows = checkkernel.occlusions(C, sweep.starts, sweep.points, sweep.valid, allowed, R, t, c0, (hi - lo) / 2,
                                        centre_w, radius, wlo, whi, is_box, T)
    out = {}
    for j, m in zip(*np.nonzero(hits[:, :, 0] >= 0)):
        out[(int(j), int(m))] = (int(hits[j, m, 0]), int(hits[j, m, 1]))
    for j, m, k, n in rows.tolist():
        if (j, m) in out:
            continue
        if _segment_penetration(C[k], sweep.points[j, n], parts[m]) > T:
            out[(j, m)] = (int(sweep.sample[k]), n)
    return out


def _collisions_compiled(sweep: Sweep, links: list, parts: list, allowed: np.ndarray, T: float) -> dict:
    """``_collisions`` by the compiled loops (checkkernel.collision_candidates): the same
    bounding-sphere cull sample by sample; Coal decides the candidates in (trajectory,
    part, sample, shape) order, the first penetration > T of a pair being its hit."""
    geoms, los, his = _moving_shapes(links)
    radii = np.linalg.norm(his - los, axis=1) / 2
    lo, hi, poses = _part_arrays(parts)
    olo, ohi = _world_boxes(poses, lo, hi)
    rows = checkkernel.collision_candidates(sweep.centres, radii, sweep.starts, allowed, olo, ohi)
    out = {}
    joints = {}  # sample -> joint poses, for the shapes Coal looks at
    L = len(links)
    for m, k, i in rows.tolist():
        key = (int(sweep.traj[k]), m)
        if key in out:
            continue
        if i == L:
            pose = sweep.camera_poses[k]
        else:
            if k not in joints:
                joints[k] = joint_poses(sweep.robot, sweep.q[k: k + 1])[0]
            pose = joints[k][links[i].joint] @ links[i].placement
        if _obstacle_penetration(geoms[i], pose, parts[m]) > T:
            out[key] = (int(sweep.sample[k]), i)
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
