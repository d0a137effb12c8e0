"""qtmodeltester on every model, kept attached while the product is edited, so every insert,
move, remove and data change the models announce is checked too."""

import pytest
from PySide6.QtCore import QModelIndex, Qt

from disasm_gui.app.costtable import CostTableModel
from disasm_gui.app.matrixmodels import MATRIX_NAMES, MatrixModel
from disasm_gui.app.treemodel import ProductTreeModel
from disasm_gui.core.product.commands import (
    DeleteItems, DuplicateItem, MoveItem, RenameId, SetUnion, SetUnionCost, group_items, new_item,
)
from disasm_gui.core.product.hierarchy import build_hierarchy


def _edits(editor):
    """A run of edits of every structural kind, then their undo and redo."""
    p = editor.product
    steps = [
        new_item(p, "component", parent="drive_cage_asm"),
        new_item(p, "tool"),
        RenameId("hdd", "disk"),
        MoveItem("cmos_battery", None),
        DuplicateItem("cooler_asm"),
        group_items(p, ["ram1", "ram2"]),
        SetUnion("psu", "gpu", "contact", True, {"gripper": 1.0}),
        SetUnionCost("psu", "gpu", "contact", "gripper", 2.0),
        DeleteItems(["mobo_asm"]),
        DeleteItems(["gripper"]),
    ]
    done = 0
    for c in steps:
        if editor.push(c):
            done += 1
    for _ in range(done):
        editor.undo_stack.undo()
    for _ in range(done):
        editor.undo_stack.redo()
    return done


def _tree_as_lists(model, parent=QModelIndex()):
    out = []
    for r in range(model.rowCount(parent)):
        ix = model.index(r, 0, parent)
        out.append((ix.data(), _tree_as_lists(model, ix)))
    return out


def _expected_tree(product):
    """The tree worked out from the hierarchy, independently of the model."""
    h = build_hierarchy(product)

    def kids(parent):
        order = []
        for group in (product.subassemblies, product.components, product.fasteners):
            order += [it.id for it in group if h.parent[it.id] == parent]
        return [(i, kids(i) if i in h.members else []) for i in order]

    return [(product.name, kids(None)), ("Tools", [(t.id, []) for t in product.tools])]


@pytest.mark.parametrize("force_py", [True, False])
def test_tree_model(window, qtmodeltester, qtlog, force_py):
    model = ProductTreeModel(window.editor)
    qtmodeltester.check(model, force_py=force_py)
    resets = []
    model.modelReset.connect(lambda: resets.append(1))
    assert _tree_as_lists(model) == _expected_tree(window.editor.product)
    assert _edits(window.editor) == 10
    assert _tree_as_lists(model) == _expected_tree(window.editor.product)
    assert resets == []  # every change came as precise row signals
    assert not [r for r in qtlog.records if "FAIL" in r.message]


@pytest.mark.parametrize("name", MATRIX_NAMES)
def test_matrix_models(window, qtmodeltester, qtlog, name):
    model = MatrixModel(window.editor, name)
    qtmodeltester.check(model, force_py=True)
    qtmodeltester.check(MatrixModel(window.editor, name))
    _edits(window.editor)
    mx = window.document.matrices()
    arr = mx.C[model.tool] if name == "C" else getattr(mx, name)
    assert (model.rowCount(), model.columnCount()) == arr.shape
    assert not [r for r in qtlog.records if "FAIL" in r.message]


def test_cost_table_model(window, qtmodeltester, qtlog):
    for item in ("side_cover", "side_screw1", "psu"):
        model = CostTableModel(window.editor)
        model.set_item(item)
        qtmodeltester.check(model, force_py=True)
        _edits(window.editor)
        model.refresh()
    assert not [r for r in qtlog.records if "FAIL" in r.message]


def test_matrix_model_reads_the_arrays(window):
    model = window.matrix_models["F"]
    mx = window.document.matrices()
    for r in range(model.rowCount()):
        for c in range(model.columnCount()):
            assert model.index(r, c).data(Qt.EditRole) == int(mx.F[r, c])
    assert [model.headerData(c, Qt.Horizontal) for c in range(model.columnCount())] == mx.fasteners
