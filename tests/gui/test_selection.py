"""Adding an item selects it alone; deleting asks first when more than the one item goes."""

from PySide6.QtCore import QItemSelectionModel, Qt
from PySide6.QtTest import QTest

from disasm_gui.app.itemediting import deletion_effects
from disasm_gui.core.product.paths import products_dir

MINIMAL = products_dir() / "minimal.yaml"
DESKTOP = products_dir() / "desktop_pc.yaml"


def click_in_tree(window, item_id, extend=False):
    ix = window.tree_model.index_for_id(item_id)
    flags = (QItemSelectionModel.Select if extend else QItemSelectionModel.ClearAndSelect) | QItemSelectionModel.Rows
    window.tree.selectionModel().setCurrentIndex(ix, flags)


def test_adding_a_tool_selects_only_the_new_tool(minimal_window, prompter):
    w = minimal_window
    click_in_tree(w, "cover")
    assert w.selected_ids() == ["cover"]
    # as from its shortcut Ctrl+Shift+T: the modifiers are still down when the tree selects
    QTest.keyPress(w.tree, Qt.Key_T, Qt.ControlModifier | Qt.ShiftModifier)
    w.act_add_tool.trigger()
    QTest.keyRelease(w.tree, Qt.Key_T, Qt.ControlModifier | Qt.ShiftModifier)
    new = w.document.product.tools[-1].id
    assert w.selected_ids() == [new]
    w.act_delete.trigger()  # deletes the new tool alone, without a question (it takes nothing with it)
    assert prompter.confirmations == []
    assert w.document.product.kind_of("cover") == "component" and w.document.product.kind_of(new) is None


def test_deleting_two_items_asks_and_cancel_keeps_them(window, prompter):
    click_in_tree(window, "gpu")
    click_in_tree(window, "psu", extend=True)
    assert sorted(window.selected_ids()) == ["gpu", "psu"]
    prompter.confirm_answers = [False]
    window.act_delete.trigger()
    assert len(prompter.confirmations) == 1
    text = prompter.confirmations[0][1]
    assert "component gpu" in text and "component psu" in text
    p = window.document.product
    assert p.kind_of("gpu") == "component" and p.kind_of("psu") == "component"
    window.act_delete.trigger()  # now answered yes
    assert window.document.product.kind_of("gpu") is None and window.document.product.kind_of("psu") is None


def test_deleting_a_component_with_unions_says_which_go(window, prompter):
    p = window.document.product
    unions = [u for u in p.unions if "side_cover" in u.between]
    fasteners = [f.id for f in p.fasteners if "side_cover" in f.fastens]
    assert unions and fasteners
    click_in_tree(window, "side_cover")
    prompter.confirm_answers = [False]
    window.act_delete.trigger()
    text = prompter.confirmations[0][1]
    assert f"{len(unions)} union" in text
    for f in fasteners:
        assert f"{f} no longer fastens side_cover" in text
    assert window.document.product.kind_of("side_cover") == "component"


def test_deletion_effects_list_a_subassemblys_members(window):
    p = window.document.product
    sub = next(s for s in p.subassemblies if s.members)
    lines, ask = deletion_effects(p, [sub.id])
    assert ask and all(m in lines[0] for m in sub.members)
    lone = p.tools[0].id
    p_costs = sum(lone in u.costs for u in p.unions) + sum(lone in f.costs for f in p.fasteners)
    lines, ask = deletion_effects(p, [lone])
    assert ask == (p_costs > 0) and (f"in {p_costs} union" in lines[-1] if p_costs else len(lines) == 1)
