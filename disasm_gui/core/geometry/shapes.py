"""Item shapes as Coal collision geometry, and the SPEC §6 words *distance* and *penetration*.

Primitives map one to one: box → ``coal.Box``, cylinder (along item z, centred) →
``coal.Cylinder``, sphere → ``coal.Sphere``. For those, Coal's GJK/EPA gives the exact
signed distance (negative: the penetration depth, i.e. the length of the smallest
translation that separates the two solids).

Meshes: the smallest separating translation of two non-convex solids is not something any
library computes exactly, and a BVH of triangles only knows surfaces (a part sitting wholly
inside a closed mesh would be "at a distance" from it). We therefore take each *connected
body* of a mesh file as the convex hull of its vertices (``coal.Convex``): exact for convex
bodies (a box, a shaft, a plate, a screw modelled as a cylinder), conservative (the solid
grows to its hull) for a non-convex body. Distance between two items is the least over
their bodies; penetration the largest over pairs of bodies (exact when each item is one
convex body; a lower bound otherwise). A concave part such as a housing with a cavity is
given as several convex bodies in its file (walls, floor), which is what our importer and
the bundled assemblies do.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import coal
import numpy as np

from ..product.model import BOX, CYLINDER, MESH, SPHERE, Shape
from .meshes import MeshError, connected_bodies, read_mesh

CYLINDER_SECTIONS = 32
SPHERE_SUBDIVISIONS = 2
FLAT = 1e-9  # m: a body thinner than this in every direction has no volume


def mesh_path(shape: Shape, base_dir=None) -> Path:
    """The mesh file of a shape, relative to the product file's folder (``base_dir``)."""
    p = Path(shape.mesh)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    return p


def _vec3s(points):
    v = coal.StdVec_Vec3s()
    v.extend([np.asarray(p, dtype=float) for p in points])
    return v


