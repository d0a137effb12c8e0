"""Views that stay true to the document: the C^t tab after opening another product, graph
edges while editing, stale and failed plans, shared plan actions, the servo Item choice,
the trajectory JSON as the CLI writes it, the plan target and time limit defaults."""

import numpy as np

from disasm_gui import cli
from disasm_gui.core.product.commands import SetFastenerCost, SetUnion, find_union
from disasm_gui.core.product.paths import products_dir

DESKTOP = products_dir() / "desktop_pc.yaml"
PUMP = products_dir() / "gear_pump.yaml"


def test_the_c_tab_shows_the_tool_its_choice_says_after_opening_another_product(make_window):
    w = make_window(DESKTOP)
    w.tool_combo.setCurrentIndex(w.tool_combo.findData("gripper"))
    assert w.matrix_models["C"].tool == "gripper"
    assert w.open_path(PUMP, ask=False)
    model = w.matrix_models["C"]
    shown = w.tool_combo.currentData()
    assert shown == model.tool
    expected = w.document.matrices().C[shown]  # the core's C^t of the tool the combo names
    cells = np.array([[float(model.index(r, c).data() or 0) for c in range(model.columnCount())]
                      for r in range(model.rowCount())])
    assert np.allclose(cells, expected, atol=5e-3)


def plan_window(make_window, qtbot, target="ram1"):
    w = make_window(DESKTOP, plan_panels=True)
    view = w.plan_panels.view
    view.bar.servo_check.setChecked(False)
    w.tabs.setCurrentWidget(view)
    if target is not None:
        with qtbot.waitSignal(view.planned, timeout=30000):
            view.run(target)
    return w, view


def test_the_graph_draws_a_union_added_while_editing(make_window, qtbot):
    w, view = plan_window(make_window, qtbot, target=None)
    graph = view.graph
    p = w.document.product
    a, b = next((x.id, y.id) for x in p.components for y in p.components
                if x.id < y.id and not find_union(p, x.id, y.id, "contact") and not find_union(p, y.id, x.id, "contact"))
    before = len(graph.contact_item.getData()[0])
    assert w.editor.push(SetUnion(a, b, "contact", True))
    qtbot.wait(20)
    assert len(graph.contact_item.getData()[0]) == before + 2  # one more segment
    w.act_undo.trigger()
    assert len(graph.contact_item.getData()[0]) == before


def test_an_edit_marks_the_plan_stale_until_replanned(make_window, qtbot):
    w, view = plan_window(make_window, qtbot)
    pane = view.panes["optimal"]
    assert pane.stale == "" and not pane.banner.isVisibleTo(pane)
    view.bar.live_check.setChecked(False)
    f = w.document.product.fasteners[0]
    tool = next(iter(f.costs))
    assert w.editor.push(SetFastenerCost(f.id, tool, f.costs[tool] + 1.0))
    assert "Stale" in pane.stale and pane.banner.isVisibleTo(pane) and "stale" in pane.title.text()
    assert "Press Plan" in pane.banner.text()
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.act_plan.trigger()
    assert pane.stale == "" and not pane.banner.isVisibleTo(pane)


def test_a_failed_replan_marks_the_plan_and_says_why(make_window, qtbot):
    w, view = plan_window(make_window, qtbot)
    view.select_step("optimal", 3)  # separate top_panel -> ram1 with the gripper: no alternative
    task = view.mark_failed("tool")
    view.controller.worker.wait(30)
    qtbot.waitUntil(lambda: task.outcome is not None)
    pane = view.panes["optimal"]
    assert "cannot be extracted any more" in pane.stale and "cannot be carried out" in pane.stale
    assert "Step 4 failed (gripper broke)" in pane.stale
    assert "cannot be extracted any more:" in view.status.text()  # the reasons, in the status line
    assert pane.banner.isVisibleTo(pane) and view.status.wordWrap()


def test_the_status_says_when_planning_failed(make_window, qtbot):
    w = make_window(DESKTOP, plan_panels=True)
    view = w.plan_panels.view
    view.bar.servo_check.setChecked(False)
    for f in w.document.product.fasteners:  # no screw can be undone: the shell stays shut
        if f.id.startswith(("side_screw", "top_screw")):
            f.costs = {}
    view.set_planners(("optimal",))
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.run("ram1")
    assert view.status.text().startswith("Planning ram1 failed: ram1 cannot be extracted")
    assert "Planned" not in view.status.text()
    view.set_planners(("optimal", "paper"))  # the paper's planner finds its (infeasible) plan: said so
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.run("ram1")
    assert view.status.text().startswith("Planned ram1") and "The optimal planner failed: ram1 cannot" in \
        view.status.text()


def test_menu_and_panel_share_one_action_per_command(make_window, qtbot):
    w, view = plan_window(make_window, qtbot)
    menu = w.plan_menu.actions()
    for act, button in ((view.act_plan, view.bar.plan_button), (view.act_cancel, view.bar.cancel_button),
                        (view.act_undo_replan, view.undo_replan_button), (view.act_export, view.export_button)):
        assert act in menu and button.defaultAction() is act
        assert button.isEnabled() == act.isEnabled()
    assert not view.act_cancel.isEnabled()  # nothing runs
    assert not view.act_undo_replan.isEnabled()  # nothing replanned
    assert view.act_export.isEnabled()


def test_the_servo_item_follows_the_selection(make_window, qtbot):
    w = make_window(DESKTOP, plan_panels=True)
    servo = w.plan_panels.servo
    posed = [c.id for c in w.document.product.components if c.pose is not None]
    for item in posed[1:3]:
        w.select(item)
        assert servo.item_combo.currentData() == item
    qtbot.waitUntil(lambda: servo.traj is not None and servo.traj.item == posed[2], timeout=30000)


def test_the_trajectory_json_is_what_the_cli_writes(make_window, qtbot, tmp_path):
    w = make_window(DESKTOP, plan_panels=True)
    view, servo = w.plan_panels.view, w.plan_panels.servo
    view.show_trajectory("side_cover", "screwdriver")
    qtbot.waitUntil(lambda: servo.traj is not None, timeout=30000)
    assert servo.act_export_json.isEnabled()
    ours, theirs = tmp_path / "gui.json", tmp_path / "cli.json"
    servo.ask_path = lambda *_a: str(ours)
    assert servo.export_json_dialog() == str(ours)
    assert cli.main(["servo", str(DESKTOP), "--item", "side_cover", "--tool", "screwdriver",
                     "--json", str(theirs)]) == 0
    assert ours.read_bytes() == theirs.read_bytes()


def test_the_plan_target_defaults_to_the_selection(make_window):
    w = make_window(DESKTOP, plan_panels=True)
    view = w.plan_panels.view
    w.select("gpu")
    assert view.bar.target() == "gpu"
    w.select("top_screw1")  # a fastener is no target: the target stays
    assert view.bar.target() == "gpu"


def test_the_time_limit_default_is_the_clis(make_window):
    w = make_window(DESKTOP, plan_panels=True)
    args = cli.build_parser().parse_args(["plan", str(DESKTOP), "--target", "ram1"])
    assert w.plan_panels.view.bar.time_limit.value() == args.time_limit
