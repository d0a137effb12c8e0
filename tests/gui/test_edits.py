"""Each kind of edit made through the GUI (tree, tables, inspector, actions), then Undo and
Redo through the window's actions, compared with the core model every time."""

import numpy as np
import pytest
from PySide6.QtCore import QMimeData, Qt
from PySide6.QtGui import QDragEnterEvent, QDragMoveEvent, QDropEvent
from PySide6.QtWidgets import QApplication, QLineEdit, QStyleOptionViewItem

from disasm_gui.app.treemodel import MIME
from disasm_gui.core.product.hierarchy import build_hierarchy
from disasm_gui.core.product.model import Pose
from disasm_gui.core.product.productfile import product_to_dict


def snap(window):
    return product_to_dict(window.document.product)


def roundtrip(window, edit):
    """Run edit(); check Undo restores the product exactly and Redo re-applies it."""
    before = snap(window)
    clean_before = window.editor.undo_stack.isClean()
    edit()
    after = snap(window)
    assert after != before, "the edit changed nothing"
    assert window.isWindowModified()
    assert window.act_undo.isEnabled()
    window.act_undo.trigger()
    assert snap(window) == before
    assert window.editor.undo_stack.isClean() == clean_before
    window.act_redo.trigger()
    assert snap(window) == after
    return before, after


def tree_index(window, item_id, column=0):
    ix = window.tree_model.index_for_id(item_id, column)
    assert ix.isValid(), item_id
    return ix


# --- tree -------------------------------------------------------------------------------------
def test_rename_id_in_tree(window):
    ix = tree_index(window, "hdd")
    roundtrip(window, lambda: window.tree_model.setData(ix, "disk"))
    p = window.document.product
    assert "disk" in p.subassembly("drive_cage_asm").members
    assert p.fastener("hdd_screw1").fastens == ["disk", "cage"]
    assert window.tree_model.index_for_id("disk").data() == "disk"
    assert not window.tree_model.index_for_id("hdd").isValid()
    # the matrices follow: row label of F
    assert "disk" in window.matrix_models["F"].row_ids()


def test_rename_name_and_product_in_tree(window):
    roundtrip(window, lambda: window.tree_model.setData(tree_index(window, "gpu", 1), "GPU card"))
    assert window.document.product.component("gpu").name == "GPU card"
    roundtrip(window, lambda: window.tree_model.setData(window.tree_model.index_for_id(None), "My PC"))
    assert window.document.product.name == "My PC"
    assert "My PC" in window.windowTitle()


def test_drag_and_drop_move(window):
    model = window.tree_model
    mime = model.mimeData([tree_index(window, "case_fan"), tree_index(window, "case_fan", 1)])
    target = tree_index(window, "drive_cage_asm")
    assert model.canDropMimeData(mime, Qt.MoveAction, -1, -1, target)
    roundtrip(window, lambda: model.dropMimeData(mime, Qt.MoveAction, -1, -1, target))
    assert build_hierarchy(window.document.product).parent["case_fan"] == "drive_cage_asm"
    ix = tree_index(window, "case_fan")
    assert model.parent(ix) == target


def test_drop_onto_a_leaf_goes_to_its_parent_and_tools_refuse(window):
    model = window.tree_model
    mime = model.mimeData([tree_index(window, "cmos_battery")])
    assert not model.canDropMimeData(mime, Qt.MoveAction, -1, -1, model.tools_index())
    roundtrip(window, lambda: model.dropMimeData(mime, Qt.MoveAction, -1, -1, tree_index(window, "psu")))
    assert build_hierarchy(window.document.product).parent["cmos_battery"] is None


