"""disasm import: scenes, OBJ objects, folders of parts, bad input (SPEC §6, issue 13)."""

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from disasm_gui.cli import main
from disasm_gui.core.geometry import inference
from disasm_gui.core.geometry.importing import AssemblyError, import_assembly, read_assembly
from disasm_gui.core.loading import check_file, load_product

ROOT = Path(__file__).resolve().parents[1]
GLB = ROOT / "products" / "assemblies" / "gear_pump.glb"


def keys(product):
    return {inference.union_key(u) for u in product.unions}


def test_the_bundled_assembly_imports_as_the_bundled_pump(tmp_path):
    product, result = import_assembly(GLB, tmp_path / "pump.yaml")
    pump = load_product(ROOT / "products" / "gear_pump.yaml")
    assert [c.id for c in product.components] == ["drive_gear", "drive_shaft", "key"] + [
        c for c in pump.component_ids() if c not in ("drive_gear", "drive_shaft", "key")]
    assert product.fastener_ids() == pump.fastener_ids()
    assert set(product.subassembly("drive_asm").members) == {"drive_shaft", "drive_gear", "key"}
    for c in pump.components:  # node transforms are the poses (glTF's +Y up turned back to +Z)
        got = product.component(c.id)
        assert np.allclose(got.pose.matrix(), c.pose.matrix(), atol=1e-6), c.id
        assert got.extract_directions().keys() == c.extract_directions().keys()
    assert keys(product) == keys(pump)
    for f in pump.fasteners:
        assert set(product.fastener(f.id).fastens) == set(f.fastens)
    assert all(not u.costs for u in product.unions) and result.overlaps == []


def test_import_then_plan_end_to_end(tmp_path):
    out = tmp_path / "pump.yaml"
    assert main(["import", str(GLB), "--out", str(out), "--cost", "gripper=1", "--cost", "screwdriver=1.5"]) == 0
    assert check_file(out) == []
    assert (tmp_path / "meshes" / "body.stl").is_file()
    product = load_product(out)
    assert product.component("body").shape.mesh == "meshes/body.stl"
    assert product.tool_ids() == ["gripper", "screwdriver"]
    run = subprocess.run([sys.executable, "-m", "disasm_gui.cli", "plan", str(out), "--target", "drive_gear",
                          "--no-servo", "--json", "-"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    plan = json.loads(run.stdout)
    assert plan["optimal"] and plan["removal_order"][-1] == "drive_gear"


def test_import_refuses_to_replace_a_file(tmp_path, capsys):
    out = tmp_path / "p.yaml"
    out.write_text("mine")
    assert main(["import", str(GLB), "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err and out.read_text() == "mine"
    assert main(["import", str(GLB), "--out", str(out), "--force"]) == 0


def test_without_costs_the_unions_wait_for_the_user(tmp_path, capsys):
    out = tmp_path / "p.yaml"
    assert main(["import", str(GLB), "--out", str(out)]) == 0
    assert "give tools and costs" in capsys.readouterr().out
    p = load_product(out)  # valid as it is: unions without costs are allowed (SPEC §6)
    assert p.tools == [] and len(inference.uncosted_unions(p)) == len(p.unions) == 18


def boxes_scene(names_and_centres):
    s = trimesh.Scene()
    for name, c in names_and_centres:
        s.add_geometry(trimesh.creation.box((0.1, 0.1, 0.1)), node_name=name, geom_name=name,
                       transform=trimesh.transformations.translation_matrix(c))
    return s


def patch_glb(glb: bytes, edit) -> bytes:
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20:20 + n])
    edit(doc)
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = glb[20 + n:]
    return struct.pack("<4sII", b"glTF", 2, 20 + len(text) + len(rest)) + struct.pack("<I4s", len(text), b"JSON") + text + rest


def test_names_become_valid_unique_ids_and_fastener_words_decide(tmp_path):
    s = boxes_scene([("Side Cover", (0, 0, 0)), ("M3 Screw", (0, 0, 0.1)), ("2nd part", (0.3, 0, 0))])
    glb = trimesh.exchange.gltf.export_glb(s)

    def rename(doc):
        doc["nodes"][2]["name"] = "Side Cover"  # a duplicate name

    path = tmp_path / "a.glb"
    path.write_bytes(patch_glb(glb, rename))
    product, _ = import_assembly(path, tmp_path / "a.yaml", up="z")
    assert product.component_ids()[0] == "Side_Cover" and len(set(product.component_ids())) == 2
    assert product.fastener_ids() == ["M3_Screw"]
    assert product.fastener("M3_Screw").fastens == ["Side_Cover"]  # touching
    p2, _ = import_assembly(path, tmp_path / "b.yaml", fastener_words=("cover",), up="z")
    assert p2.fastener_ids() == ["Side_Cover", "Side_Cover_1"] and "M3_Screw" in p2.component_ids()


def test_a_gltf_with_a_cycle_or_a_shared_child_is_refused(tmp_path):
    glb = trimesh.exchange.gltf.export_glb(boxes_scene([("a", (0, 0, 0)), ("b", (1, 0, 0))]))

    def cycle(doc):
        ia = next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == "a")
        ib = next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == "b")
        doc["nodes"][ia]["children"] = [ib]
        doc["nodes"][ib]["children"] = [ia]

    (tmp_path / "c.glb").write_bytes(patch_glb(glb, cycle))
    with pytest.raises(AssemblyError, match="cycle"):
        read_assembly(tmp_path / "c.glb")

    def shared(doc):
        ib = next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == "b")
        doc["nodes"].append({"name": "g1", "children": [ib]})
        doc["nodes"].append({"name": "g2", "children": [ib]})

    (tmp_path / "s.glb").write_bytes(patch_glb(glb, shared))
    with pytest.raises(AssemblyError, match="child of both"):
        read_assembly(tmp_path / "s.glb")


