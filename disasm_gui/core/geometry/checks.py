"""Checks of a product that need the geometry package (``core.loading`` runs them with the
other load-time checks): every mesh file can be read, has triangles and has a volume."""

from __future__ import annotations

from pathlib import Path

from ..product.model import MESH
from ..product.problems import Problem

# numpy, Coal and the mesh readers are imported only for a product that has a mesh: loading
# every other product (``disasm validate``) does not pay for them.


def mesh_problems(product, base_dir=None) -> list:
    """A located problem for each mesh that is missing, unreadable, empty or flat."""
    if base_dir is None and product.source:
        base_dir = str(Path(product.source).parent)
    out = []
    for section in ("components", "fasteners"):
        for i, item in enumerate(getattr(product, section)):
            shape = item.shape
            if shape is None or shape.kind != MESH or not shape.mesh or not shape.scale > 0:
                continue
            from .meshes import MeshError
            from .shapes import check_volume, mesh_bodies, mesh_path

            if not mesh_path(shape, base_dir).is_file():
                continue  # validation already says the file is missing
            try:  # readable, with triangles, every body with a volume (no hull: that waits for use)
                for what, points in mesh_bodies(shape, base_dir):
                    check_volume(points, what)
            except MeshError as exc:
                out.append(Problem(str(exc), f"{section}[{i}].shape.mesh"))
    return out
