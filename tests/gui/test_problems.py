"""A product file with problems opens, to be fixed in the app: the Problems panel lists
each problem with its place, follows every edit, takes the user to the item and field;
planning and servo wait for a valid product; a file that is no product at all is not
opened and the window keeps what it showed."""

from __future__ import annotations

import pytest
from PySide6.QtCore import Qt

from disasm_gui.app.problemspanel import ProblemsModel, problem_target
from disasm_gui.core.document import Document
from disasm_gui.core.product import commands as cmd
from disasm_gui.core.product.paths import products_dir
from disasm_gui.core.product.productfile import product_to_dict
from disasm_gui.core.product.validation import validate_product

MINIMAL = products_dir() / "minimal.yaml"


def broken_minimal(tmp_path, name="bad.yaml"):
    """minimal.yaml with four problems an editor can fix: a negative standoff, a negative
    union cost, a closure cycle and a misspelt key (the last is the file's only)."""
    text = MINIMAL.read_text()
    text = text.replace("standoff: 0.25}", "standoff: -0.25}")
    text = text.replace("{gripper: 0.5}", "{gripper: -0.5}")
    text = text.replace("  - {between: [cover, chassis], kind: contact, costs: {gripper: 1.0}}",
                        "  - {between: [cover, chassis], kind: contact, costs: {gripper: 1.0}}\n"
                        "  - {between: [board, cover], kind: closure}")
    text = text.replace("    name: Board\n", "    name: Board\n    colour: green\n")
    path = tmp_path / name
    path.write_text(text)
    return path, text


def messages(window):
    return [p.message for p in window.problems_panel.model.problems()]


def test_opens_with_its_problems_listed_where_they_are(make_window, tmp_path, prompter):
    path, text = broken_minimal(tmp_path)
    w = make_window()
    assert w.open_path(path, ask=False)
    assert not prompter.problem_reports and not prompter.warnings  # no dialog
    assert w.document.path == str(path) and "bad.yaml" in w.windowTitle()
    assert w.document.product.component_ids() == ["cover", "board", "chassis"]
    problems = w.problems_panel.model.problems()
    lines = text.splitlines()
    by_path = {p.path: p for p in problems}
    assert set(by_path) == {"tools[0].standoff", "unions[2].costs.gripper", "unions[2]", "components[1].colour"}
    assert "-0.25" in lines[by_path["tools[0].standoff"].line - 1]
    assert "-0.5" in lines[by_path["unions[2].costs.gripper"].line - 1]
    assert "colour" in lines[by_path["components[1].colour"].line - 1]
    assert all(p.file == str(path) for p in problems)
    assert "3 problems" in w.problems_panel.header.text() and "1 in the file" in w.problems_panel.header.text()
    assert w.problems_dock.isVisible()
    assert "4 problems" in w.statusBar().currentMessage()
    # the Item column names the item each problem is about
    model = w.problems_panel.model
    items = {model.problems()[r].path: model.index(r, 0).data() for r in range(model.rowCount())}
    assert items["tools[0].standoff"] == "screwdriver" and items["components[1].colour"] == "board"
    assert items["unions[2].costs.gripper"] == "cover"


