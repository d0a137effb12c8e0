"""Edit › Add union…: both ends, contact or closure, route, costs per tool, in one undo step."""

from PySide6.QtWidgets import QDialog

from disasm_gui.app.uniondialog import UnionDialog, union_command
from disasm_gui.core.product.commands import find_union
from disasm_gui.core.product.paths import products_dir

MINIMAL = products_dir() / "minimal.yaml"


def test_union_command_refuses_what_cannot_be_a_union(minimal_window):
    p = minimal_window.document.product
    ids = p.component_ids()
    a, b = next((x, y) for x in ids for y in ids if x != y and find_union(p, x, y, "closure") is None)
    assert union_command(p, a, a, "contact", "", {})[1].startswith("a union joins two different components")
    existing = p.unions[0]
    assert "already" in union_command(p, *existing.between, existing.kind, "", {})[1]
    command, why = union_command(p, a, b, "closure", "r1", {p.tool_ids()[0]: "abc"})
    assert command is None and "cost with" in why and "'abc'" in why


def test_the_dialog_adds_a_closure_with_route_and_costs(minimal_window, prompter, qtbot):
    w = minimal_window
    p = w.document.product
    ids = p.component_ids()
    a, b = next((x, y) for x in ids for y in ids if x != y and find_union(p, x, y, "closure") is None)
    tools = p.tool_ids()
    seen = {}

    def answer(product, first, second):
        d = UnionDialog(product, first, second, w)
        qtbot.addWidget(d)
        seen["first"] = first
        d.set_values(a, b, "closure", "left", {tools[0]: "2.5", tools[-1]: "0"})
        d.accept()
        assert d.result() == QDialog.Accepted
        return d.command

    prompter.union_answer = answer
    w.select(a)
    n = len(p.unions)
    w.act_add_union.trigger()
    assert seen["first"] == a  # the current component is the first end
    u = find_union(w.document.product, a, b, "closure")
    assert u is not None and u.route == "left" and u.costs == {tools[0]: 2.5}  # 0: that tool cannot
    assert len(w.document.product.unions) == n + 1
    w.act_undo.trigger()  # one step
    assert find_union(w.document.product, a, b, "closure") is None


def test_a_bad_cost_keeps_the_dialog_open_with_the_reason(minimal_window, qtbot):
    p = minimal_window.document.product
    d = UnionDialog(p)
    qtbot.addWidget(d)
    ids = p.component_ids()
    d.set_values(ids[0], ids[0])
    d.accept()
    assert d.command is None and "two different components" in d.problem.text()


def test_an_empty_u_cell_says_how_to_add_a_union(minimal_window):
    model = minimal_window.matrix_models["U_contact"]
    p = minimal_window.document.product
    for r in range(model.rowCount()):
        for c in range(model.columnCount()):
            if r != c and not model.index(r, c).data():
                tip = model.index(r, c).data(3)  # Qt.ToolTipRole
                assert "double-click" in tip and "Add union" in tip
                return
    raise AssertionError(f"no empty cell in {p.name}'s U_contact")