def test_node_scale_is_baked_into_the_mesh_and_rotation_kept(tmp_path):
    s = trimesh.Scene()
    m = np.eye(4)
    m[:3, :3] = trimesh.transformations.rotation_matrix(0.5, (0, 0, 1))[:3, :3] * 0.001  # mm part, turned
    m[:3, 3] = (0.2, 0.1, 0.05)
    s.add_geometry(trimesh.creation.box((100, 50, 20)), node_name="plate", geom_name="plate", transform=m)
    path = tmp_path / "plate.glb"
    path.write_bytes(trimesh.exchange.gltf.export_glb(s))
    product, _ = import_assembly(path, tmp_path / "plate.yaml", up="z")
    c = product.component("plate")
    assert np.allclose(c.pose.xyz, (0.2, 0.1, 0.05)) and np.allclose(c.pose.rpy, (0, 0, 0.5))
    V, _ = trimesh.load(str(tmp_path / "meshes" / "plate.stl")).vertices, None
    assert np.allclose(np.ptp(V, axis=0), (0.1, 0.05, 0.02))
    # default features: on the +z face, inset from its corners
    assert np.allclose(c.features, [[-0.03, -0.015, 0.01], [0.03, -0.015, 0.01], [0.03, 0.015, 0.01], [-0.03, 0.015, 0.01]])


def test_obj_objects_become_parts(tmp_path):
    a = trimesh.creation.box((0.1, 0.1, 0.02))
    b = trimesh.creation.box((0.05, 0.05, 0.05))
    b.apply_translation((0, 0, 0.035))
    lines, base = [], 1
    for name, m in (("base plate", a), ("lid", b)):
        lines.append(f"o {name}")
        lines += [f"v {x} {y} {z}" for x, y, z in m.vertices]
        lines += [f"f {i + base} {j + base} {k + base}" for i, j, k in m.faces]
        base += len(m.vertices)
    (tmp_path / "two.obj").write_text("\n".join(lines) + "\n")
    product, result = import_assembly(tmp_path / "two.obj", tmp_path / "two.yaml")
    assert product.component_ids() == ["base_plate", "lid"]
    assert np.allclose(product.component("lid").pose.xyz, (0, 0, 0.035))
    assert [(x, y) for x, y, _ in result.contacts] == [("base_plate", "lid")]
    assert [(c.closer, c.closed) for c in result.closures] == [("lid", "base_plate")]


