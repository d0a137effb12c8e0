"""The editable model: every command's do / undo / redo on the headless stack."""

import re

import numpy as np
import pytest

from disasm_gui.core.product import commands as cmd
from disasm_gui.core.product.commands import CommandRefused, CommandStack
from disasm_gui.core.document import Document
from disasm_gui.core.product.matrices import compute_matrices
from disasm_gui.core.product.model import Component, Fastener, Pose, Product, Subassembly, Tool, Union
from disasm_gui.core.product.paths import products_dir
from disasm_gui.core.product.productfile import dump_product_text, product_to_dict
from disasm_gui.core.loading import load_product
from disasm_gui.core.product.validation import validate_product


def minimal():
    return load_product(products_dir() / "minimal.yaml")


def nested():
    """A product with nested subassemblies, built in code.

    root: base, top_screw, bay{ tray, s_tray, drive{ disk, s_disk } }
    """
    return Product(
        name="Nested",
        tools=[Tool("screwdriver", change_cost=1.0), Tool("gripper", change_cost=2.0)],
        components=[Component("base"), Component("tray"), Component("disk")],
        fasteners=[
            Fastener("s_tray", fastens=["tray", "disk"], costs={"screwdriver": 1.0}),
            Fastener("s_disk", fastens=["disk"], costs={"screwdriver": 2.0}),
            Fastener("top_screw", fastens=["base", "tray"], costs={"screwdriver": 3.0}),
        ],
        subassemblies=[
            Subassembly("bay", members=["tray", "s_tray", "drive"]),
            Subassembly("drive", members=["disk", "s_disk"]),
        ],
        unions=[
            Union(("base", "tray"), "contact", {"gripper": 1.0}),
            Union(("tray", "disk"), "closure", {"gripper": 0.5, "screwdriver": 0.7}),
        ],
    )


def snap(product):
    return product_to_dict(product)


def run(product, command):
    """Push command; check undo gives back the start exactly and redo the result exactly."""
    stack = CommandStack(product)
    before = snap(product)
    assert validate_product(product) == []
    assert stack.push(command)
    after = snap(product)
    assert after != before
    assert validate_product(product) == []
    stack.undo()
    assert snap(product) == before
    stack.redo()
    assert snap(product) == after
    return stack


def refused(product, command, match):
    stack = CommandStack(product)
    before = snap(product)
    with pytest.raises(CommandRefused, match=match):
        stack.push(command)
    assert snap(product) == before
    assert stack.index == 0 and not stack.can_undo()


# --- add ------------------------------------------------------------------------------------
def test_add_component_into_subassembly():
    p = nested()
    run(p, cmd.AddItem(Component("fan", pose=Pose((0.1, 0.2, 0.3), (0, 0, 0))), parent="drive"))
    assert p.component_ids() == ["base", "tray", "disk", "fan"]
    assert p.subassembly("drive").members == ["disk", "s_disk", "fan"]
    assert p.component("fan").pose.xyz == (0.1, 0.2, 0.3)


def test_add_tool_and_new_item_ids():
    p = nested()
    run(p, cmd.new_item(p, "tool"))
    assert p.tool_ids() == ["screwdriver", "gripper", "tool1"]
    stack = CommandStack(p)
    stack.push(cmd.new_item(p, "component"))
    stack.push(cmd.new_item(p, "component"))
    assert p.component_ids()[-2:] == ["component1", "component2"]


def test_add_refuses_bad_or_used_ids():
    p = nested()
    refused(p, cmd.AddItem(Component("disk")), "already used")
    refused(p, cmd.AddItem(Component("screwdriver")), "already used by a tool")
    refused(p, cmd.AddItem(Component("2fast")), "not a valid id")
    refused(p, cmd.AddItem(Component("ok"), parent="nowhere"), "no subassembly 'nowhere'")
    refused(p, cmd.AddItem(Tool("drill"), parent="bay"), "not part of the product tree")


