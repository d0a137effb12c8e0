"""The issue's "done when": build products/minimal.yaml from an empty document with the GUI
alone (actions, tree, tables, inspector), save it, reopen it: identical to the bundled file.

The steps are read off the bundled file (so the test follows it when it changes), and each
is done the way a user does it: add with the action, type the id and name in the tree, set
poses and settings in the inspector, toggle 0/1 cells and type costs in the matrix tables.
"""

from PySide6.QtWidgets import QCheckBox, QComboBox, QLineEdit, QStyleOptionViewItem

from disasm_gui.core.product.commands import SETTINGS
from disasm_gui.core.product.model import Product, Tool
from disasm_gui.core.product.paths import products_dir
from disasm_gui.core.product.productfile import product_to_dict
from disasm_gui.core.loading import load_product


def rename(w, old, new_id, name):
    tm = w.tree_model
    assert tm.setData(tm.index_for_id(old), new_id)
    assert tm.setData(tm.index_for_id(new_id, 1), name)


def spin(box, value):
    box.setValue(value)
    box.editingFinished.emit()


def set_pose(w, item, pose):
    w.select(item)
    ins = w.inspector
    ins.has_pose.setChecked(True)
    for box, v in zip(ins.xyz + ins.rpy, tuple(pose.xyz) + tuple(pose.rpy)):
        spin(box, v)


def set_features(w, item, features):
    w.select(item)
    ins = w.inspector
    ins.default_features.setChecked(False)
    ins.features_edit.setPlainText("\n".join(", ".join(repr(v) for v in p) for p in features))
    ins.features_apply.click()


def toggle(w, matrix, row, col):
    m = w.matrix_models[matrix]
    assert m.toggle(m.index(m.row_ids().index(row), m.column_ids().index(col)))


def type_cost(w, matrix, row, col, value, tool=None):
    if tool is not None:
        w.tool_combo.setCurrentIndex(w.tool_combo.findData(tool))
    view = w.matrix_views[matrix]
    model = view.model()
    ix = model.index(model.row_ids().index(row), model.column_ids().index(col))
    delegate = view.itemDelegate()
    editor = delegate.createEditor(view.viewport(), QStyleOptionViewItem(), ix)
    editor.setText(repr(value))
    delegate.setModelData(editor, model, ix)
    editor.deleteLater()


def set_setting(w, section, name, value):
    widget = w.inspector.setting_widgets[(section, name)]
    if isinstance(widget, QCheckBox):
        widget.setChecked(value)
    elif isinstance(widget, QComboBox):
        widget.setCurrentText(value)
        widget.activated.emit(widget.currentIndex())
    elif isinstance(widget, QLineEdit):
        widget.setText(value)
        widget.editingFinished.emit()
    else:
        spin(widget, value)


def test_build_minimal_from_an_empty_document(make_window, tmp_path, prompter):
    ref = load_product(products_dir() / "minimal.yaml")
    assert not ref.subassemblies  # minimal has none (grouping is tested in test_edits)
    w = make_window(None)
    w.act_new.trigger()
    tm = w.tree_model
    assert tm.setData(tm.index_for_id(None), ref.name)

    default_tool = Tool("t")
    for t in ref.tools:
        new = w.add_item("tool")
        rename(w, new, t.id, t.name)
        w.select(t.id)
        for name in ("change_cost", "standoff", "yaw"):
            if getattr(t, name) != getattr(default_tool, name):
                spin(getattr(w.inspector, name), getattr(t, name))

    for c in ref.components:
        w.select(None)  # new items go to the product root
        new = w.add_item("component")
        rename(w, new, c.id, c.name)
        if c.pose is not None:
            set_pose(w, c.id, c.pose)
        if c.features is not None:
            set_features(w, c.id, c.features)

    for f in ref.fasteners:
        w.select(None)
        new = w.add_item("fastener")
        rename(w, new, f.id, f.name)
        for c in f.fastens:
            toggle(w, "F", c, f.id)
        for tool, cost in f.costs.items():
            type_cost(w, "C_fasteners", f.id, tool, cost)
        if f.pose is not None:
            set_pose(w, f.id, f.pose)

    for u in ref.unions:
        assert u.route is None  # routes are set in the inspector of a closure: not in minimal
        toggle(w, "U_contact" if u.kind == "contact" else "U_closure", u.a, u.b)
        for tool, cost in u.costs.items():
            type_cost(w, "C", u.a, u.b, cost, tool=tool)

    w.select(None)  # the product's settings in the inspector
    default = Product()
    for section, fields in SETTINGS.items():
        for name in fields:
            value = getattr(getattr(ref, section), name)
            if value != getattr(getattr(default, section), name):
                set_setting(w, section, name, value)
    if ref.planner.initial_tool is not None:
        combo = w.inspector.initial_combo
        combo.setCurrentIndex(combo.findData(ref.planner.initial_tool))
        combo.activated.emit(combo.currentIndex())
    assert prompter.warnings == []

    out = tmp_path / "minimal.yaml"
    prompter.save_answer = str(out)
    w.act_save.trigger()
    assert not w.isWindowModified()

    bundled = product_to_dict(ref)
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
