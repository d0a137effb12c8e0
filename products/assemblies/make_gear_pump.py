"""Builds the bundled gear pump geometry from primitives (run from anywhere):

    python products/assemblies/make_gear_pump.py

writes ``products/meshes/gear_pump_body.stl`` (the housing: a floor and four corner posts,
five convex bodies, in mm, in the body's item frame) used by ``products/gear_pump.yaml``,
and ``products/assemblies/gear_pump.glb``: the same pump as a glTF scene (node tree: the
drive shaft assembly as a group node; node names are the product's ids; node transforms
are the poses; each node's mesh is in its own frame, in metres; +Y up as glTF wants). Each node carries its
extraction directions in glTF ``extras`` ({"extract": {label: [x, y, z]}}), which
``disasm import`` reads. The numbers are those of ``products/gear_pump.yaml``.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
YAW = -1.5708  # every item frame is turned like the pump on the table (SPEC §1 poses)

# id: (world centre, shape, item-frame extraction directions or None for the default +z)
#   shape: ("box", (sx, sy, sz) item frame) | ("cylinder", radius, length) | ("body",)
PARTS = {
    "cover": ((0.49, 0.11, 0.14), ("box", (0.09, 0.09, 0.02)), None),
    "o_ring": ((0.455, 0.115, 0.0825), ("cylinder", 0.007, 0.005), None),
    "drive_gear": ((0.49, 0.09, 0.11), ("cylinder", 0.02, 0.01), None),
    "driven_gear": ((0.49, 0.13, 0.11), ("cylinder", 0.02, 0.01), None),
    "drive_shaft": ((0.49, 0.09, 0.0925), ("cylinder", 0.006, 0.025), {"out": (1, 0, 0)}),
    "driven_shaft": ((0.49, 0.13, 0.0925), ("cylinder", 0.006, 0.025), {"out": (-1, 0, 0)}),
    "key": ((0.499, 0.09, 0.0985), ("box", (0.004, 0.006, 0.013)), {"out": (0, 1, 0)}),
    "shaft_seal": ((0.49, 0.0985, 0.085), ("box", (0.005, 0.006, 0.01)), {"out": (0, -1, 0)}),
    "bushing1": ((0.474, 0.09, 0.085), ("box", (0.006, 0.008, 0.01)), {"out": (0, 1, 0)}),
    "bushing2": ((0.474, 0.13, 0.085), ("box", (0.006, 0.008, 0.01)), {"out": (0, 1, 0)}),
    "body": ((0.49, 0.11, 0.08), ("body",), {"down": (0, 0, -1)}),
}
SCREWS = {f"screw{i + 1}": (x, y, 0.14) for i, (x, y) in enumerate([(0.46, 0.08), (0.52, 0.08), (0.46, 0.14), (0.52, 0.14)])}
SCREW = ("cylinder", 0.002, 0.03)
GROUPS = {"drive_asm": ((0.49, 0.09, 0.115), ["drive_shaft", "drive_gear", "key"])}


def body_mesh_mm() -> trimesh.Trimesh:
    """The housing in its item frame (origin on the floor's top face), in mm: a 100 × 100 ×
    80 floor and four 12 × 12 × 50 posts at (±30, ±30) that carry the cover."""
    floor = trimesh.creation.box(extents=(100, 100, 80))
    floor.apply_translation((0, 0, -40))
    posts = []
    for x in (-30, 30):
        for y in (-30, 30):
            p = trimesh.creation.box(extents=(12, 12, 50))
            p.apply_translation((x, y, 25))
            posts.append(p)
    return trimesh.util.concatenate([floor] + posts)


def shape_mesh(shape) -> trimesh.Trimesh:
    if shape[0] == "box":
        return trimesh.creation.box(extents=shape[1])
    if shape[0] == "cylinder":
        return trimesh.creation.cylinder(radius=shape[1], height=shape[2], sections=48)
    m = body_mesh_mm()
    m.apply_scale(0.001)
    return m


def pose(xyz, yaw=YAW) -> np.ndarray:
    m = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    m[:3, 3] = xyz
    return m


# glTF is +Y up: the scene is written turned by Rx(-90°), and `disasm import` turns it back.
Z_TO_Y = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=float)
Y_TO_Z = np.linalg.inv(Z_TO_Y)


def scene() -> trimesh.Scene:
    """The pump as a glTF-ready scene: a top node 'gear_pump', the group node 'drive_asm'."""
    sc = trimesh.Scene()
    sc.graph.update(frame_from=sc.graph.base_frame, frame_to="gear_pump", matrix=np.eye(4))
    member_of = {m: g for g, (_, ms) in GROUPS.items() for m in ms}
    for g, (xyz, _) in GROUPS.items():
        sc.graph.update(frame_from="gear_pump", frame_to=g, matrix=Z_TO_Y @ pose(xyz) @ Y_TO_Z)
    items = [(k, c, s, e) for k, (c, s, e) in PARTS.items()] + [(k, c, SCREW, None) for k, c in SCREWS.items()]
    for name, centre, shape, _ in items:
        parent = member_of.get(name, "gear_pump")
        world = pose(centre)
        local = world if parent == "gear_pump" else np.linalg.inv(pose(GROUPS[parent][0])) @ world
        mesh = shape_mesh(shape)
        mesh.apply_transform(Z_TO_Y)
        sc.add_geometry(mesh, geom_name=name, node_name=name, parent_node_name=parent,
                        transform=Z_TO_Y @ local @ Y_TO_Z)
    return sc


def with_extras(glb: bytes) -> bytes:
    """The GLB with each node's extraction directions in its ``extras``."""
    length = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20:20 + length])
    for node in doc.get("nodes", []):
        extract = PARTS.get(node.get("name"), (None, None, None))[2]
        if extract:
            node["extras"] = {"extract": {k: list(v) for k, v in extract.items()}}
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    rest = glb[20 + length:]
    head = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + len(rest))
    return head + struct.pack("<I4s", len(text), b"JSON") + text + rest


def main() -> None:
    meshes = HERE.parent / "meshes"
    meshes.mkdir(exist_ok=True)
    body_mesh_mm().export(str(meshes / "gear_pump_body.stl"))
    data = trimesh.exchange.gltf.export_glb(scene(), include_normals=False)
    (HERE / "gear_pump.glb").write_bytes(with_extras(data))
    print(f"wrote {meshes / 'gear_pump_body.stl'} and {HERE / 'gear_pump.glb'}")


if __name__ == "__main__":
    main()