def test_each_edit_revalidates_until_it_is_valid(make_window, tmp_path):
    path, _text = broken_minimal(tmp_path)
    w = make_window(path)
    doc = w.document
    assert not doc.valid
    assert w.editor.push(cmd.SetToolField("screwdriver", "standoff", 0.25))
    assert not any("standoff" in m for m in messages(w)) and len(messages(w)) == 3
    w.act_undo.trigger()  # the problem comes back with the undo
    assert any("standoff" in m for m in messages(w))
    w.act_redo.trigger()
    # the cost, as a user would: two closures join cover and board, so C^gripper refuses
    # (in place) and the inspector's cost table of cover takes it
    c = w.matrix_models["C"]
    c.set_tool("gripper")
    ix = c.index(c.row_ids().index("cover"), c.column_ids().index("board"))
    assert not c.setData(ix, "0.5") and "several unions" in c.refused_message(ix.row(), ix.column())
    w.select("cover")
    costs = w.inspector.costs
    row = [costs.headerData(r, Qt.Vertical) for r in range(costs.rowCount())].index("closes board")
    col = [costs.headerData(k, Qt.Horizontal) for k in range(costs.columnCount())].index("gripper")
    assert costs.setData(costs.index(row, col), "0.5")
    assert not any("-0.5" in m for m in messages(w))
    # an edit that adds a problem is still refused (in place): chassis closing cover makes a cycle
    closure = w.matrix_models["U_closure"]
    ix = closure.index(closure.row_ids().index("chassis"), closure.column_ids().index("board"))
    assert w.editor.push(cmd.SetUnion("board", "chassis", "closure", True))
    assert not closure.setData(ix, 1) and "cycle" in closure.refused_message(ix.row(), ix.column())
    w.act_undo.trigger()
    # the cycle: give the new closure a route (the route column of the cost table)
    assert w.editor.push(cmd.SetUnionRoute("board", "cover", "top"))
    assert [p.path for p in w.problems_panel.model.problems()] == ["components[1].colour"]
    # the misspelt key is the file's: the product cannot hold it, so it does not stop
    # planning, and a save (an edit of the file) keeps it, still located
    assert doc.valid and doc.file_problems and not doc.product_problems()
    assert "(in the file)" in w.problems_panel.model.index(0, 2).data()
    assert "do not stop planning" in w.problems_panel.header.text()
    assert w.save()
    [kept] = w.problems_panel.model.problems()
    assert kept.path == "components[1].colour" and "colour" in path.read_text().splitlines()[kept.line - 1]
    again, problems = Document.read(path)  # the saved file: the product as fixed, the key as it was
    assert product_to_dict(again.product) == product_to_dict(doc.product)
    assert [p.path for p in problems] == ["components[1].colour"]


def test_a_save_that_fixes_the_file_clears_its_problems(make_window, tmp_path):
    """A value the product could not read (text for a number) took its default; a save
    writes the product's value, and the panel, reading the saved file back, is empty."""
    text = MINIMAL.read_text().replace("change_cost: 2.0}", "change_cost: two}")
    path = tmp_path / "typed.yaml"
    path.write_text(text)
    w = make_window(path)
    assert [p.path for p in w.document.file_problems] == ["tools[1].change_cost"]
    assert w.editor.push(cmd.SetToolField("gripper", "change_cost", 2.5))
    assert w.save()
    assert w.document.problems() == [] and w.problems_panel.model.rowCount() == 0
    assert Document.read(path)[1] == []


def test_clicking_a_problem_selects_the_item_and_the_field(make_window, tmp_path, qtbot):
    path, _text = broken_minimal(tmp_path)
    w = make_window(path)
    w.activateWindow()
    panel = w.problems_panel
    model = panel.model
    chosen = []
    panel.problemChosen.connect(lambda item, field: chosen.append((item, field)))
    row = [p.path for p in model.problems()].index("tools[0].standoff")
    panel._on_clicked(model.index(row, 1))
    assert chosen[-1] == ("screwdriver", "standoff")
    assert w.inspector.item_id == "screwdriver" and w.current_id() == "screwdriver"
    assert w.tree_model.id_at(w.tree.currentIndex()) == "screwdriver"
    qtbot.waitUntil(lambda: w.inspector.standoff.hasFocus(), timeout=2000)
    # a union's cost: the component listing it, its row and the tool's column in the cost table
    row = [p.path for p in model.problems()].index("unions[2].costs.gripper")
    panel._on_clicked(model.index(row, 0))
    assert w.inspector.item_id == "cover"
    ix = w.inspector.cost_view.currentIndex()
    costs = w.inspector.costs
    assert costs.headerData(ix.row(), Qt.Vertical) == "closes board"
    assert costs.headerData(ix.column(), Qt.Horizontal) == "gripper"
    qtbot.waitUntil(lambda: w.inspector.cost_view.hasFocus(), timeout=2000)


def test_planning_and_servo_wait_for_a_valid_product(make_window, tmp_path):
    path, _text = broken_minimal(tmp_path)
    w = make_window(path, plan_panels=True, servo_costs=True)
    view = w.plan_panels.view
    assert view.run("board") is None  # nothing started
    assert not view.busy()
    assert w.servo_state == "blocked" and "problems" in w.status_label.text()
    w.worker.wait(60)  # the empty document's job, started before the file was opened, is cancelled
    assert w.servo_state == "blocked" and w.document.servo_table == {}
    assert view.controller.load_trajectory("board", "gripper") is None
    # fixed (the misspelt key, the file's, does not count): both start again
    w.editor.push(cmd.Macro("fix", [cmd.SetToolField("screwdriver", "standoff", 0.25),
                                     cmd.SetUnionCost("cover", "board", "closure", "gripper", 0.5),
                                     cmd.SetUnionRoute("board", "cover", "top")]))
    assert w.document.file_problems and w.document.valid
    assert w.servo_state == "computing"
    task = view.run("board")
    assert task is not None
    w.worker.wait(60)
    view.controller.worker.wait(60)
    w.close()


