"""Input the core does not allow is refused with a message and never stored."""

import pytest
from PySide6.QtWidgets import QStyleOptionViewItem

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
    before = snap(window)
    shown = None
    view = window.matrix_views[matrix]
    ix = view.model().index(view.model().row_ids().index(row), view.model().column_ids().index(col))
    shown = ix.data()
    _commit_text(view, row, col, text)
    assert prompter.warnings and message in prompter.warnings[-1]
    assert window.messages[-1] == prompter.warnings[-1]
    assert message in window.statusBar().currentMessage()
    assert snap(window) == before
    assert ix.data() == shown
    assert not window.act_undo.isEnabled() and not window.isWindowModified()


def test_model_setdata_refuses_too(window, prompter):
    """Programmatic setData goes through the same checks as the delegate."""
    model = window.matrix_models["C_fasteners"]
    before = snap(window)
    assert not model.setData(model.index(0, 0), "-1")
    assert not model.setData(model.index(0, 0), "abc")
    assert len(prompter.warnings) == 2 and snap(window) == before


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
    assert not ins.costs.setData(ins.costs.index(0, 0), "-3")
    assert ">= 0" in prompter.warnings[-1] and snap(window) == before


def test_tree_rename_refused(window, prompter):
    before = snap(window)
    ix = window.tree_model.index_for_id("hdd")
    assert not window.tree_model.setData(ix, "cage")
    assert "already used" in prompter.warnings[-1]
    assert ix.data() == "hdd" and snap(window) == before