def test_drop_that_breaks_a_rule_is_refused_with_a_message(window, prompter):
    model = window.tree_model
    before = snap(window)
    mime = model.mimeData([tree_index(window, "fan_screw1")])  # fastens cpu_fan and heatsink
    assert not model.dropMimeData(mime, Qt.MoveAction, -1, -1, tree_index(window, "drive_cage_asm"))
    assert snap(window) == before
    assert "not inside 'drive_cage_asm'" in prompter.warnings[-1]
    mime = model.mimeData([tree_index(window, "mobo_asm")])
    assert not model.dropMimeData(mime, Qt.MoveAction, -1, -1, tree_index(window, "cooler_asm"))
    assert "cycle" in prompter.warnings[-1]
    assert snap(window) == before and not window.act_undo.isEnabled()


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # the QPoint constructors of the drag events
def test_drop_event_on_the_tree_view(window, qtbot):
    """Drag enter, move and drop events on the view reach the model and move the item."""
    tree = window.tree
    tree.expandAll()
    target = tree_index(window, "drive_cage_asm")
    tree.scrollTo(target)
    QApplication.processEvents()
    pos = tree.visualRect(target).center()
    assert tree.indexAt(pos) == target
    mime = QMimeData()
    mime.setData(MIME, b"wifi_card")
    before = snap(window)
    enter = QDragEnterEvent(pos, Qt.MoveAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(tree.viewport(), enter)
    move = QDragMoveEvent(pos, Qt.MoveAction, mime, Qt.LeftButton, Qt.NoModifier)
    QApplication.sendEvent(tree.viewport(), move)
    assert move.isAccepted() and move.dropAction() == Qt.MoveAction
    drop = QDropEvent(pos.toPointF(), Qt.MoveAction, mime, Qt.LeftButton, Qt.NoModifier)
    drop.ignore()  # as Qt delivers it: the view accepts it once the model took the drop
    QApplication.sendEvent(tree.viewport(), drop)
    assert drop.isAccepted()
    assert build_hierarchy(window.document.product).parent["wifi_card"] == "drive_cage_asm"
    window.act_undo.trigger()
    assert snap(window) == before


# --- window actions ---------------------------------------------------------------------------
def test_add_items_with_actions(window):
    window.select("hdd")  # new items go into hdd's subassembly
    new = {}
    roundtrip(window, lambda: new.setdefault("c", window.add_item("component")))
    assert new["c"] == "component1"
    assert window.document.product.subassembly("drive_cage_asm").members[-1] == "component1"
    roundtrip(window, lambda: new.setdefault("f", window.add_item("fastener")))
    assert window.document.product.fastener("fastener1").fastens == []
    roundtrip(window, lambda: new.setdefault("t", window.add_item("tool")))
    assert window.document.product.tool_ids()[-1] == "tool1"
    assert window.tool_combo.findData("tool1") >= 0
    # a new item is selected everywhere
    assert window.add_item("tool") == "tool2"
    assert window.current_id() == "tool2"
    assert window.tree_model.id_at(window.tree.currentIndex()) == "tool2"


def test_add_subassembly_groups_the_selection(window):
    sel = window.tree.selectionModel()
    sel.clearSelection()
    for i in ("ram1", "ram2"):
        sel.select(tree_index(window, i), sel.SelectionFlag.Select | sel.SelectionFlag.Rows)
    roundtrip(window, lambda: window.add_item("subassembly"))
    p = window.document.product
    assert p.subassembly("subassembly1").members == ["ram1", "ram2"]
    assert window.tree_model.parent(tree_index(window, "ram1")) == tree_index(window, "subassembly1")


def test_add_subassembly_without_selection_starts_with_a_component(window):
    window.tree.selectionModel().clearSelection()
    window.tree.setCurrentIndex(window.tree_model.index_for_id(None))
    window.tree.selectionModel().clearSelection()
    roundtrip(window, lambda: window.add_item("subassembly"))
    assert window.document.product.subassembly("subassembly1").members == ["component1"]


def test_duplicate_and_delete_with_actions(window):
    window.select("cooler_asm")
    roundtrip(window, window.act_duplicate.trigger)
    p = window.document.product
    assert p.subassembly("cooler_asm_copy").members == ["heatsink_copy", "cpu_fan_copy", "fan_screw1_copy",
                                                        "fan_screw2_copy"]
    window.select("mobo_asm")
    n = len(p.components)
    roundtrip(window, window.act_delete.trigger)
    # motherboard, cpu, cmos_battery and both coolers' heatsink and fan (the copy went in mobo_asm too)
    assert len(p.components) == n - 7
    assert "mobo_asm" not in p.subassembly_ids() and "heatsink_copy" not in p.component_ids()
    assert p.fastener("wifi_screw").fastens == ["wifi_card"]  # motherboard is gone


def test_delete_key_in_tree(window, qtbot):
    window.select("gpu")
    window.tree.setFocus()
    before = snap(window)
    qtbot.keyClick(window.tree, Qt.Key_Delete)
    assert "gpu" not in window.document.product.component_ids()
    qtbot.keyClick(window.tree, Qt.Key_Z, Qt.ControlModifier)
    assert snap(window) == before


# --- matrix tables ----------------------------------------------------------------------------
def _matrix(window, name):
    mx = window.document.matrices()
    return (mx.C[window.matrix_models["C"].tool] if name == "C" else getattr(mx, name)).copy()


@pytest.mark.parametrize(
    "name,row,col,mirror",
    [
        ("U_closure", "psu", "gpu", False),
        ("U_contact", "psu", "case_fan", True),
        ("F", "cmos_battery", "wifi_screw", False),
        ("A", "io_shield", "mobo_asm", False),
        ("A_fasteners", "gpu_screw", "drive_cage_asm", None),  # refused: gpu is outside
        ("A_assemblies", "drive_cage_asm", "mobo_asm", False),
    ],
)
def test_binary_cell_toggle(window, prompter, name, row, col, mirror):
    model = window.matrix_models[name]
    r, c = model.row_ids().index(row), model.column_ids().index(col)
    ix = model.index(r, c)
    m0 = _matrix(window, name)
    resets = []
    model.modelReset.connect(lambda: resets.append(1))
    changed = []
    model.dataChanged.connect(lambda a, b: changed.append((a.row(), a.column(), b.row(), b.column())))
    if mirror is None:
        before = snap(window)
        assert not model.toggle(ix)
        assert snap(window) == before and not prompter.warnings  # shown in place, no box
        assert "not inside" in model.refused_message(r, c) and "not inside" in window.messages[-1]
        return
    roundtrip(window, lambda: model.toggle(ix))
    m1 = _matrix(window, name)
    expected = m0.copy()
    expected[r, c] = 1 - m0[r, c]
    if mirror:
        expected[c, r] = 1 - m0[c, r]
    np.testing.assert_array_equal(m1, expected)
    assert ix.data() == ("1" if expected[r, c] else "")
    assert resets == [] and changed, "a cell edit updates the views without a reset"


def test_cost_cells_through_the_delegate(window):
    view = window.matrix_views["C_fasteners"]
    model = view.model()
    r, c = model.row_ids().index("side_screw1"), model.column_ids().index("gripper")
    ix = model.index(r, c)
    delegate = view.itemDelegate()
    editor = delegate.createEditor(view.viewport(), QStyleOptionViewItem(), ix)
    assert isinstance(editor, QLineEdit)
    delegate.setEditorData(editor, ix)
    assert editor.text() == ""
    editor.setText("2.5")
    roundtrip(window, lambda: delegate.setModelData(editor, model, ix))
    assert window.document.product.fastener("side_screw1").costs == {"screwdriver": 2.0, "gripper": 2.5}
    assert ix.data() == "2.5"
    editor.deleteLater()


def test_c_matrix_with_tool_selector(window):
    model = window.matrix_models["C"]
    window.tool_combo.setCurrentIndex(window.tool_combo.findData("suction"))
    assert model.tool == "suction"
    r, c = model.row_ids().index("side_cover"), model.column_ids().index("chassis")
    ix = model.index(r, c)
    assert ix.data(Qt.EditRole) == "0.8"
    roundtrip(window, lambda: model.setData(ix, "1.25"))
    u = next(u for u in window.document.product.unions if set(u.between) == {"side_cover", "chassis"})
    assert u.costs["suction"] == 1.25
    # both directions of C show the union's base cost (no servo table here)
    assert ix.data() == "1.25" and model.index(c, r).data() == "1.25"
    # 0 means impossible: the tool leaves the union's costs
    roundtrip(window, lambda: model.setData(ix, "0"))
    assert "suction" not in u.costs and ix.data() == ""


def test_servo_part_in_tooltip(window):
    model = window.matrix_models["C"]
    window.tool_combo.setCurrentIndex(window.tool_combo.findData("gripper"))
    window.document.set_servo_table({("side_cover", "gripper"): 0.25})
    r, c = model.row_ids().index("side_cover"), model.column_ids().index("chassis")
    ix = model.index(r, c)
    assert ix.data() == "1.25"
    assert ix.data(Qt.ToolTipRole).endswith("base 1 + servo 0.25 = 1.25")
    assert ix.data(Qt.EditRole) == "1"  # editing shows and sets the base cost
    # moving chassis carries no servo cost: the other direction is the base only
    assert model.index(c, r).data() == "1"


# --- inspector --------------------------------------------------------------------------------
def test_inspector_name_and_id(window):
    window.select("psu")
    ins = window.inspector
    ins.name_edit.setText("PSU 500 W")
    roundtrip(window, lambda: ins.name_edit.editingFinished.emit())
    assert window.document.product.component("psu").name == "PSU 500 W"
    ins.id_edit.setText("power")
    roundtrip(window, lambda: ins.id_edit.editingFinished.emit())
    assert window.document.product.fastener("psu_screw1").fastens == ["power", "chassis"]
    assert ins.item_id == "power"


def test_inspector_pose_and_features(minimal_window):
    window = minimal_window  # its chassis has no shape (a shape needs a pose: SPEC §6)
    window.select("chassis")
    ins = window.inspector
    assert ins.has_pose.isChecked()
    roundtrip(window, lambda: ins.has_pose.setChecked(False))
    assert window.document.product.component("chassis").pose is None
    assert not ins.xyz[0].isEnabled()
    roundtrip(window, lambda: ins.has_pose.setChecked(True))
    assert window.document.product.component("chassis").pose == Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ins.xyz[2].setValue(0.125)
    roundtrip(window, lambda: ins.xyz[2].editingFinished.emit())
    assert window.document.product.component("chassis").pose.xyz == (0.0, 0.0, 0.125)
    roundtrip(window, lambda: ins.default_features.setChecked(False))
    ins.features_edit.setPlainText("0, 0, 0\n0.01 0 0\n[0, 0.01, 0]")
    roundtrip(window, ins.features_apply.click)
    assert window.document.product.component("chassis").features == [[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]]


def test_inspector_bad_features_are_refused(window, prompter):
    window.select("chassis")
    ins = window.inspector
    ins.default_features.setChecked(False)
    before = snap(window)
    ins.features_edit.setPlainText("0, 0\n")
    ins.features_apply.click()
    assert "three numbers" in prompter.warnings[-1] and snap(window) == before


def test_inspector_membership_and_fastens(window):
    window.select("wifi_screw")  # fastens wifi_card and motherboard; at the root
    ins = window.inspector
    li = next(ins.fastens_list.item(i) for i in range(ins.fastens_list.count())
              if ins.fastens_list.item(i).data(Qt.UserRole) == "gpu")
    roundtrip(window, lambda: li.setCheckState(Qt.Checked))
    assert window.document.product.fastener("wifi_screw").fastens == ["wifi_card", "motherboard", "gpu"]
    window.select("io_shield")
    i = ins.parent_combo.findData("mobo_asm")
    ins.parent_combo.setCurrentIndex(i)
    roundtrip(window, lambda: ins.parent_combo.activated.emit(i))
    assert build_hierarchy(window.document.product).parent["io_shield"] == "mobo_asm"


def test_inspector_tool_fields_and_cost_table(window):
    window.select("suction")
    ins = window.inspector
    ins.standoff.setValue(0.31)
    roundtrip(window, lambda: ins.standoff.editingFinished.emit())
    assert window.document.product.tool("suction").standoff == pytest.approx(0.31)
    roundtrip(window, lambda: ins.initial_tool.setChecked(True))
    assert window.document.product.planner.initial_tool == "suction"
    window.select("side_screw2")
    costs = ins.costs
    ix = costs.index(0, window.document.product.tool_ids().index("pry_tool"))
    roundtrip(window, lambda: costs.setData(ix, "0.75"))
    assert window.document.product.fastener("side_screw2").costs["pry_tool"] == 0.75


def test_selection_is_shared(window):
    window.select("hdd")
    assert window.tree_model.id_at(window.tree.currentIndex()) == "hdd"
    assert window.inspector.item_id == "hdd"
    view = window.matrix_views["U_contact"]
    assert view.model().row_ids()[view.currentIndex().row()] == "hdd"
    # clicking a cell in a table selects its row's item
    f_view = window.matrix_views["F"]
    r = f_view.model().row_ids().index("gpu")
    f_view.setCurrentIndex(f_view.model().index(r, 0))
    assert window.inspector.item_id == "gpu"
    assert window.tree_model.id_at(window.tree.currentIndex()) == "gpu"
    # a tree click on a fastener selects it in the tables whose rows or columns list it
    window.tree.setCurrentIndex(tree_index(window, "gpu_screw"))
    assert window.inspector.item_id == "gpu_screw"
    cf = window.matrix_views["C_fasteners"]
    assert cf.model().row_ids()[cf.currentIndex().row()] == "gpu_screw"


def test_servo_costs_are_computed_in_the_background(make_window, qtbot):
    """With servo costs on, C shows base + servo(X, t) as costs.servo_cost_table gives it."""
    from disasm_gui.core.servo.costs import servo_cost_table
    from disasm_gui.core.product.paths import products_dir

    w = make_window(products_dir() / "desktop_pc.yaml", servo_costs=True)
    assert w.servo_state == "computing"
    w.worker.wait(60)
    assert w.servo_state == "ready" and "servo costs included" in w.status_label.text()
    table = servo_cost_table(w.document.product)
    assert w.document.servo_table == table
    model = w.matrix_models["C"]
    w.tool_combo.setCurrentIndex(w.tool_combo.findData("gripper"))
    r, c = model.row_ids().index("side_cover"), model.column_ids().index("chassis")
    servo = table[("side_cover", "gripper")]
    assert servo > 0
    ix = model.index(r, c)
    assert float(ix.data()) == pytest.approx(1.0 + servo, rel=1e-3)
    assert f"servo {servo:.4g}" in ix.data(Qt.ToolTipRole)
    # an edit that moves side_cover asks for new costs; the result follows the new pose
    w.select("side_cover")
    ins = w.inspector
    ins.xyz[0].setValue(0.47)
    ins.xyz[0].editingFinished.emit()
    assert w.servo_state == "computing"
    w.worker.wait(60)
    assert w.document.servo_table == servo_cost_table(w.document.product)


def test_inspector_closure_route(window):
    window.select("side_cover")
    costs = window.inspector.costs
    route_col = costs.columnCount() - 1
    assert costs.headerData(route_col, Qt.Horizontal) == "route"
    rows = [costs.headerData(r, Qt.Vertical) for r in range(costs.rowCount())]
    r_ram1, r_chassis = rows.index("closes ram1"), rows.index("– chassis")
    assert costs.index(r_ram1, route_col).data() == "side"
    assert not costs.flags(costs.index(r_chassis, route_col)) & Qt.ItemIsEditable
    roundtrip(window, lambda: costs.setData(costs.index(r_ram1, route_col), "lid"))
    u = next(u for u in window.document.product.unions if u.between == ("side_cover", "ram1"))
    assert u.route == "lid" and costs.index(r_ram1, route_col).data() == "lid"
    # without its route the side closer would form no cycle: removing it is allowed too
    roundtrip(window, lambda: costs.setData(costs.index(r_ram1, route_col), ""))
    assert u.route is None