def test_status_line_says_why_planning_waits(make_window, tmp_path):
    path, _text = broken_minimal(tmp_path)
    w = make_window(path, plan_panels=True)
    seen = []
    w.plan_panels.view.controller.status.connect(seen.append)
    w.plan_panels.view.run("board")
    assert seen and "3 problems" in seen[-1] and "valid product" in seen[-1]


@pytest.mark.parametrize("text,where", [
    ("format: disasm-product/1\ntools: [\n  - {id: a\n", 2),  # YAML syntax error
    ("- just\n- a list\n", 1),  # not a mapping
])
def test_a_file_that_is_no_product_is_not_opened(make_window, tmp_path, prompter, text, where):
    bad = tmp_path / "broken.yaml"
    bad.write_text(text)
    w = make_window(MINIMAL)
    before = product_to_dict(w.document.product)
    assert not w.open_path(bad, ask=False)
    assert product_to_dict(w.document.product) == before and w.document.path == str(MINIMAL)
    panel = w.problems_panel
    bad_rows = panel.model.unreadable()
    assert bad_rows and all(p.file == str(bad) for p in bad_rows)
    assert any(p.line is not None and p.line >= where for p in bad_rows)
    assert "broken.yaml could not be opened" in panel.header.text()
    assert "Cannot open" in w.statusBar().currentMessage()
    assert w.problems_dock.isVisible() and not prompter.problem_reports
    # opening another file clears them
    assert w.open_path(MINIMAL, ask=False)
    assert panel.model.unreadable() == [] and panel.model.rowCount() == 0


def test_a_missing_file_is_said_not_raised(make_window, tmp_path):
    w = make_window(MINIMAL)
    assert not w.open_path(tmp_path / "nowhere.yaml", ask=False)
    assert w.problems_panel.model.unreadable()


def test_problems_model(make_window, tmp_path, qtmodeltester):
    path, _text = broken_minimal(tmp_path)
    w = make_window(path)
    model = ProblemsModel(w.editor)
    qtmodeltester.check(model, force_py=True)  # checks it now and on every change that follows
    w.editor.push(cmd.SetToolField("screwdriver", "standoff", 0.25))
    assert model.rowCount() == 3
    model.set_unreadable(Document.read(tmp_path / "nowhere.yaml")[1])
    assert model.rowCount() == 4
    w.act_undo.trigger()
    assert model.rowCount() == 5


def test_problem_targets():
    p = Document.open(MINIMAL).product
    assert problem_target(p, "tools[1].change_cost") == ("gripper", "change_cost")
    assert problem_target(p, "components[2].pose.xyz") == ("chassis", "pose")
    assert problem_target(p, "fasteners[0].fastens[1]") == ("s1", "fastens")
    item, field = problem_target(p, "unions[2].costs.screwdriver")
    assert item == "board" and field == ("union", p.unions[2], "screwdriver")
    assert problem_target(p, "camera.fx") == (None, ("camera", "fx"))
    assert problem_target(p, "planner.initial_tool") == (None, ("planner", "initial_tool"))
    assert problem_target(p, "components[9].id") == (None, None)
    assert problem_target(p, "format") == (None, None)


def test_document_read_keeps_a_product_with_problems(tmp_path):
    path, _text = broken_minimal(tmp_path)
    doc, problems = Document.read(path)
    assert doc is not None and len(problems) == 4
    assert sorted(doc.problems(), key=str) == sorted(problems, key=str)  # the same, located
    assert doc.stack.problems() == validate_product(doc.product, base_dir=str(tmp_path))
    assert [p.path for p in doc.file_problems] == ["components[1].colour"]


