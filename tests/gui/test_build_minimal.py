"""The issue's "done when": build products/minimal.yaml from an empty document with the GUI
alone (actions, tree, tables, inspector), save it, reopen it: identical to the bundled file."""

from PySide6.QtWidgets import QStyleOptionViewItem

from disasm_gui.app.qtcompat import emit
from disasm_gui.core.model import Product
from disasm_gui.core.paths import products_dir
from disasm_gui.core.productfile import load_product, product_to_dict


def rename(w, old, new_id, name):
    tm = w.tree_model
    assert tm.setData(tm.index_for_id(old), new_id)
    assert tm.setData(tm.index_for_id(new_id, 1), name)


def set_pose(w, item, xyz):
    w.select(item)
    ins = w.inspector
    ins.has_pose.setChecked(True)
    for box, v in zip(ins.xyz, xyz):
        box.setValue(v)
        emit(box.editingFinished)


def set_tool_fields(w, tool, change_cost, standoff=None):
    w.select(tool)
    ins = w.inspector
    ins.change_cost.setValue(change_cost)
    emit(ins.change_cost.editingFinished)
    if standoff is not None:
        ins.standoff.setValue(standoff)
        emit(ins.standoff.editingFinished)


def toggle(w, matrix, row, col):
    m = w.matrix_models[matrix]
    assert m.toggle(m.index(m.row_ids().index(row), m.column_ids().index(col)))


def type_cost(w, matrix, row, col, text, tool=None):
    if tool is not None:
        w.tool_combo.setCurrentIndex(w.tool_combo.findData(tool))
    view = w.matrix_views[matrix]
    model = view.model()
    ix = model.index(model.row_ids().index(row), model.column_ids().index(col))
    delegate = view.itemDelegate()
    editor = delegate.createEditor(view.viewport(), QStyleOptionViewItem(), ix)
    editor.setText(text)
    delegate.setModelData(editor, model, ix)
    editor.deleteLater()


def test_build_minimal_from_an_empty_document(make_window, tmp_path, prompter):
    w = make_window(None)
    w.act_new.trigger()
    tm = w.tree_model
    assert tm.setData(tm.index_for_id(None), "Minimal box")

    assert w.add_item("tool") == "tool1"
    rename(w, "tool1", "screwdriver", "Electric screwdriver")
    set_tool_fields(w, "screwdriver", 3.0, 0.25)
    assert w.add_item("tool") == "tool1"
    rename(w, "tool1", "gripper", "Parallel gripper")
    set_tool_fields(w, "gripper", 2.0)

    w.select(None)  # new items go to the product root
    for final, name, pose in (("cover", "Cover", (0.45, -0.10, 0.20)), ("board", "Board", (0.45, -0.10, 0.15)),
                              ("chassis", "Chassis", None)):
        new = w.add_item("component")
        rename(w, new, final, name)
        if pose:
            set_pose(w, final, pose)

    new = w.add_item("fastener")
    rename(w, new, "s1", "Cover screw")
    toggle(w, "F", "cover", "s1")
    toggle(w, "F", "chassis", "s1")
    type_cost(w, "C_fasteners", "s1", "screwdriver", "2.0")
    set_pose(w, "s1", (0.50, -0.05, 0.20))

    toggle(w, "U_contact", "cover", "chassis")
    type_cost(w, "C", "cover", "chassis", "1.0", tool="gripper")
    toggle(w, "U_closure", "cover", "board")
    type_cost(w, "C", "cover", "board", "0.5", tool="gripper")
    toggle(w, "U_contact", "board", "chassis")
    type_cost(w, "C", "board", "chassis", "1.5", tool="gripper")
    type_cost(w, "C", "board", "chassis", "4.0", tool="screwdriver")
    assert prompter.warnings == []

    out = tmp_path / "minimal.yaml"
    prompter.save_answer = str(out)
    assert w.act_save.isEnabled()
    w.act_save.trigger()
    assert not w.isWindowModified()

    bundled = product_to_dict(load_product(products_dir() / "minimal.yaml"))
    assert product_to_dict(load_product(out)) == bundled
    # every step was an undo step: they all undo back to the empty document and redo again
    stack = w.editor.undo_stack
    n = stack.count()
    assert n > 20
    for _ in range(n):
        w.act_undo.trigger()
    assert product_to_dict(w.document.product) == product_to_dict(Product(name="Untitled product"))
    for _ in range(n):
        w.act_redo.trigger()
    assert product_to_dict(w.document.product) == bundled and not w.isWindowModified()
    assert w.open_path(out)
    assert product_to_dict(w.document.product) == bundled
