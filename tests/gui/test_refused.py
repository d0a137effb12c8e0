"""Input the core does not allow is refused with a message and never stored."""

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QStyleOptionViewItem

from disasm_gui.app.matrixmodels import REFUSED

from disasm_gui.core.product.productfile import product_to_dict


def snap(w):
    return product_to_dict(w.document.product)


def _commit_text(view, row_id, col_id, text):
    model = view.model()
    ix = model.index(model.row_ids().index(row_id), model.column_ids().index(col_id))
    delegate = view.itemDelegate()
    editor = delegate.createEditor(view.viewport(), QStyleOptionViewItem(), ix)
    editor.setText(text)
    delegate.setModelData(editor, model, ix)
    editor.deleteLater()
    return ix


@pytest.mark.parametrize(
    "matrix,row,col,text,message",
    [
        ("C_fasteners", "side_screw1", "screwdriver", "-2", ">= 0"),
        ("C_fasteners", "side_screw1", "screwdriver", "two", "not 'two'"),
        ("C_fasteners", "side_screw1", "screwdriver", "inf", "finite"),
        ("C", "side_cover", "chassis", "-1", ">= 0"),
        ("C", "side_cover", "cpu", "1.0", "no union between 'side_cover' and 'cpu'"),
        ("U_contact", "psu", "gpu", "2", "0 or 1"),
        ("U_closure", "psu", "gpu", "yes", "0 or 1"),
        # side_cover closes motherboard, which closes io_shield: io_shield closing side_cover is a cycle
        ("U_closure", "io_shield", "side_cover", "1", "cycle"),
        # gpu_screw fastens gpu, which is not inside the drive cage
        ("A_fasteners", "gpu_screw", "drive_cage_asm", "1", "not inside 'drive_cage_asm'"),
    ],
)
def test_refused_cell_input(window, prompter, matrix, row, col, text, message):
    """Shown in place: the cell is marked with the reason (background, tooltip) and the
    status line says it; no message box; nothing stored."""
    before = snap(window)
    view = window.matrix_views[matrix]
    ix = view.model().index(view.model().row_ids().index(row), view.model().column_ids().index(col))
    shown, background = ix.data(), ix.data(Qt.BackgroundRole)
    _commit_text(view, row, col, text)
    assert not prompter.warnings  # no modal box
    assert message in window.messages[-1]
    assert message in window.statusBar().currentMessage()
    assert ix.data(Qt.BackgroundRole) == REFUSED != background
    assert message in ix.data(Qt.ToolTipRole) and ix.data(Qt.ToolTipRole).startswith("Refused: ")
    assert view.model().refused_message(ix.row(), ix.column()) == window.messages[-1]
    assert snap(window) == before
    assert ix.data() == shown
    assert not window.act_undo.isEnabled() and not window.isWindowModified()


def test_refused_mark_goes_with_the_next_edit(window, prompter):
    model = window.matrix_models["C_fasteners"]
    ix = model.index(0, 0)
    assert not model.setData(ix, "-1")
    assert ix.data(Qt.BackgroundRole) == REFUSED
    other = window.matrix_models["U_contact"]
    assert other.toggle(other.index(0, 3))  # any accepted edit: the mark is gone
    assert ix.data(Qt.BackgroundRole) != REFUSED and "Refused" not in ix.data(Qt.ToolTipRole)
    assert model.refused_message(0, 0) is None and not prompter.warnings


def test_model_setdata_refuses_too(window, prompter):
    """Programmatic setData goes through the same checks as the delegate."""
    model = window.matrix_models["C_fasteners"]
    before = snap(window)
    assert not model.setData(model.index(0, 0), "-1")
    assert ">= 0" in model.refused_message(0, 0)
    assert not model.setData(model.index(0, 0), "abc")
    assert "'abc'" in model.refused_message(0, 0)
    assert not prompter.warnings and snap(window) == before
    assert "'abc'" in window.statusBar().currentMessage()


def _cell(model, row_id, col_id):
    return model.index(model.row_ids().index(row_id), model.column_ids().index(col_id))


def test_zero_cost_means_the_tool_cannot_and_says_so(window, prompter):
    """0 in a cost cell takes the tool away from the union (as the editor's tooltip says)
    and the status line says so, naming the tools that still can."""
    p = window.document.product
    model = window.matrix_models["C"]
    model.set_tool("gripper")
    u = next(u for u in p.unions if set(u.between) == {"side_cover", "chassis"})
    assert "gripper" in u.costs
    others = sorted(t for t in u.costs if t != "gripper")
    ix = _cell(model, "side_cover", "chassis")
    assert model.setData(ix, "0")
    assert "gripper" not in u.costs and ix.data() == ""
    said = window.statusBar().currentMessage()
    assert said == window.messages[-1] and "gripper can no longer separate side_cover–chassis" in said
    assert (f"still possible with {', '.join(others)}" if others else "no tool can separate it now") in said
    assert not prompter.warnings
    # again: nothing to remove, and it says the tool already cannot
    assert not model.setData(ix, "0")
    assert "gripper already cannot separate side_cover–chassis" in window.statusBar().currentMessage()
    window.act_undo.trigger()
    assert "gripper" in u.costs


def test_zero_fastener_cost_says_so(window, prompter):
    p = window.document.product
    model = window.matrix_models["C_fasteners"]
    f = next(f for f in p.fasteners if len(f.costs) == 1)
    (tool,) = f.costs
    assert model.setData(_cell(model, f.id, tool), "")
    assert f.costs == {}
    assert (f"Cost 0: {tool} can no longer remove {f.id} (no tool can remove it now)"
            == window.statusBar().currentMessage())


def test_read_only_cells(window):
    u = window.matrix_models["U"]
    assert not u.flags(u.index(0, 1)) & u.flags(u.index(0, 1)).ItemIsEditable
    closure = window.matrix_models["U_closure"]
    assert not closure.flags(closure.index(2, 2)) & closure.flags(closure.index(2, 2)).ItemIsEditable
    assert not u.setData(u.index(0, 1), 1)


def test_inspector_refusals_restore_the_fields(window, prompter):
    window.select("psu")
    ins = window.inspector
    before = snap(window)
    ins.id_edit.setText("gpu")
    ins._commit_id()
    assert "already used" in prompter.warnings[-1]
    assert ins.id_edit.text() == "psu" and snap(window) == before
    ins.id_edit.setText("not valid")
    ins._commit_id()
    assert "not a valid id" in prompter.warnings[-1] and ins.id_edit.text() == "psu"
    window.select("side_screw1")
    warned = len(prompter.warnings)
    ix = ins.costs.index(0, 0)
    assert not ins.costs.setData(ix, "-3")  # a cost cell: shown in place, no box
    assert len(prompter.warnings) == warned and snap(window) == before
    assert ">= 0" in ins.costs.refused_message(0, 0) and ">= 0" in window.statusBar().currentMessage()
    assert ix.data(Qt.BackgroundRole) == REFUSED and ix.data(Qt.ToolTipRole).startswith("Refused: ")


def test_tree_rename_refused(window, prompter):
    before = snap(window)
    ix = window.tree_model.index_for_id("hdd")
    assert not window.tree_model.setData(ix, "cage")
    assert "already used" in prompter.warnings[-1]
    assert ix.data() == "hdd" and snap(window) == before