def test_an_autosave_with_problems_recovers_with_them(make_window, tmp_path, prompter, orphan):
    """A product being fixed is autosaved with its problems; after a crash it comes back
    with them (not set aside as unreadable: that would lose the work)."""
    from disasm_gui.app.main import offer_recovery
    from disasm_gui.app.recovery import RecoveryStore

    path, _text = broken_minimal(tmp_path)
    doc, _problems = Document.read(path)
    doc.push(cmd.SetName("board", "Main board"))  # the work to keep
    store = RecoveryStore(tmp_path / "rec")
    store.write(doc.product, str(path))
    orphan(store)
    w = make_window(None, recovery=None)
    assert offer_recovery(w, store)
    assert not prompter.problem_reports
    assert w.document.product.component("board").name == "Main board"
    assert w.document.path == str(path) and w.isWindowModified()
    assert {p.path for p in w.problems_panel.model.problems()} == {
        "tools[0].standoff", "unions[2].costs.gripper", "unions[2]"}  # the misspelt key was not kept
    assert w.problems_dock.isVisible()


BASE = MINIMAL.read_text()
BROKEN = {
    "unknown component in a union": BASE.replace("between: [cover, chassis]", "between: [cover, ghost]"),
    "repeated component id": BASE.replace("  - id: board\n", "  - id: cover\n"),
    "hierarchy cycle": BASE + "subassemblies:\n  - {id: m1, members: [m2, cover]}\n  - {id: m2, members: [m1]}\n",
    "unknown member": BASE + "subassemblies:\n  - {id: m1, members: [ghost, cover]}\n",
    "union on one component": BASE.replace("between: [cover, chassis]", "between: [cover, cover]"),
    "empty id": BASE.replace("  - id: board\n", "  - id: ''\n"),
    "unknown tool in costs": BASE.replace("costs: {gripper: 1.0}", "costs: {hammer: 1.0}"),
    "repeated tool id": BASE.replace("{id: gripper,", "{id: screwdriver,"),
    "union of three": BASE.replace("between: [cover, chassis]", "between: [cover, chassis, board]"),
    "member of two": BASE + "subassemblies:\n  - {id: m1, members: [cover]}\n  - {id: m2, members: [cover, board]}\n",
    "unknown robot": BASE + "robot: {urdf: nosuchrobot}\n",
}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_every_view_copes_with_a_product_with_problems(make_window, tmp_path, name):
    """Opened with every panel: the tables, the tree, the inspector and the plan view show
    it (an exception in any Qt callback fails the test), the problems are listed, and it
    can still be edited."""
    path = tmp_path / "broken.yaml"
    path.write_text(BROKEN[name])
    w = make_window(plan_panels=True)
    assert w.open_path(path, ask=False)
    problems = w.document.problems()
    assert problems and w.problems_panel.model.rowCount() == len(problems)
    for view in w.matrix_views.values():
        w.tabs.setCurrentWidget(view.parentWidget())
        view.grab()
    w.tree.expandAll()
    w.tree.grab()
    for item in w.document.product.all_ids():
        w.select(item)
    assert w.plan_panels.view.run(None) is None
    before = len(w.document.product.tools)
    assert w.add_item("tool") is not None and len(w.document.product.tools) == before + 1
    assert w.problems_panel.model.rowCount() == len(w.document.problems())
    w.plan_panels.view.controller.worker.wait(30)
    w.worker.wait(30)


def test_a_hierarchy_cycle_is_mended_in_the_inspector(make_window, tmp_path):
    path = tmp_path / "cycle.yaml"
    path.write_text(BROKEN["hierarchy cycle"])
    w = make_window(path)
    assert any("cycle" in p.message for p in w.document.problems())
    w.select("m1")
    combo = w.inspector.parent_combo
    assert combo.currentData() == "m2"  # as it is
    combo.setCurrentIndex(combo.findData(None))
    combo.activated.emit(combo.currentIndex())  # m2 would be empty: refused, in the status line
    assert not w.document.valid and "empty" in w.messages[-1]
    w.select("m2")  # m2 out of m1 instead: m2 ⊃ m1 ⊃ cover
    combo.setCurrentIndex(combo.findData(None))
    combo.activated.emit(combo.currentIndex())
    assert w.document.valid and w.problems_panel.model.rowCount() == 0
    m1 = w.tree_model.index_for_id("m1")
    assert w.tree_model.id_at(w.tree_model.parent(m1)) == "m2"
