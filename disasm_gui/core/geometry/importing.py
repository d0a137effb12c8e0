"""Import of CAD and mesh assemblies into a product (``disasm import``, File › Import).

What is read (every failure is an ``AssemblyError`` with a one-line message):

- a glTF/GLB or 3MF scene: the node tree becomes the subassembly hierarchy (a node with
  children is a subassembly, a node with a mesh a part; a node with both is a subassembly
  holding a part of the same name), node names become ids (made valid and unique), node
  transforms become poses. glTF is +Y up by its specification: it is turned to the
  product's +Z up (``up="y"``, the default for glTF); 3MF is +Z up. A node's glTF
  ``extras`` may carry ``{"extract": {label: [x, y, z]}}`` (item frame).
- an OBJ file: each object (``o``) or group (``g``) is a part;
- a folder: each STL, PLY, OFF or OBJ file in it is a part named after the file;
- a single STL, PLY or OFF file: each connected body is a part;
- STEP (``.step``, ``.stp``) with the optional extra ``cad`` (OpenCascade through
  cadquery-ocp): each solid is a part, named after the file and its rank (``NAME_1``...),
  its faces meshed to 0.1 mm; STEP lengths are taken as mm.

A part whose name looks like a fastener (``FASTENER_WORDS``, configurable) becomes a
fastener. Parts without their own frame (OBJ objects, folder files, STEP solids) get a
pose at the centre of their bounding box with the axes of the assembly. Scale and shear of
a node transform are baked into the mesh, so that poses stay rigid. Each part's mesh is
written as ``meshes/ID.stl`` beside the product, in its item frame, and referenced
relative to the product file. Feature points default to four points on the item's +z face
(the side the camera sees), inset from its corners. Then the SPEC §6 inference runs and
its unions and fastens are added, without costs (``costs``: optional default costs).
"""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from ..product.model import (
    Component, Fastener, Pose, Product, Shape, Subassembly, Tool, DEFAULT_EXTRACT,
)
from . import inference
from .meshes import MeshError, connected_bodies

FASTENER_WORDS = ("screw", "bolt", "nut", "rivet", "clip", "pin")
FEATURE_INSET = 0.2  # features sit this fraction of the face's size in from its corners
SCENE_SUFFIXES = (".glb", ".gltf", ".3mf")
PART_SUFFIXES = (".stl", ".ply", ".off", ".obj")
STEP_SUFFIXES = (".step", ".stp")
CAD_HINT = "STEP import needs the optional extra: pip install 'disasm-gui[cad]' (OpenCascade through cadquery-ocp)"
Y_UP_TO_Z_UP = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)  # Rx(+90°)


class AssemblyError(ValueError):
    """An assembly file that cannot be imported (one-line message)."""


@dataclass
class Part:
    name: str
    matrix: np.ndarray  # 4×4 rigid item frame in the world
    V: np.ndarray  # vertices in the item frame (m)
    F: np.ndarray
    extract: Optional[dict] = None


@dataclass
class Group:
    name: str
    matrix: np.ndarray
    children: list = field(default_factory=list)  # Part or Group


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
def read_assembly(path, up=None) -> Group:
    """The part tree of an assembly file or folder. Raises AssemblyError."""
    p = Path(path)
    if not p.exists():
        raise AssemblyError(f"no such file or folder: {path}")
    if p.is_dir():
        return _read_folder(p)
    suffix = p.suffix.lower()
    if suffix in STEP_SUFFIXES:
        return _read_step(p)
    if suffix in (".glb", ".gltf"):
        extras, order = _gltf_nodes(p)
        return _read_scene(p, "y" if up is None else up, extras, order)
    if suffix == ".3mf":
        return _read_scene(p, "z" if up is None else up, {}, {})
    if suffix == ".obj":
        return _read_obj(p)
    if suffix in (".stl", ".ply", ".off"):
        return _read_single(p)
    raise AssemblyError(f"cannot import {p.name}: unknown format '{suffix or '(none)'}' "
                        f"(glTF/GLB, 3MF, OBJ, STL, PLY, OFF, STEP, or a folder of parts)")