def test_add_empty_subassembly_is_refused_but_grouping_works():
    p = nested()
    refused(p, cmd.AddItem(Subassembly("empty")), "is empty")
    refused(p, cmd.group_items(p, ["tray", "s_tray"]), "fastens 'disk', which is not inside 'subassembly1'")
    run(p, cmd.group_items(p, ["tray", "drive"]))
    assert p.subassembly("subassembly1").members == ["tray", "drive"]
    assert p.subassembly("bay").members == ["s_tray", "subassembly1"]


def test_group_needs_a_common_parent():
    p = nested()
    with pytest.raises(CommandRefused, match="same subassembly"):
        cmd.group_items(p, ["base", "tray"])


# --- delete ---------------------------------------------------------------------------------
def test_delete_component_removes_its_references():
    p = minimal()
    run(p, cmd.DeleteItems(["cover"]))
    assert p.component_ids() == ["board", "chassis"]
    assert [u.between for u in p.unions] == [("board", "chassis")]
    assert p.fastener("s1").fastens == ["chassis"]


def test_delete_tool_removes_its_costs_and_initial_tool():
    p = minimal()
    p.planner.initial_tool = "gripper"
    run(p, cmd.DeleteItems(["gripper"]))
    assert p.tool_ids() == ["screwdriver"]
    assert [u.costs for u in p.unions] == [{}, {}, {"screwdriver": 4.0}]
    assert p.planner.initial_tool is None


def test_delete_subassembly_takes_its_contents():
    p = nested()
    run(p, cmd.DeleteItems(["bay"]))
    assert p.component_ids() == ["base"]
    assert p.fastener_ids() == ["top_screw"]
    assert p.subassemblies == []
    assert p.unions == []
    assert p.fastener("top_screw").fastens == ["base"]


def test_delete_last_member_is_refused():
    p = nested()
    p.subassembly("drive").members = ["disk"]
    p.fasteners = [f for f in p.fasteners if f.id != "s_disk"]
    refused(p, cmd.DeleteItems(["disk"]), "'drive' is empty")


# --- rename ---------------------------------------------------------------------------------
def test_rename_component_updates_every_reference():
    p = minimal()
    text = dump_product_text(p)
    run(p, cmd.RenameId("cover", "lid"))
    # An independent check: the file text with the whole word replaced.
    assert dump_product_text(p) == re.sub(r"\bcover\b", "lid", text)


def test_rename_tool_keeps_cost_order():
    p = minimal()
    p.planner.initial_tool = "screwdriver"
    run(p, cmd.RenameId("screwdriver", "driver"))
    assert list(p.unions[2].costs) == ["gripper", "driver"]
    assert p.fastener("s1").costs == {"driver": 2.0}
    assert p.planner.initial_tool == "driver"


def test_rename_subassembly_and_default_name_follows():
    p = nested()
    run(p, cmd.RenameId("drive", "hdd"))
    assert p.subassembly("bay").members == ["tray", "s_tray", "hdd"]
    assert p.subassembly("hdd").name == "hdd"


def test_rename_refused():
    p = minimal()
    refused(p, cmd.RenameId("cover", "board"), "already used")
    refused(p, cmd.RenameId("cover", "no spaces"), "not a valid id")
    refused(p, cmd.RenameId("ghost", "x"), "no item 'ghost'")


# --- move -----------------------------------------------------------------------------------
def test_move_between_subassemblies():
    p = nested()
    run(p, cmd.MoveItem("base", "bay"))
    assert p.subassembly("bay").members == ["tray", "s_tray", "drive", "base"]
    run(p, cmd.MoveItem("s_disk", "bay"))  # disk, which it fastens, is inside bay too
    assert p.subassembly("drive").members == ["disk"]
    assert p.subassembly("bay").members == ["tray", "s_tray", "drive", "base", "s_disk"]