def check_volume(points, what="mesh"):
    """The distinct points, or MeshError for a flat (zero-volume) set, which qhull cannot
    take (it would abort the process)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) < 64:  # mesh vertices come merged already; a few points are cheap to dedupe
        pts = np.unique(pts, axis=0)
    if len(pts) < 4:
        raise MeshError(f"{what} has no volume (fewer than 4 distinct points)")
    centred = pts - pts.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    thickness = np.ptp(centred @ vt[-1])
    if thickness <= max(FLAT, 1e-9 * np.ptp(centred @ vt[0])):
        raise MeshError(f"{what} has no volume (all its points lie in a plane)")
    return pts


def convex_hull(points, what="mesh"):
    """coal.Convex hull of points (MeshError for a flat set)."""
    return coal.Convex.convexHull(_vec3s(check_volume(points, what)), False, "")


def mesh_bodies(shape: Shape, base_dir=None) -> list:
    """The vertices of each connected body of a mesh shape (MeshError for a bad one)."""
    V, F = read_mesh(mesh_path(shape, base_dir), shape.scale)
    bodies = connected_bodies(V, F)
    out = []
    for k, faces in enumerate(bodies):
        what = f"mesh {shape.mesh}" + (f" (body {k + 1} of {len(bodies)})" if len(bodies) > 1 else "")
        out.append((what, V[np.unique(F[faces])]))
    return out


_hulls: dict = {}  # (resolved path, mtime, scale) -> convex pieces: a hull of a big mesh takes seconds
HULL_CACHE_SIZE = 32


def coal_pieces(shape: Shape, base_dir=None) -> list:
    """The convex Coal geometries of a shape in the item frame: one for a primitive, one per
    connected body for a mesh. Raises MeshError for a bad mesh, ValueError for a bad size."""
    if shape.kind == BOX:
        sx, sy, sz = (float(v) for v in shape.size)
        if min(sx, sy, sz) <= 0:
            raise ValueError("box sizes must be > 0")
        return [coal.Box(sx, sy, sz)]
    if shape.kind == CYLINDER:
        if shape.radius <= 0 or shape.length <= 0:
            raise ValueError("cylinder radius and length must be > 0")
        return [coal.Cylinder(float(shape.radius), float(shape.length))]
    if shape.kind == SPHERE:
        if shape.radius <= 0:
            raise ValueError("sphere radius must be > 0")
        return [coal.Sphere(float(shape.radius))]
    if shape.kind == MESH:
        path = mesh_path(shape, base_dir)
        try:
            key = (str(path.resolve()), path.stat().st_mtime_ns, float(shape.scale))
        except OSError:
            key = None
        if key is not None and key in _hulls:
            return list(_hulls[key])
        out = [convex_hull(points, what) for what, points in mesh_bodies(shape, base_dir)]
        if key is not None:
            _hulls[key] = tuple(out)
            while len(_hulls) > HULL_CACHE_SIZE:
                _hulls.pop(next(iter(_hulls)))
        return out
    raise ValueError(f"unknown shape kind {shape.kind!r}")


def coal_geometry(shape: Shape, base_dir=None):
    """One Coal geometry of a shape in the item frame (a mesh: the convex hull of all its
    vertices; ``coal_pieces`` keeps its connected bodies apart)."""
    if shape.kind == MESH:
        V, _ = read_mesh(mesh_path(shape, base_dir), shape.scale)
        return convex_hull(V, f"mesh {shape.mesh}")
    return coal_pieces(shape, base_dir)[0]


def transform(matrix) -> "coal.Transform3s":
    m = np.asarray(matrix, dtype=float)
    return coal.Transform3s(np.ascontiguousarray(m[:3, :3]), np.ascontiguousarray(m[:3, 3]))


def triangles(shape: Shape, base_dir=None):
    """(V, F) of a shape in the item frame, primitives tessellated, for drawing."""
    import trimesh

    if shape.kind == BOX:
        m = trimesh.creation.box(extents=[float(v) for v in shape.size])
    elif shape.kind == CYLINDER:
        m = trimesh.creation.cylinder(radius=float(shape.radius), height=float(shape.length),
                                      sections=CYLINDER_SECTIONS)
    elif shape.kind == SPHERE:
        m = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=float(shape.radius))
    elif shape.kind == MESH:
        return read_mesh(mesh_path(shape, base_dir), shape.scale)
    else:
        raise ValueError(f"unknown shape kind {shape.kind!r}")
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


def local_points(geometry) -> Optional[np.ndarray]:
    """Points whose hull is the geometry (convex), for bounding boxes; None for primitives."""
    if isinstance(geometry, coal.ConvexBase) and not isinstance(geometry, (coal.Box, coal.Sphere, coal.Cylinder)):
        return np.array(geometry.points(), dtype=float).reshape(-1, 3)
    return None


def world_aabb(geometry, matrix):
    """Exact world axis-aligned bounding box (lo, hi) of a convex piece at pose ``matrix``."""
    m = np.asarray(matrix, dtype=float)
    R, t = m[:3, :3], m[:3, 3]
    if isinstance(geometry, coal.Box):
        half = np.abs(R) @ np.asarray(geometry.halfSide, dtype=float)
    elif isinstance(geometry, coal.Sphere):
        half = np.full(3, float(geometry.radius))
    elif isinstance(geometry, coal.Cylinder):
        u = R[:, 2]
        half = geometry.radius * np.sqrt(np.clip(1.0 - u * u, 0.0, 1.0)) + geometry.halfLength * np.abs(u)
    else:
        pts = local_points(geometry) @ R.T + t
        return pts.min(axis=0), pts.max(axis=0)
    return t - half, t + half


@dataclass
class ItemGeometry:
    """A component's or fastener's solid in the world: its Coal geometry, pose and box."""

    id: str
    geometry: object  # coal geometry in the item frame (coal_geometry)
    matrix: np.ndarray  # 4×4 item pose in the world
    lo: np.ndarray  # world AABB
    hi: np.ndarray
    kind: str = "component"  # or "fastener"
    pieces: tuple = ()  # convex pieces (item frame) used by distance and penetration
    tf: object = None  # coal.Transform3s of matrix

    def __post_init__(self):
        if not self.pieces:
            self.pieces = (self.geometry,)
        if self.tf is None:
            self.tf = transform(self.matrix)


def item_geometry(item_id, shape, matrix, base_dir=None, kind="component") -> ItemGeometry:
    pieces = coal_pieces(shape, base_dir)
    geometry = pieces[0] if len(pieces) == 1 else coal_geometry(shape, base_dir)
    boxes = [world_aabb(p, matrix) for p in pieces]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    return ItemGeometry(item_id, geometry, np.asarray(matrix, dtype=float), lo, hi, kind, tuple(pieces))


def item_geometries(product, base_dir=None) -> dict:
    """id → ItemGeometry for every component and fastener with both a shape and a pose,
    components first, in file order. Raises MeshError/ValueError for a bad shape (validation
    reports those first)."""
    if base_dir is None and product.source:
        base_dir = str(Path(product.source).parent)
    out = {}
    for kind, group in (("component", product.components), ("fastener", product.fasteners)):
        for it in group:
            if it.shape is not None and it.pose is not None:
                out[it.id] = item_geometry(it.id, it.shape, it.pose.matrix(), base_dir, kind)
    return out


_REQUEST = coal.DistanceRequest()


def signed_distance(a: ItemGeometry, b: ItemGeometry, offset=None) -> float:
    """Signed distance between a and b (b translated by ``offset``, world): > 0 apart,
    < 0 minus the penetration depth; over pieces: the least distance when apart, else minus
    the deepest pairwise penetration."""
    tb = b.tf
    if offset is not None:
        tb = coal.Transform3s(b.tf.getRotation(), b.tf.getTranslation() + np.asarray(offset, dtype=float))
    best = np.inf
    deepest = 0.0
    for pa in a.pieces:
        for pb in b.pieces:
            d = coal.distance(pa, a.tf, pb, tb, _REQUEST, coal.DistanceResult())
            best = min(best, d)
            deepest = min(deepest, d)
    return deepest if deepest < 0 else best


def distance(a: ItemGeometry, b: ItemGeometry) -> float:
    """SPEC §6 distance(a, b): Euclidean distance, 0 when they touch or overlap."""
    return max(0.0, signed_distance(a, b))


def penetration(a: ItemGeometry, b: ItemGeometry) -> float:
    """SPEC §6 penetration(a, b): length of the smallest translation separating them, 0 when
    they do not overlap."""
    return max(0.0, -signed_distance(a, b))