def _rigid(m):
    """(rigid 4×4, 3×3 rest) with m[:3,:3] = R @ rest, R a rotation (polar decomposition)."""
    A = np.asarray(m, dtype=float)[:3, :3]
    U, _, Vt = np.linalg.svd(A)
    R = U @ Vt
    if np.linalg.det(R) < 0:  # a mirror: keep it in the mesh
        U[:, -1] *= -1
        R = U @ Vt
    out = np.eye(4)
    out[:3, :3] = R
    out[:3, 3] = np.asarray(m, dtype=float)[:3, 3]
    return out, R.T @ A


def _centred_part(name, V, F, extract=None) -> Part:
    V = np.asarray(V, dtype=float)
    centre = (V.min(axis=0) + V.max(axis=0)) / 2
    m = np.eye(4)
    m[:3, 3] = centre
    return Part(name, m, V - centre, np.asarray(F, dtype=np.int64), extract)


def _glb_json(data: bytes) -> dict:
    if len(data) < 20 or data[:4] != b"glTF":
        raise AssemblyError("not a GLB file (no glTF header)")
    length, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON":
        raise AssemblyError("GLB file without its JSON chunk")
    return json.loads(data[20:20 + length].decode("utf-8"))


def _gltf_nodes(p: Path):
    """glTF node checks trimesh does not make (cycles, shared children); the nodes'
    ``extras.extract`` by node name, and each name's place in the file (node order)."""
    try:
        raw = p.read_bytes()
        doc = _glb_json(raw) if p.suffix.lower() == ".glb" else json.loads(raw.decode("utf-8"))
    except AssemblyError as exc:
        raise AssemblyError(f"cannot read {p.name}: {exc}") from None
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise AssemblyError(f"cannot read {p.name}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    nodes = doc.get("nodes", []) if isinstance(doc, dict) else []
    parent = {}
    for i, n in enumerate(nodes):
        for c in n.get("children", []) if isinstance(n, dict) else []:
            if not isinstance(c, int) or not 0 <= c < len(nodes):
                raise AssemblyError(f"{p.name}: node {_node_name(nodes, i)} lists a child {c!r} that does not exist")
            if c in parent:
                raise AssemblyError(f"{p.name}: node {_node_name(nodes, c)} is a child of both "
                                    f"{_node_name(nodes, parent[c])} and {_node_name(nodes, i)}: the node tree must be a tree")
            parent[c] = i
    for i in range(len(nodes)):
        seen, cur = [i], parent.get(i)
        while cur is not None:
            if cur == i:
                chain = " → ".join(_node_name(nodes, k) for k in reversed(seen + [i]))
                raise AssemblyError(f"{p.name}: the node tree has a cycle: {chain}")
            if cur in seen:
                break
            seen.append(cur)
            cur = parent.get(cur)
    out, order = {}, {}
    for i, n in enumerate(nodes):
        if not isinstance(n, dict):
            continue
        order.setdefault(n.get("name", ""), i)
        if isinstance(n.get("extras"), dict) and isinstance(n["extras"].get("extract"), dict):
            out[n.get("name", "")] = n["extras"]["extract"]
    return out, order


def _node_name(nodes, i):
    n = nodes[i] if 0 <= i < len(nodes) else {}
    return f"'{n.get('name')}'" if isinstance(n, dict) and n.get("name") else f"#{i}"


def _read_scene(p: Path, up: str, extras: dict, order: dict) -> Group:
    try:
        import trimesh

        scene = trimesh.load(str(p), force="scene")
    except Exception as exc:
        raise AssemblyError(f"cannot read {p.name}: {_one_line(exc)}") from None
    graph = scene.graph
    C = Y_UP_TO_Z_UP if up == "y" else np.eye(4)
    Ci = np.linalg.inv(C)
    children = {}
    for a, b, _ in graph.to_edgelist():
        children.setdefault(a, []).append(b)
    for kids in children.values():  # the file's node order (trimesh lists them otherwise)
        kids.sort(key=lambda n: order.get(n, len(order)))
    geometry_of = {n: graph[n][1] for n in graph.nodes_geometry}

    def world(node):
        m, _ = graph.get(frame_to=node, frame_from=graph.base_frame)
        return C @ m @ Ci  # the same change of basis on the world and on the node frame

    def build(node):
        m = world(node)
        rigid, rest = _rigid(m)
        part = None
        gname = geometry_of.get(node)
        if gname is not None:
            geom = scene.geometry.get(gname)
            V = np.asarray(getattr(geom, "vertices", np.zeros((0, 3))), dtype=float)
            F = np.asarray(getattr(geom, "faces", np.zeros((0, 3))), dtype=np.int64)
            if len(F):
                V = (V @ C[:3, :3].T) @ rest.T  # node coordinates turned up, scale baked in
                part = Part(node, rigid, V, F, extras.get(node))
        kids = [k for k in (build(c) for c in children.get(node, [])) if k is not None]
        if not kids:
            return part
        group = Group(node, rigid, kids)
        if part is not None:
            group.children.insert(0, part)
        return group

    top = [k for k in (build(c) for c in children.get(graph.base_frame, [])) if k is not None]
    if not top:
        raise AssemblyError(f"{p.name} has no meshes")
    if len(top) == 1 and isinstance(top[0], Group):
        return top[0]  # one top node holding everything: the product itself
    return Group(p.stem, np.eye(4), top)


def _read_obj(p: Path) -> Group:
    """OBJ objects (``o``) and groups (``g``) as parts; faces triangulated as fans."""
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise AssemblyError(f"cannot read {p.name}: {exc.strerror or exc}") from None
    verts, parts, order = [], {}, []
    current = p.stem
    for n, line in enumerate(text.splitlines(), 1):
        tok = line.split()
        if not tok:
            continue
        try:
            if tok[0] == "v":
                verts.append([float(x) for x in tok[1:4]])
            elif tok[0] in ("o", "g"):
                current = " ".join(tok[1:]) or p.stem
            elif tok[0] == "f":
                idx = []
                for t in tok[1:]:
                    k = int(t.split("/")[0])
                    idx.append(k - 1 if k > 0 else len(verts) + k)
                if current not in parts:
                    parts[current] = []
                    order.append(current)
                parts[current] += [[idx[0], idx[j], idx[j + 1]] for j in range(1, len(idx) - 1)]
        except (ValueError, IndexError):
            raise AssemblyError(f"{p.name}:{n}: cannot read this line: {line.strip()[:60]}") from None
    V = np.asarray(verts, dtype=float).reshape(-1, 3)
    out = []
    for name in order:
        F = np.asarray(parts[name], dtype=np.int64).reshape(-1, 3)
        if len(F) == 0:
            continue
        if F.min() < 0 or F.max() >= len(V):
            raise AssemblyError(f"{p.name}: object '{name}' has faces that index missing vertices")
        used, inverse = np.unique(F, return_inverse=True)
        out.append(_centred_part(name, V[used], inverse.reshape(-1, 3)))
    if not out:
        raise AssemblyError(f"{p.name} has no faces")
    return Group(p.stem, np.eye(4), out)


def _load_mesh_file(f: Path):
    from .meshes import read_mesh

    try:
        return read_mesh(f)
    except MeshError as exc:
        raise AssemblyError(str(exc)) from None


def _read_folder(p: Path) -> Group:
    files = sorted(f for f in p.iterdir() if f.is_file() and f.suffix.lower() in PART_SUFFIXES)
    if not files:
        raise AssemblyError(f"{p} holds no STL, PLY, OFF or OBJ file")
    parts = []
    for f in files:
        V, F = _load_mesh_file(f)
        parts.append(_centred_part(f.stem, V, F))
    return Group(p.name, np.eye(4), parts)


def _read_single(p: Path) -> Group:
    V, F = _load_mesh_file(p)
    bodies = connected_bodies(V, F)
    parts = []
    for k, faces in enumerate(bodies):
        used, inverse = np.unique(F[faces], return_inverse=True)
        name = p.stem if len(bodies) == 1 else f"{p.stem}_{k + 1}"
        parts.append(_centred_part(name, V[used], inverse.reshape(-1, 3)))
    return Group(p.stem, np.eye(4), parts)


def _read_step(p: Path) -> Group:
    try:
        from OCP.BRepMesh import BRepMesh_IncrementalMesh
        from OCP.BRep import BRep_Tool
        from OCP.IFSelect import IFSelect_RetDone
        from OCP.STEPControl import STEPControl_Reader
        from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
        from OCP.TopExp import TopExp_Explorer
        from OCP.TopLoc import TopLoc_Location
        from OCP.TopoDS import TopoDS
    except ImportError:
        raise AssemblyError(CAD_HINT) from None
    reader = STEPControl_Reader()
    if reader.ReadFile(str(p)) != IFSelect_RetDone:
        raise AssemblyError(f"cannot read {p.name}: not a STEP file OpenCascade can read")
    reader.TransferRoots()
    shape = reader.OneShape()
    parts = []
    solids = TopExp_Explorer(shape, TopAbs_SOLID)
    k = 0
    while solids.More():
        solid = solids.Current()
        k += 1
        BRepMesh_IncrementalMesh(solid, 0.1, False, 0.5, True)
        verts, faces = [], []
        fx = TopExp_Explorer(solid, TopAbs_FACE)
        while fx.More():
            loc = TopLoc_Location()
            tri = BRep_Tool.Triangulation_s(TopoDS.Face(fx.Current()), loc)
            if tri is not None:
                trsf = loc.Transformation()
                base = len(verts)
                for i in range(1, tri.NbNodes() + 1):
                    pt = tri.Node(i).Transformed(trsf)
                    verts.append((pt.X() / 1000.0, pt.Y() / 1000.0, pt.Z() / 1000.0))  # STEP in mm
                for i in range(1, tri.NbTriangles() + 1):
                    a, b, c = tri.Triangle(i).Get()
                    faces.append((base + a - 1, base + b - 1, base + c - 1))
            fx.Next()
        if faces:
            parts.append(_centred_part(f"{p.stem}_{k}", verts, faces))
        solids.Next()
    if not parts:
        raise AssemblyError(f"{p.name} has no solids")
    return Group(p.stem, np.eye(4), parts)


def _one_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


# --------------------------------------------------------------------------------------------
# Building the product
# --------------------------------------------------------------------------------------------
ID_BAD = re.compile(r"[^A-Za-z0-9_.-]+")


def make_id(name: str, taken: set) -> str:
    """A valid id (SPEC §1) from a name, unique against ``taken`` (which it joins)."""
    base = ID_BAD.sub("_", name.strip()).strip("_") or "part"
    if not re.match(r"[A-Za-z_]", base):
        base = "_" + base
    out, n = base, 2
    while out in taken:
        out = f"{base}_{n}"
        n += 1
    taken.add(out)
    return out


def looks_like_fastener(name: str, words=FASTENER_WORDS) -> bool:
    low = name.lower()
    return any(w and w.lower() in low for w in words)


def default_features(V) -> list:
    """Four points on the +z face of the part's bounding box, inset from its corners."""
    lo, hi = V.min(axis=0), V.max(axis=0)
    dx, dy = (hi[0] - lo[0]) * FEATURE_INSET, (hi[1] - lo[1]) * FEATURE_INSET
    z = float(hi[2])
    pts = [(lo[0] + dx, lo[1] + dy), (hi[0] - dx, lo[1] + dy), (hi[0] - dx, hi[1] - dy), (lo[0] + dx, hi[1] - dy)]
    return [[round(float(x), 6), round(float(y), 6), round(z, 6)] for x, y in pts]


def _pose(m) -> Pose:
    R = m[:3, :3]
    pitch = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    if abs(R[2, 0]) < 1 - 1e-9:
        roll = float(np.arctan2(R[2, 1], R[2, 2]))
        yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    else:  # gimbal lock: put it all in yaw
        roll = 0.0
        yaw = float(np.arctan2(-R[0, 1], R[1, 1]))
    r6 = lambda v: round(float(v), 9) + 0.0  # noqa: E731
    return Pose(tuple(r6(v) for v in m[:3, 3]), (r6(roll), r6(pitch), r6(yaw)))


def build_product(root: Group, out_dir, fastener_words=FASTENER_WORDS, mesh_dir="meshes") -> Product:
    """The product of a part tree, writing each part's mesh to ``out_dir/mesh_dir/ID.stl``."""
    import trimesh

    out_dir = Path(out_dir)
    (out_dir / mesh_dir).mkdir(parents=True, exist_ok=True)
    product = Product(name=root.name or "Imported assembly")
    taken = set()

    def visit(node) -> Optional[str]:
        if isinstance(node, Part):
            item_id = make_id(node.name, taken)
            rel = f"{mesh_dir}/{item_id}.stl"
            try:
                trimesh.Trimesh(node.V, node.F, process=False).export(str(out_dir / rel))
            except OSError as exc:
                raise AssemblyError(f"cannot write {out_dir / rel}: {exc.strerror or exc}") from None
            shape = Shape("mesh", mesh=rel)
            pose = _pose(node.matrix)
            features = default_features(node.V)
            if looks_like_fastener(node.name, fastener_words):
                product.fasteners.append(Fastener(item_id, node.name, pose=pose, features=features, shape=shape))
            else:
                extract = None
                if node.extract:
                    extract = {str(k): tuple(float(x) for x in v) for k, v in node.extract.items()
                               if isinstance(v, (list, tuple)) and len(v) == 3}
                    if dict(extract) == {k: tuple(v) for k, v in DEFAULT_EXTRACT.items()} or not extract:
                        extract = None
                product.components.append(Component(item_id, node.name, pose=pose, features=features,
                                                    shape=shape, extract=extract))
            return item_id
        members = [m for m in (visit(c) for c in node.children) if m is not None]
        if not members:
            return None
        item_id = make_id(node.name, taken)
        product.subassemblies.append(Subassembly(item_id, node.name, members, pose=_pose(node.matrix)))
        return item_id

    for child in root.children:
        visit(child)
    if not product.components:
        raise AssemblyError("the assembly has no part that is not a fastener")
    return product


def import_assembly(path, out_path, fastener_words=FASTENER_WORDS, up=None, costs=None,
                    tolerance=None) -> tuple:
    """Read an assembly, write its meshes beside ``out_path`` and return (product with the
    inferred unions and fastens, Inference). ``costs``: optional {tool id: cost} given to
    every inferred union and every fastener (else they have none: SPEC §6). Does not write
    the product file itself. Raises AssemblyError."""
    root = read_assembly(path, up)
    out_path = Path(out_path)
    product = build_product(root, out_path.parent, fastener_words)
    if tolerance is not None:
        product.geometry.tolerance = float(tolerance)
    product.source = str(out_path)
    try:
        result = inference.infer(product, base_dir=str(out_path.parent))
    except (MeshError, ValueError) as exc:
        raise AssemblyError(f"cannot infer the unions: {_one_line(exc)}") from None
    product = inference.apply(product, result)
    product.source = str(out_path)
    hierarchy_fix(product)
    if costs:
        product.tools = [Tool(t) for t in costs]
        for u in product.unions:
            u.costs = dict(costs)
        for f in product.fasteners:
            f.costs = dict(costs)
    return product, result


def hierarchy_fix(product) -> None:
    """SPEC §1 asks a fastener in subassembly m to fasten components inside m only: a
    fastener whose inferred components reach outside its subassembly moves up to the
    nearest subassembly (or the root) that holds them all; emptied subassemblies go."""
    from ..product.hierarchy import build_hierarchy

    for f in product.fasteners:
        h = build_hierarchy(product)
        parent = h.parent.get(f.id)
        while parent is not None and not all(c in h.inside(parent) for c in f.fastens):
            product.subassembly(parent).members.remove(f.id)
            parent = h.parent.get(parent)
            if parent is not None:
                product.subassembly(parent).members.append(f.id)
    while True:
        empty = {s.id for s in product.subassemblies if not s.members}
        if not empty:
            return
        product.subassemblies = [s for s in product.subassemblies if s.id not in empty]
        for s in product.subassemblies:
            s.members = [m for m in s.members if m not in empty]