def test_move_refused_where_a_rule_breaks():
    p = nested()
    refused(p, cmd.MoveItem("bay", "drive"), "inside 'bay'.*cycle")
    refused(p, cmd.MoveItem("bay", "bay"), "member of itself")
    # s_tray fastens tray and disk; in drive, tray would be outside its parent
    refused(p, cmd.MoveItem("s_tray", "drive"), "not inside 'drive'")
    refused(p, cmd.MoveItem("disk", "bay"), "'s_disk' is a member of subassembly 'drive' but fastens 'disk'")
    refused(p, cmd.MoveItem("drive", None), "'s_tray' is a member of subassembly 'bay' but fastens 'disk'")
    # moving everything out of drive leaves it empty
    p2 = nested()
    st = CommandStack(p2)
    st.push(cmd.MoveItem("s_disk", "bay"))
    refused(p2, cmd.MoveItem("disk", None), "'drive' is empty")


def test_move_to_root_and_back():
    p = nested()
    run(p, cmd.MoveItem("s_tray", None))
    assert p.subassembly("bay").members == ["tray", "drive"]
    assert "s_tray" not in sum((s.members for s in p.subassemblies), [])


# --- duplicate ------------------------------------------------------------------------------
def test_duplicate_component():
    p = minimal()
    c = cmd.DuplicateItem("cover")
    run(p, c)
    assert c.new_id == "cover_copy"
    dup = p.component("cover_copy")
    assert dup.name == "Cover" and dup.pose == p.component("cover").pose
    assert dup is not p.component("cover") and dup.pose is not p.component("cover").pose


def test_duplicate_subassembly_copies_contents_and_inner_unions():
    p = nested()
    c = cmd.DuplicateItem("bay")
    run(p, c)
    assert c.new_id == "bay_copy"
    assert p.subassembly("bay_copy").members == ["tray_copy", "s_tray_copy", "drive_copy"]
    assert p.subassembly("drive_copy").members == ["disk_copy", "s_disk_copy"]
    assert p.fastener("s_tray_copy").fastens == ["tray_copy", "disk_copy"]
    # the tray–disk closure is inside bay: copied; base–tray reaches outside: not copied
    assert [u.between for u in p.unions] == [("base", "tray"), ("tray", "disk"), ("tray_copy", "disk_copy")]


# --- item data ------------------------------------------------------------------------------
def test_set_name_pose_features():
    p = minimal()
    run(p, cmd.SetName("cover", "Lid"))
    assert p.component("cover").name == "Lid"
    run(p, cmd.SetName(None, "Box"))
    assert p.name == "Box"
    run(p, cmd.SetPose("chassis", Pose((1, 2, 3), (0.1, 0.2, 0.3))))
    assert p.component("chassis").pose == Pose((1.0, 2.0, 3.0), (0.1, 0.2, 0.3))
    run(p, cmd.SetPose("cover", None))
    assert p.component("cover").pose is None
    run(p, cmd.SetFeatures("board", [[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]]))
    assert p.component("board").feature_points().shape == (3, 3)


def test_item_data_refused():
    p = minimal()
    refused(p, cmd.SetPose("cover", Pose((0, float("nan"), 0), (0, 0, 0))), "finite")
    refused(p, cmd.SetPose("cover", Pose((0, "x", 0), (0, 0, 0))), "must be a number")
    refused(p, cmd.SetFeatures("cover", [[0, 0]]), "three numbers")
    refused(p, cmd.SetFeatures("cover", []), "at least one point")
    refused(p, cmd.SetName(None, "  "), "needs a name")
    refused(p, cmd.SetPose("gripper", None), "no component or fastener or subassembly")


def test_empty_name_goes_back_to_id_and_no_op_is_not_pushed():
    p = minimal()
    stack = CommandStack(p)
    assert stack.push(cmd.SetName("cover", "")) is True
    assert p.component("cover").name == "cover"
    assert stack.push(cmd.SetName("cover", "cover")) is False
    assert stack.index == 1


def test_tool_fields():
    p = minimal()
    run(p, cmd.SetToolField("gripper", "standoff", 0.4))
    assert p.tool("gripper").standoff == 0.4
    run(p, cmd.SetToolField("gripper", "change_cost", 0))
    run(p, cmd.SetToolField("gripper", "yaw", -1.5))
    refused(p, cmd.SetToolField("gripper", "standoff", 0), "> 0")
    refused(p, cmd.SetToolField("gripper", "change_cost", -1), ">= 0")
    run(p, cmd.SetInitialTool("gripper"))
    assert p.planner.initial_tool == "gripper"


