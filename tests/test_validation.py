"""Every validation rule of SPEC §1, each with the path it must name."""

import copy

import pytest
import yaml

from disasm_gui.core.loading import read_product

BASE = {
    "format": "disasm-product/1",
    "name": "Box",
    "tools": [{"id": "sd", "change_cost": 1.0}, {"id": "gr"}],
    "components": [{"id": "a"}, {"id": "b"}, {"id": "c"}, {"id": "d"}],
    "fasteners": [{"id": "f1", "fastens": ["a", "b"], "costs": {"sd": 1.0}},
                  {"id": "f2", "fastens": ["c", "d"], "costs": {"sd": 1.0}}],
    "subassemblies": [{"id": "m1", "members": ["c", "d", "f2", "m2"]}, {"id": "m2", "members": ["b"]}],
    "unions": [{"between": ["a", "b"], "kind": "contact", "costs": {"gr": 1.0}},
               {"between": ["a", "c"], "kind": "closure", "costs": {"gr": 1.0}}],
}


def problems_of(doc):
    _, problems = read_product(yaml.safe_dump(doc, sort_keys=False), "t.yaml")
    return problems


def test_base_document_is_valid():
    # f1 fastens a (root) and b (in m2): its parent is the root, which holds everything
    assert problems_of(BASE) == []


def edited(fn):
    doc = copy.deepcopy(BASE)
    fn(doc)
    return doc


CASES = [
    ("unknown top key", lambda d: d.update(colour="red"), "colour", "unknown key"),
    ("unknown tool key", lambda d: d["tools"][0].update(speed=3), "tools[0].speed", "unknown key"),
    ("unknown union key", lambda d: d["unions"][0].update(force=1), "unions[0].force", "unknown key"),
    ("unknown servo key", lambda d: d.update(servo={"gian": 1}), "servo.gian", "unknown key"),
    ("wrong format", lambda d: d.update(format="disasm-product/2"), "format", "format must be"),
    ("missing components", lambda d: d.pop("components"), "components", "missing"),
    ("missing tools", lambda d: d.pop("tools"), "tools", "missing"),
    ("bad id", lambda d: d["components"][0].update(id="9lives"), "components[0].id", "not valid"),
    ("id with space", lambda d: d["components"][0].update(id="a b"), "components[0].id", "not valid"),
    ("missing id", lambda d: d["components"][3].pop("id"), "components[3].id", "missing"),
    ("duplicate id across kinds", lambda d: d["fasteners"][1].update(id="sd"), "fasteners[1].id", "already used by tools[0]"),
    ("duplicate component id", lambda d: d["components"][3].update(id="a"), "components[3].id", "already used"),
    ("unknown fastened", lambda d: d["fasteners"][0]["fastens"].append("zz"), "fasteners[0].fastens[2]", "unknown component 'zz'"),
    ("fastens a fastener", lambda d: d["fasteners"][0]["fastens"].append("f2"), "fasteners[0].fastens[2]", "is a fastener, not a component"),
    ("unknown member", lambda d: d["subassemblies"][1]["members"].append("zz"), "subassemblies[1].members[1]", "unknown item 'zz'"),
    ("tool as member", lambda d: d["subassemblies"][1]["members"].append("gr"), "subassemblies[1].members[1]", "is a tool"),
    ("item in two subassemblies", lambda d: d["subassemblies"][1]["members"].append("c"), "subassemblies[1].members[1]", "already a member of subassembly 'm1'"),
    ("cycle in hierarchy", lambda d: d["subassemblies"][1]["members"].append("m1"), "subassemblies", "cycle"),
    ("self member", lambda d: d["subassemblies"][1]["members"].append("m2"), "subassemblies[1].members[1]", "lists itself"),
    ("empty subassembly", lambda d: d["subassemblies"].append({"id": "m3", "members": []}), "subassemblies[2].members", "empty"),
    ("union on one component", lambda d: d["unions"].append({"between": ["a", "a"], "costs": {"gr": 1}}), "unions[2].between[1]", "one component"),
    ("union with three ends", lambda d: d["unions"].append({"between": ["a", "b", "c"]}), "unions[2].between", "exactly two"),
    ("union to unknown", lambda d: d["unions"][0]["between"].__setitem__(1, "q"), "unions[0].between[1]", "unknown component 'q'"),
    ("union to a fastener", lambda d: d["unions"][0]["between"].__setitem__(1, "f1"), "unions[0].between[1]", "not a component"),
    ("repeated contact reversed", lambda d: d["unions"].append({"between": ["b", "a"], "kind": "contact"}), "unions[2]", "repeats unions[0]"),
    ("repeated closure", lambda d: d["unions"].append({"between": ["a", "c"], "kind": "closure"}), "unions[2]", "repeats unions[1]"),
    ("bad kind", lambda d: d["unions"][0].update(kind="glue"), "unions[0].kind", "contact' or 'closure"),
    ("route on contact", lambda d: d["unions"][0].update(route="x"), "unions[0].route", "only for closures"),
    ("fastener in m fastens outside m", lambda d: d["fasteners"][1]["fastens"].append("a"), "fasteners[1].fastens[2]", "not inside 'm1'"),
    ("zero cost", lambda d: d["unions"][0]["costs"].update(gr=0), "unions[0].costs.gr", "> 0"),
    ("negative cost", lambda d: d["fasteners"][0]["costs"].update(sd=-1), "fasteners[0].costs.sd", "> 0"),
    ("infinite cost", lambda d: d["fasteners"][0]["costs"].update(sd=float("inf")), "fasteners[0].costs.sd", "finite"),
    ("nan cost", lambda d: d["fasteners"][0]["costs"].update(sd=float("nan")), "fasteners[0].costs.sd", "finite"),
    ("text cost", lambda d: d["fasteners"][0]["costs"].update(sd="cheap"), "fasteners[0].costs.sd", "must be a number"),
    ("bool cost", lambda d: d["fasteners"][0]["costs"].update(sd=True), "fasteners[0].costs.sd", "must be a number"),
    ("unknown tool in costs", lambda d: d["unions"][0]["costs"].update(laser=1), "unions[0].costs.laser", "unknown tool 'laser'"),
    ("negative change cost", lambda d: d["tools"][0].update(change_cost=-1), "tools[0].change_cost", ">= 0"),
    ("nan pose", lambda d: d["components"][0].update(pose={"xyz": [0, float("nan"), 0]}), "components[0].pose.xyz[1]", "finite"),
    ("short pose", lambda d: d["components"][0].update(pose={"xyz": [0, 0]}), "components[0].pose.xyz", "3 numbers"),
    ("bad feature", lambda d: d["components"][0].update(features=[[0, 0]]), "components[0].features[0]", "3 numbers"),
    ("unknown initial tool", lambda d: d.update(planner={"initial_tool": "laser"}), "planner.initial_tool", "unknown tool"),
    ("unknown robot", lambda d: d.update(robot={"urdf": "r2d2"}), "robot.urdf", "no bundled robot"),
    ("bad interaction", lambda d: d.update(servo={"interaction": "psychic"}), "servo.interaction", "one of"),
    ("zero dt", lambda d: d.update(servo={"dt": 0}), "servo.dt", "> 0"),
    ("bool gain", lambda d: d.update(servo={"gain": True}), "servo.gain", "must be a number"),
    ("negative focal", lambda d: d.update(camera={"fx": -5}), "camera.fx", "> 0"),
    ("fractional width", lambda d: d.update(camera={"width": 10.5}), "camera.width", "whole number"),
    ("missing calibration", lambda d: d.update(camera={"calibration": "nope.yaml"}), "camera.calibration", "does not exist"),
    ("free camera without start", lambda d: d.update(robot={"type": "free_camera"}), "robot.start", "start pose"),
    ("tools not a list", lambda d: d.update(tools={"id": "x"}), "tools", "must be a list"),
    ("component not a mapping", lambda d: d["components"].append("e"), "components[4]", "must be a mapping"),
]


