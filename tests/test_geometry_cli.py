"""Shapes in product files: located problems (SPEC §6), the schema, and ``disasm infer``."""

import json
from pathlib import Path

import jsonschema
import pytest
import trimesh
import yaml

from disasm_gui.cli import main
from disasm_gui.core.loading import check_file, load_product

ROOT = Path(__file__).resolve().parents[1]
PRODUCT_SCHEMA = json.loads((ROOT / "resources" / "schemas" / "product.schema.json").read_text())
INFERENCE_SCHEMA = json.loads((ROOT / "resources" / "schemas" / "inference.schema.json").read_text())

HEAD = "format: disasm-product/1\nname: t\ntools: [{id: g}]\n"

STACK = HEAD + """components:
  - {id: a, pose: {xyz: [0, 0, 0.01]}, shape: {box: [0.1, 0.1, 0.02]}, extract: {down: [0, 0, -1]}}
  - {id: b, pose: {xyz: [0, 0, 0.03]}, shape: {mesh: meshes/b.stl, scale: 0.001}}
  - {id: c, pose: {xyz: [0.02, 0.02, 0.05]}, shape: {box: [0.05, 0.05, 0.02]}}
fasteners:
  - {id: s, fastens: [a], costs: {g: 1.0}, pose: {xyz: [0.04, 0.04, 0.02]}, shape: {cylinder: {radius: 0.002, length: 0.03}}}
unions:
  - {between: [b, a], kind: contact, costs: {g: 2.0}}
"""


def write_stack(tmp_path):
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=(100, 100, 20)).export(str(tmp_path / "meshes" / "b.stl"))
    path = tmp_path / "stack.yaml"
    path.write_text(STACK)
    return path


def problems_of(tmp_path, text, name="p.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return [(p.path, p.line, p.message) for p in check_file(path)]


def test_shape_problems_are_located(tmp_path):
    text = HEAD + """components:
  - {id: a, shape: {box: [0.1, 0.1, 0.1]}}
  - {id: b, pose: {xyz: [0, 0, 0]}, shape: {box: [0.1, 0, 0.1]}}
  - {id: c, pose: {xyz: [0, 0, 0]}, shape: {cylinder: {radius: 0.01, length: -1}}}
  - {id: d, pose: {xyz: [0, 0, 0]}, shape: {sphere: 0}}
  - {id: e, pose: {xyz: [0, 0, 0]}, shape: {mesh: missing.stl}}
  - {id: f, pose: {xyz: [0, 0, 0]}, shape: {box: [0.1, 0.1, 0.1]}, extract: {up: [0, 0, 1], bad: [0, 0, 0]}}
  - {id: g2, pose: {xyz: [0, 0, 0]}, shape: {mesh: m.stl, scale: 0}}
"""
    (tmp_path / "m.stl").write_bytes(b"")
    got = problems_of(tmp_path, text)
    paths = {p for p, _, _ in got}
    assert {"components[0].shape", "components[1].shape.box", "components[2].shape.cylinder.length",
            "components[3].shape.sphere", "components[4].shape.mesh", "components[5].extract.bad",
            "components[6].shape.scale"} <= paths
    lines = {p: line for p, line, _ in got}
    assert lines["components[0].shape"] == 5 and lines["components[5].extract.bad"] == 10
    assert any("no pose" in m for _, _, m in got)
    assert any("zero vector" in m for _, _, m in got)
    assert any("not found: missing.stl" in m for _, _, m in got)


def test_unreadable_empty_and_flat_meshes_are_located_problems(tmp_path):
    (tmp_path / "corrupt.stl").write_bytes(b"solid x\n this is not an stl \x00\xff\n")
    (tmp_path / "empty.obj").write_text("# no faces\nv 0 0 0\n")
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False)
    flat.export(str(tmp_path / "flat.stl"))
    for name in ("corrupt.stl", "empty.obj", "flat.stl"):
        text = HEAD + f"components:\n  - {{id: a, pose: {{xyz: [0, 0, 0]}}, shape: {{mesh: {name}}}}}\n"
        got = problems_of(tmp_path, text, name + ".yaml")
        assert [p for p, _, _ in got] == ["components[0].shape.mesh"], got
        assert got[0][1] == 5
        assert "\n" not in got[0][2]


