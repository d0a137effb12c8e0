"""Union inference and mesh reading timings (run on demand, not in the default suite):

    .venv/bin/python tests/benchmarks/bench_inference.py

1. ``disasm infer`` work (``inference.infer``) on products/desktop_pc.yaml;
2. on a generated 300-part assembly: racks of boxes on shelves (contacts, closures by the
   shelf above, sideways free directions, screws through shelf and rack);
3. reading a mesh of a million triangles (write, read_mesh, convex hull) and inferring with it.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from disasm_gui.core.geometry import checks, inference, meshes, shapes  # noqa: E402
from disasm_gui.core.loading import load_product  # noqa: E402
from disasm_gui.core.product.model import Component, Fastener, Pose, Product, Shape, Tool  # noqa: E402


def generated(n_parts=300, seed=0) -> Product:
    """Shelves of parts: each shelf a plate, on it a row of boxes of random sizes, some
    with a sideways extraction direction; screws through each shelf into the one below."""
    rng = np.random.default_rng(seed)
    comps, fasts = [], []
    per_shelf = 14
    shelves = n_parts // (per_shelf + 1)
    z = 0.0
    for s in range(shelves):
        comps.append(Component(f"shelf{s}", pose=Pose((0.25, 0.0, z + 0.005)), shape=Shape("box", (0.5, 0.1, 0.01)),
                               extract={"down": (0, 0, -1)} if s == 0 else None))
        x = 0.0
        top = 0.0
        for k in range(per_shelf):
            w, h = rng.uniform(0.01, 0.03), rng.uniform(0.01, 0.04)
            extract = {"up": (0, 0, 1), "side": (0, 1, 0)} if rng.random() < 0.3 else None
            comps.append(Component(f"p{s}_{k}", pose=Pose((x + w / 2, 0.0, z + 0.01 + h / 2)),
                                   shape=Shape("box", (w, 0.05, h)), extract=extract))
            x += w + (0.0 if rng.random() < 0.5 else 0.004)
            top = max(top, h)
        if s:
            fasts.append(Fastener(f"screw{s}", pose=Pose((0.49, 0.04, z)), shape=Shape("cylinder", radius=0.002, length=0.03)))
        z += 0.01 + top
    while len(comps) < n_parts:
        comps.append(Component(f"loose{len(comps)}", pose=Pose((0.7, 0.0, 0.01 * len(comps))), shape=Shape("box", (0.005, 0.005, 0.005))))
    return Product(name="generated", tools=[Tool("g")], components=comps[:n_parts], fasteners=fasts)


def timed(label, f):
    t = time.perf_counter()
    out = f()
    print(f"{label}: {time.perf_counter() - t:.3f} s")
    return out


def main() -> None:
    pc = load_product(ROOT / "products" / "desktop_pc.yaml")
    r = timed(f"infer desktop_pc ({len(pc.components)} components, {len(pc.fasteners)} fasteners)", lambda: inference.infer(pc))
    print(f"  {len(r.contacts)} contacts, {len(r.closures)} closures")
    g = generated()
    r = timed(f"infer generated ({len(g.components)} components, {len(g.fasteners)} fasteners)", lambda: inference.infer(g))
    print(f"  {len(r.contacts)} contacts, {len(r.closures)} closures, {len(r.overlaps)} overlaps")
    import trimesh

    with tempfile.TemporaryDirectory() as d:
        sphere = trimesh.creation.icosphere(subdivisions=8, radius=0.05)  # 1,310,720 triangles
        path = Path(d) / "big.stl"
        timed(f"write a {len(sphere.faces):,}-triangle STL", lambda: sphere.export(str(path)))
        meshes.clear_cache()
        V, F = timed("read_mesh (trimesh, merge vertices)", lambda: meshes.read_mesh(path))
        timed("read_mesh again (cache)", lambda: meshes.read_mesh(path))
        timed("the load-time mesh check (read, bodies, volume)",
              lambda: checks.mesh_problems(Product(components=[Component("ball", pose=Pose(), shape=Shape("mesh", mesh=str(path)))])))
        timed("coal_pieces (connected bodies + convex hull)", lambda: shapes.coal_pieces(Shape("mesh", mesh=str(path))))
        timed("coal_pieces again (hull cache)", lambda: shapes.coal_pieces(Shape("mesh", mesh=str(path))))
        p = Product(tools=[Tool("g")], components=[
            Component("ball", pose=Pose((0, 0, 0.05)), shape=Shape("mesh", mesh=str(path))),
            Component("lid", pose=Pose((0, 0, 0.105)), shape=Shape("box", (0.2, 0.2, 0.01)))])
        r = timed("infer with it (mesh and hull cached)", lambda: inference.infer(p))
        print(f"  closures {[(c.closer, c.closed) for c in r.closures]}")


if __name__ == "__main__":
    main()