# --- unions, fastenings, costs --------------------------------------------------------------
def test_union_add_remove():
    p = minimal()
    run(p, cmd.SetUnion("chassis", "board", "closure", True, costs={"gripper": 2.0}))
    assert p.unions[-1] == Union(("chassis", "board"), "closure", {"gripper": 2.0})
    run(p, cmd.SetUnion("chassis", "cover", "contact", False))  # written cover, chassis
    assert [u.between for u in p.unions] == [("cover", "board"), ("board", "chassis"), ("chassis", "board")]


def test_closure_cycle_refused_but_allowed_with_a_route():
    p = minimal()  # cover closes board
    refused(p, cmd.SetUnion("board", "cover", "closure", True), "cycle")
    refused(p, cmd.SetUnion("cover", "cover", "contact", True), "two different components")
    run(p, cmd.SetUnionRoute("cover", "board", "top"))
    run(p, cmd.SetUnion("board", "cover", "closure", True))


def test_union_and_fastener_costs():
    p = minimal()
    run(p, cmd.SetUnionCost("chassis", "board", "contact", "gripper", 9.0))
    assert list(p.unions[2].costs.items()) == [("gripper", 9.0), ("screwdriver", 4.0)]
    run(p, cmd.SetUnionCost("board", "chassis", "contact", "screwdriver", 0))
    assert p.unions[2].costs == {"gripper": 9.0}
    run(p, cmd.SetFastenerCost("s1", "gripper", 5))
    assert p.fastener("s1").costs == {"screwdriver": 2.0, "gripper": 5.0}
    refused(p, cmd.SetFastenerCost("s1", "gripper", -1), ">= 0")
    refused(p, cmd.SetFastenerCost("s1", "gripper", float("inf")), "finite")
    refused(p, cmd.SetUnionCost("cover", "board", "contact", "gripper", 1), "no contact")
    refused(p, cmd.SetFastenerCost("s1", "hammer", 1), "no tool 'hammer'")


def test_fastens():
    p = minimal()
    run(p, cmd.SetFastens("s1", "board", True))
    assert p.fastener("s1").fastens == ["cover", "chassis", "board"]
    run(p, cmd.SetFastens("s1", "cover", False))
    assert p.fastener("s1").fastens == ["chassis", "board"]


# --- matrix cells: the matrix after the edit is the matrix before with that cell set ---------
def _cell_case(p, name, row, col, value, tool=None, mirror=False):
    m0 = compute_matrices(p)
    arr0 = (m0.C[tool] if name == "C" else getattr(m0, name)).copy()
    run(p, cmd.cell_command(p, name, row, col, value, tool))
    m1 = compute_matrices(p)
    arr1 = m1.C[tool] if name == "C" else getattr(m1, name)
    expected = arr0.copy()
    expected[row, col] = float(value)
    if mirror:
        expected[col, row] = float(value)
    np.testing.assert_array_equal(arr1, expected)


@pytest.mark.parametrize(
    "name,row,col,value,tool,mirror",
    [
        ("U_closure", 2, 0, 1, None, False),  # disk closes base
        ("U_closure", 1, 2, 0, None, False),  # tray no longer closes disk
        ("U_contact", 0, 2, 1, None, True),
        ("U_contact", 1, 0, 0, None, True),
        ("F", 0, 1, 1, None, False),  # base fastened by s_disk? outside drive: refused, see below
        ("C_fasteners", 2, 1, 4.5, None, False),
        ("C_fasteners", 0, 0, 0, None, False),
        ("A_fasteners", 2, 0, 1, None, False),  # top_screw into bay
    ],
)
def test_cell_edits(name, row, col, value, tool, mirror):
    p = nested()
    if (name, row, col) == ("F", 0, 1):
        with pytest.raises(CommandRefused, match="not inside 'drive'"):
            CommandStack(p).push(cmd.cell_command(p, name, row, col, value))
        return
    if name == "A_fasteners":
        # top_screw fastens base, which is outside bay: refused; after moving base in it works
        refused(p, cmd.cell_command(p, name, row, col, value), "not inside 'bay'")
        CommandStack(p).push(cmd.MoveItem("base", "bay"))
    _cell_case(p, name, row, col, value, tool, mirror)


