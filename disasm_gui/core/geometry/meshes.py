"""Triangle mesh files (SPEC §6): STL, OBJ, PLY, OFF, glTF/GLB, 3MF, read with trimesh.

``read_mesh`` returns plain arrays (vertices n×3 float, faces m×3 int) in the file's own
coordinates times ``scale``; a scene (glTF, 3MF, an OBJ with several objects) is flattened
into one mesh with its node transforms applied. Everything that goes wrong is a
``MeshError`` with a one-line message, never a library traceback.

A small cache keyed by (resolved path, modification time, scale) keeps the app and the
inference from reading the same file again; the arrays it hands out are read-only.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import numpy as np

MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".gltf", ".glb", ".3mf")
CACHE_SIZE = 32

_cache: "OrderedDict[tuple, tuple]" = OrderedDict()


class MeshError(ValueError):
    """A mesh file that is missing, unreadable or empty (one-line message)."""


def read_mesh(path, scale=1.0):
    """(V, F) of a mesh file times ``scale``. Raises MeshError."""
    p = Path(path)
    try:
        resolved = p.resolve()
        mtime = resolved.stat().st_mtime_ns
    except OSError:
        raise MeshError(f"mesh file not found: {path}") from None
    if not resolved.is_file():
        raise MeshError(f"mesh file not found: {path}")
    key = (str(resolved), mtime, float(scale))
    hit = _cache.get(key)
    if hit is not None:
        _cache.move_to_end(key)
        return hit
    V, F = _load(resolved, str(path))
    V = V * float(scale)
    V.setflags(write=False)
    F.setflags(write=False)
    _cache[key] = (V, F)
    while len(_cache) > CACHE_SIZE:
        _cache.popitem(last=False)
    return V, F


def _load(resolved: Path, shown: str):
    suffix = resolved.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshError(f"cannot read mesh {shown}: unknown format '{suffix or '(none)'}' "
                        f"(use one of {', '.join(MESH_SUFFIXES)})")
    try:
        import trimesh

        loaded = trimesh.load(str(resolved), process=False)
        if isinstance(loaded, trimesh.Scene):  # glTF, 3MF, OBJ with parts: node transforms applied
            parts = [m for m in loaded.dump() if hasattr(m, "faces")]
        else:
            parts = [loaded] if hasattr(loaded, "faces") else []
    except Exception as exc:  # trimesh raises many kinds; the user gets one line
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MeshError(f"cannot read mesh {shown}: {detail}") from None
    Vs, Fs, base = [], [], 0
    for m in parts:
        v = np.asarray(m.vertices, dtype=float).reshape(-1, 3)
        f = np.asarray(m.faces, dtype=np.int64).reshape(-1, 3)
        Vs.append(v)
        Fs.append(f + base)
        base += len(v)
    V = np.concatenate(Vs) if Vs else np.zeros((0, 3))
    F = np.concatenate(Fs) if Fs else np.zeros((0, 3), dtype=np.int64)
    if len(F) == 0 or len(V) == 0:
        raise MeshError(f"mesh {shown} has no triangles")
    if not np.all(np.isfinite(V)):
        raise MeshError(f"mesh {shown} has non-finite vertex coordinates")
    if F.min() < 0 or F.max() >= len(V):
        raise MeshError(f"mesh {shown} has faces that index missing vertices")
    return merge_vertices(V, F)


def merge_vertices(V, F):
    """One vertex for each distinct position (an STL repeats them per triangle), so that
    faces sharing a corner share its index (``connected_bodies`` needs it)."""
    V = np.ascontiguousarray(V, dtype=float) + 0.0  # -0.0 and 0.0 alike
    if len(V) == 0:
        return V, F
    bits = V.view(np.uint64)  # exact positions, sorted as integers (much faster than rows)
    order = np.lexsort((bits[:, 2], bits[:, 1], bits[:, 0]))
    ranked = bits[order]
    new = np.ones(len(V), dtype=bool)
    new[1:] = np.any(ranked[1:] != ranked[:-1], axis=1)
    inverse = np.empty(len(V), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    first = order[new]
    return V[first].copy(), inverse.reshape(-1)[F].astype(np.int64)


def clear_cache() -> None:
    _cache.clear()


def connected_bodies(V, F) -> list:
    """The faces of each connected body of a mesh (lists of face-index arrays): faces that
    share a vertex belong to the same body. Vectorised hook-and-compress labelling."""
    F = np.asarray(F, dtype=np.int64)
    if len(F) == 0:
        return []
    label = np.arange(len(V), dtype=np.int64)
    while True:
        low = label[F].min(axis=1)
        new = label.copy()
        np.minimum.at(new, F.ravel(), np.repeat(low, 3))
        np.minimum.at(new, label[F].ravel(), np.repeat(low, 3))  # hook the roots too
        while True:  # pointer jumping
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, label):
            break
        label = new
    face_label = label[F[:, 0]]
    order = np.argsort(face_label, kind="stable")
    _, starts = np.unique(face_label[order], return_index=True)
    return [np.sort(chunk) for chunk in np.split(order, starts[1:])]
