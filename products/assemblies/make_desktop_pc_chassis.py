"""Builds ``products/meshes/desktop_pc_chassis.stl``, the desktop PC's chassis used by
``products/desktop_pc.yaml`` (run from anywhere: ``python products/assemblies/make_desktop_pc_chassis.py``).

The chassis is three convex bodies, given here as world boxes (m): the tray the parts stand
on, and two posts that carry the side cover. The mesh is written in the chassis item frame
(pose xyz (0.50, 0.11, 0.0), yaw -1.5708: item x = -world y, item y = world x), in mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

POSE = (0.50, 0.11, 0.0)
BOXES = [  # (lo, hi), world
    ((0.40, 0.02, -0.01), (0.58, 0.20, 0.01)),  # tray
    ((0.533, 0.145, 0.01), (0.54, 0.155, 0.08)),  # post under the side cover, by the GPU
    ((0.46, 0.15, 0.01), (0.47, 0.16, 0.08)),  # post under its front corner
]


def chassis_mesh_mm() -> trimesh.Trimesh:
    parts = []
    for lo, hi in BOXES:
        lo, hi = np.subtract(lo, POSE), np.subtract(hi, POSE)
        ilo = np.array([-hi[1], lo[0], lo[2]])
        ihi = np.array([-lo[1], hi[0], hi[2]])
        b = trimesh.creation.box(extents=(ihi - ilo) * 1000)
        b.apply_translation((ilo + ihi) / 2 * 1000)
        parts.append(b)
    return trimesh.util.concatenate(parts)


def main() -> None:
    out = Path(__file__).resolve().parent.parent / "meshes" / "desktop_pc_chassis.stl"
    out.parent.mkdir(exist_ok=True)
    chassis_mesh_mm().export(str(out))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