def test_cost_cells_of_c():
    p = nested()
    # C[tray, base] with the gripper: the base–tray contact, both directions change
    _cell_case(p, "C", 1, 0, 2.5, "gripper", mirror=True)
    # C[disk, tray] edits the closure tray→disk (written the other way round)
    _cell_case(p, "C", 2, 1, 0.9, "screwdriver", mirror=True)
    with pytest.raises(CommandRefused, match="no union between 'base' and 'disk'"):
        cmd.cell_command(p, "C", 0, 2, 1.0, "gripper")
    with pytest.raises(CommandRefused, match="say which tool"):
        cmd.cell_command(p, "C", 1, 0, 1.0)


def test_membership_cells():
    p = nested()
    # A_fasteners[s_disk, drive] = 0: s_disk goes up into bay (drive's parent)
    m0 = compute_matrices(p)
    run(p, cmd.cell_command(p, "A_fasteners", 1, 1, 0))
    m1 = compute_matrices(p)
    exp = m0.A_fasteners.copy()
    exp[1, 1] = 0
    exp[1, 0] = 1
    np.testing.assert_array_equal(m1.A_fasteners, exp)
    # A[base, bay] = 1
    _cell_case(p, "A", 0, 0, 1)
    # A[disk, drive] = 0 would leave drive empty
    refused(p, cmd.cell_command(p, "A", 2, 1, 0), "'drive' is empty")
    # A_assemblies[drive, bay] = 0: drive goes to the root
    p = nested()
    refused(p, cmd.cell_command(p, "A_assemblies", 1, 0, 0), "'s_tray' is a member of subassembly 'bay' but fastens 'disk'")
    CommandStack(p).push(cmd.MoveItem("s_tray", None))
    _cell_case(p, "A_assemblies", 1, 0, 0)
    refused(p, cmd.cell_command(p, "A_assemblies", 0, 0, 1), "member of itself")


def test_cell_input_refused():
    p = nested()
    for value in ("2", "yes", 0.5, None):
        with pytest.raises(CommandRefused, match="0 or 1"):
            cmd.cell_command(p, "U_contact", 0, 1, value)
    for value in ("-1", "abc", -0.1, "nan", float("inf")):
        with pytest.raises(CommandRefused):
            cmd.cell_command(p, "C_fasteners", 0, 0, value)
    with pytest.raises(CommandRefused, match="derived"):
        cmd.cell_command(p, "U", 0, 1, 1)
    with pytest.raises(CommandRefused, match="outside"):
        cmd.cell_command(p, "F", 5, 0, 1)
    assert cmd.parse_cost(" 2.5 ") == 2.5 and cmd.parse_cost("0") is None and cmd.parse_cost("") is None


def test_several_unions_on_a_pair_refuse_a_c_cell():
    p = minimal()
    CommandStack(p).push(cmd.SetUnion("cover", "chassis", "closure", True, {"gripper": 1.0}))
    with pytest.raises(CommandRefused, match="several unions"):
        cmd.cell_command(p, "C", 0, 2, 3.0, "gripper")


# --- the stack ------------------------------------------------------------------------------
def test_stack_history_clean_state_and_events():
    p = minimal()
    stack = CommandStack(p)
    events = []
    stack.add_listener(lambda e: events.append((e.kind, e.command.text if e.command else None)))
    assert stack.is_clean() and not stack.can_undo()
    stack.push(cmd.SetName("cover", "A"))
    stack.push(cmd.SetName("cover", "B"))
    assert (stack.index, stack.undo_text()) == (2, "Rename cover to “B”")
    stack.set_clean()
    stack.undo()
    assert not stack.is_clean() and stack.redo_text() == "Rename cover to “B”"
    stack.redo()
    assert stack.is_clean()
    stack.undo()
    stack.push(cmd.SetName("cover", "C"))  # drops the redo branch, and with it the clean state
    assert stack.clean_index == -1 and not stack.can_redo() and len(stack.commands) == 2
    assert p.component("cover").name == "C"
    stack.undo()
    stack.undo()
    assert p.component("cover").name == "Cover" and stack.undo() is None
    kinds = [k for k, _ in events]
    assert kinds == ["do", "clean", "do", "clean", "undo", "clean", "redo", "clean", "undo", "clean",
                     "do", "undo", "undo"]