def test_a_folder_of_stl_and_ply_parts(tmp_path):
    parts = tmp_path / "parts"
    parts.mkdir()
    floor = trimesh.creation.box((0.2, 0.2, 0.01))
    floor.export(str(parts / "Floor.stl"))
    pin = trimesh.creation.cylinder(radius=0.003, height=0.03)
    pin.apply_translation((0, 0, 0.015))
    pin.export(str(parts / "dowel pin.ply"))
    (parts / "notes.txt").write_text("ignored")
    product, result = import_assembly(parts, tmp_path / "p.yaml")
    assert product.component_ids() == ["Floor"] and product.fastener_ids() == ["dowel_pin"]
    assert result.fastens == {"dowel_pin": ["Floor"]}


def test_a_single_stl_splits_into_its_bodies(tmp_path):
    a = trimesh.creation.box((0.1, 0.1, 0.1))
    b = trimesh.creation.box((0.1, 0.1, 0.1))
    b.apply_translation((0.1005, 0, 0))  # 0.5 mm apart: a contact, and no shared vertex
    trimesh.util.concatenate([a, b]).export(str(tmp_path / "pair.stl"))
    product, result = import_assembly(tmp_path / "pair.stl", tmp_path / "p.yaml")
    assert product.component_ids() == ["pair_1", "pair_2"]
    assert np.allclose(product.component("pair_2").pose.xyz, (0.1005, 0, 0))
    assert [(x, y) for x, y, _ in result.contacts] == [("pair_1", "pair_2")]


@pytest.mark.parametrize("name, data, words", [
    ("broken.glb", b"glTF\x02\x00\x00\x00garbage", "cannot read"),
    ("empty.obj", b"# nothing\n", "no faces"),
    ("bad.obj", b"v 0 0 0\nf 1 x 3\n", "bad.obj:2"),
    ("thing.xyz", b"1 2 3", "unknown format"),
])
def test_bad_assemblies_are_one_line_errors(tmp_path, name, data, words, capsys):
    (tmp_path / name).write_bytes(data)
    with pytest.raises(AssemblyError, match=words) as e:
        read_assembly(tmp_path / name)
    assert "\n" not in str(e.value)
    assert main(["import", str(tmp_path / name), "--out", str(tmp_path / "o.yaml")]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


def test_step_without_the_extra_says_how_to_get_it(tmp_path):
    (tmp_path / "part.step").write_text("ISO-10303-21;\nEND-ISO-10303-21;\n")
    try:
        import OCP  # noqa: F401
    except ImportError:
        with pytest.raises(AssemblyError, match=r"disasm-gui\[cad\]"):
            read_assembly(tmp_path / "part.step")
    else:  # with the extra: an empty STEP has no solids
        with pytest.raises(AssemblyError):
            read_assembly(tmp_path / "part.step")


def test_a_zero_volume_part_is_a_located_problem_after_import(tmp_path):
    s = boxes_scene([("block", (0, 0, 0))])
    flat = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]], process=False)
    s.add_geometry(flat, node_name="sticker", geom_name="sticker")
    (tmp_path / "f.glb").write_bytes(trimesh.exchange.gltf.export_glb(s))
    with pytest.raises(AssemblyError, match="no volume"):
        import_assembly(tmp_path / "f.glb", tmp_path / "f.yaml", up="z")


def test_step_solids_become_parts_with_the_extra(tmp_path):
    pytest.importorskip("OCP", reason="STEP import needs the optional extra 'cad'")
    from OCP.BRep import BRep_Builder
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Pnt
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer
    from OCP.TopoDS import TopoDS_Compound

    builder, compound = BRep_Builder(), TopoDS_Compound()
    builder.MakeCompound(compound)
    builder.Add(compound, BRepPrimAPI_MakeBox(gp_Pnt(0, 0, 0), 100, 100, 10).Shape())  # mm
    builder.Add(compound, BRepPrimAPI_MakeBox(gp_Pnt(20, 20, 10), 30, 30, 30).Shape())
    writer = STEPControl_Writer()
    writer.Transfer(compound, STEPControl_AsIs)
    writer.Write(str(tmp_path / "two.step"))
    product, result = import_assembly(tmp_path / "two.step", tmp_path / "two.yaml")
    assert product.component_ids() == ["two_1", "two_2"]
    assert np.allclose(product.component("two_2").pose.xyz, (0.035, 0.035, 0.025))
    assert [(a, b) for a, b, _ in result.contacts] == [("two_1", "two_2")]
    assert [(c.closer, c.closed) for c in result.closures] == [("two_2", "two_1")]