@pytest.mark.parametrize("name, edit, path, text", CASES, ids=[c[0] for c in CASES])
def test_rule(name, edit, path, text):
    problems = problems_of(edited(edit))
    hits = [p for p in problems if p.path.startswith(path) and text in p.message]
    assert hits, f"expected '{text}' at {path}, got {[str(p) for p in problems]}"
    assert all(p.file == "t.yaml" and p.line is not None for p in problems)


def test_closure_cycle_without_routes_is_rejected_with_routes_accepted():
    def cycle(d):
        d["unions"] = [
            {"between": ["a", "b"], "kind": "closure"},
            {"between": ["b", "c"], "kind": "closure"},
            {"between": ["c", "a"], "kind": "closure"},
        ]
    problems = problems_of(edited(cycle))
    assert len(problems) == 1 and "cycle" in problems[0].message
    assert all(x in problems[0].message for x in ("a", "b", "c"))

    def routed(d):
        cycle(d)
        d["unions"][2]["route"] = "back"
    assert problems_of(edited(routed)) == []


def test_all_problems_are_reported_at_once():
    def many(d):
        d["components"][0]["id"] = "1bad"
        d["unions"][0]["costs"]["gr"] = -1
        d["tools"][1]["change_cost"] = -2
    paths = {p.path for p in problems_of(edited(many))}
    assert {"components[0].id", "unions[0].costs.gr", "tools[1].change_cost"} <= paths


def test_indices_stay_those_of_the_file_after_an_unreadable_entry():
    def skip(d):
        d["unions"].insert(0, "garbage")
        d["unions"][2]["between"][1] = "zz"
    paths = [p.path for p in problems_of(edited(skip))]
    assert "unions[0]" in paths and "unions[2].between[1]" in paths


def test_calibration_file_is_read(tmp_path):
    from disasm_gui.core.product.calibration import write_calibration
    from disasm_gui.core.product.model import Camera

    write_calibration(tmp_path / "cam.yaml", Camera(fx=600, fy=610, cx=300, cy=200, width=600, height=400))
    doc = edited(lambda d: d.update(camera={"calibration": "cam.yaml"}))
    text = yaml.safe_dump(doc)
    product, problems = read_product(text, str(tmp_path / "p.yaml"), str(tmp_path))
    assert problems == []
    cam = product.camera
    assert (cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height) == (600, 610, 300, 200, 600, 400)


def test_robot_problems_only_loading_the_arm_shows():
    bad_tip = problems_of(edited(lambda d: d.update(robot={"urdf": "ur5", "tip_frame": "flange9"})))
    assert [p.path for p in bad_tip] == ["robot.tip_frame"] and "'flange9' is not a frame" in bad_tip[0].message
    short_home = problems_of(edited(lambda d: d.update(robot={"home": [0.0, 1.0]})))
    assert [p.path for p in short_home] == ["robot.home"] and "2 values for a robot with 6 joints" in short_home[0].message
    seven = problems_of(edited(lambda d: d.update(robot={"urdf": "panda", "home": [0, -0.785, 0, -2.356, 0, 1.571, 0.785]})))
    assert seven == []