def test_the_schema_takes_shapes_and_rejects_a_zero_direction(tmp_path):
    doc = yaml.safe_load(STACK)
    jsonschema.validate(doc, PRODUCT_SCHEMA)
    doc["components"][0]["extract"]["down"] = [0, 0, 0]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, PRODUCT_SCHEMA)
    doc = yaml.safe_load(STACK)
    doc["components"][0]["shape"] = {"box": [0.1, 0.1]}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, PRODUCT_SCHEMA)


def test_infer_json_and_write(tmp_path, capsys):
    path = write_stack(tmp_path)
    assert main(["infer", str(path), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    jsonschema.validate(doc, INFERENCE_SCHEMA)
    assert {tuple(sorted(c["pair"])) for c in doc["contacts"]} == {("a", "b"), ("b", "c")}
    assert {(c["closer"], c["closed"]) for c in doc["closures"]} == {("c", "b")}
    assert doc["fastens"] == [{"fastener": "s", "components": ["a", "b"]}]
    assert doc["differences"]["new_fastens"] == [{"fastener": "s", "components": ["b"]}]
    assert {tuple(u["between"]) for u in doc["differences"]["new_unions"]} == {("b", "c"), ("c", "b")}

    out = tmp_path / "elsewhere" / "out.yaml"
    out.parent.mkdir()
    assert main(["infer", str(path), "--write", str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 unions without costs" in text
    merged = load_product(out)  # valid, meshes found from the new folder
    assert merged.component("b").shape.mesh == "../meshes/b.stl"
    assert [(u.between, u.kind, u.costs) for u in merged.unions] == [
        (("b", "a"), "contact", {"g": 2.0}), (("b", "c"), "contact", {}), (("c", "b"), "closure", {})]
    assert merged.fastener("s").fastens == ["a", "b"]
    # inferring again on the result suggests nothing new
    assert main(["infer", str(out), "--json", "-"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["differences"]["new_unions"] == [] and again["differences"]["new_fastens"] == []


def test_infer_tolerance_flag(tmp_path, capsys):
    path = write_stack(tmp_path)
    text = path.read_text().replace("[0.02, 0.02, 0.05]", "[0.02, 0.02, 0.053]")  # c lifted 3 mm
    path.write_text(text)
    main(["infer", str(path), "--json", "-"])
    assert {tuple(sorted(c["pair"])) for c in json.loads(capsys.readouterr().out)["contacts"]} == {("a", "b")}
    main(["infer", str(path), "--tolerance", "0.005", "--json", "-"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["tolerance"] == 0.005
    assert {tuple(sorted(c["pair"])) for c in doc["contacts"]} == {("a", "b"), ("b", "c")}


@pytest.mark.parametrize("flag", ["0", "-1", "nan", "inf", "abc"])
def test_infer_rejects_a_bad_tolerance(tmp_path, flag, capsys):
    path = write_stack(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(["infer", str(path), "--tolerance", flag])
    assert e.value.code == 2
    assert "tolerance" in capsys.readouterr().err


def test_infer_on_an_invalid_product_reports_and_exits_2(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text(HEAD + "components:\n  - {id: a, pose: {xyz: [0, 0, 0]}, shape: {mesh: gone.stl}}\n")
    assert main(["infer", str(path)]) == 2
    assert "gone.stl" in capsys.readouterr().err


def test_text_report_names_overlaps(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text(HEAD + """components:
  - {id: a, pose: {xyz: [0, 0, 0]}, shape: {box: [0.1, 0.1, 0.1]}}
  - {id: b, pose: {xyz: [0.05, 0, 0]}, shape: {box: [0.1, 0.1, 0.1]}}
""")
    assert main(["infer", str(path)]) == 0
    assert "a and b overlap by 0.05 m" in capsys.readouterr().out