def test_refused_command_is_not_in_history():
    p = minimal()
    stack = CommandStack(p)
    stack.push(cmd.SetName("cover", "A"))
    with pytest.raises(CommandRefused):
        stack.push(cmd.SetUnion("board", "cover", "closure", True))
    assert stack.index == 1 and stack.undo_text() == "Rename cover to “A”"


def test_objects_keep_identity_across_undo():
    p = minimal()
    cover = p.component("cover")
    stack = CommandStack(p)
    stack.push(cmd.DeleteItems(["cover"]))
    stack.undo()
    assert p.component("cover") is cover and p.components.index(cover) == 0


# --- document -------------------------------------------------------------------------------
def test_document_matrices_cache_and_changes(tmp_path):
    doc = Document.open(products_dir() / "minimal.yaml")
    seen = []
    doc.add_listener(seen.append)
    m = doc.matrices()
    assert doc.matrices() is m
    doc.push(cmd.SetUnionCost("cover", "chassis", "contact", "gripper", 7.0))
    # a cost edit updates the matrices in place and says which cells changed
    assert doc.matrices() is m and doc.matrices().C["gripper"][0, 2] == 7.0
    assert [c.kind for c in seen] == ["edit", "clean"] and doc.modified
    assert seen[0].ids == {"cover", "chassis"} and not seen[0].structural
    assert sorted(seen[0].cells["C"]) == [(0, 2, 0, 2), (2, 0, 2, 0)]
    doc.push(cmd.RenameId("cover", "lid"))  # renames a row: computed again
    assert seen[-1].cells is None and doc.matrices() is not m
    doc.undo()
    assert seen[-1].renamed == {"lid": "cover"} and seen[-1].reason == "undo" and seen[-1].structural
    doc.set_servo_table({("cover", "gripper"): 0.25})
    assert seen[-1].kind == "servo"
    assert doc.matrices().C["gripper"][0, 2] == 7.25 and doc.matrices().C_base["gripper"][0, 2] == 7.0
    out = tmp_path / "box.yaml"
    doc.save(out)
    assert not doc.modified and doc.path == str(out) and doc.display_name() == "box.yaml"
    again = Document.open(out)
    assert snap(again.product) == snap(doc.product)


def test_settings():
    p = minimal()
    p.explicit_sections = set()
    run(p, cmd.SetSetting("servo", "weight", 0.25))
    assert p.servo.weight == 0.25 and "servo" in p.explicit_sections
    run(p, cmd.SetSetting("servo", "interaction", "mean"))
    run(p, cmd.SetSetting("servo", "enabled", False))
    run(p, cmd.SetSetting("servo", "max_iterations", 200.0))
    assert p.servo.max_iterations == 200 and isinstance(p.servo.max_iterations, int)
    run(p, cmd.SetSetting("camera", "fx", 600))
    assert p.camera.fx == 600.0 and "camera" in p.explicit_sections
    refused(p, cmd.SetSetting("servo", "interaction", "sideways"), "interaction must be one of")
    refused(p, cmd.SetSetting("servo", "gain", 0), "gain must be a finite number > 0")
    refused(p, cmd.SetSetting("camera", "width", 640.5), "whole number")
    refused(p, cmd.SetSetting("robot", "urdf", "no_such_robot"), "no bundled robot")
    refused(p, cmd.SetSetting("servo", "enabled", "yes"), "true or false")
    refused(p, cmd.SetSetting("planner", "x", 1), "no setting")


def test_typed_intrinsics_replace_a_calibration_file():
    p = minimal()
    p.camera.calibration = "cam.yaml"
    run(p, cmd.SetSetting("camera", "cx", 300))
    assert p.camera.calibration is None and p.camera.cx == 300.0
