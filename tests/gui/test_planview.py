"""The plan view: plans in the background match the core planners, cancel, replan, export, live."""

import json
import math

import jsonschema
import numpy as np
import pytest

from disasm_gui.app import planjobs as pv
from disasm_gui.app.planjobs import failure_prefix
from disasm_gui.app.planview import PlanView
from disasm_gui.app.servopanel import ServoPanel
from disasm_gui.app.undo import Editor
from disasm_gui.core.servo import servo as core_servo
from disasm_gui.core.servo import tasks as servo_tasks
from disasm_gui.core.product.commands import SetFastenerCost, SetPose
from disasm_gui.core.servo.costs import planning_tables_for
from disasm_gui.core.document import Document
from disasm_gui.core.product.generate import generate_product
from disasm_gui.core.product.model import Pose
from disasm_gui.core.planning.paper_planner import plan_paper
from disasm_gui.core.product.paths import products_dir, schemas_dir
from disasm_gui.core.planning.plan import PlanState, plan_to_json, state_after
from disasm_gui.core.planning.planner import plan_optimal, relevant_pairs
from disasm_gui.core.loading import load_product
from disasm_gui.core.planning.rules import UnreachableTarget

DESKTOP = products_dir() / "desktop_pc.yaml"


@pytest.fixture
def make_view(qtbot):
    made = []

    def make(document=None):
        editor = Editor(document if document is not None else Document.open(DESKTOP))
        panel = ServoPanel()
        view = PlanView(editor, panel)
        qtbot.addWidget(view)
        qtbot.addWidget(panel)
        view.resize(1200, 800)
        view.show()
        made.append(view)
        return view

    yield make
    for view in made:
        view.shutdown()
        assert view.controller.worker.running() == [] and view.servo_panel.worker.running() == []
        assert not view.controller.debounce.isActive() and not view.servo_panel.timer.isActive()


def plan_and_wait(qtbot, view, target, timeout=30000):
    with qtbot.waitSignal(view.planned, timeout=timeout):
        task = view.run(target)
    assert task.outcome == "finished", task.error
    return view.controller.results


def core_plans(product, target):
    """The two plans as the core makes them (servo table and SPEC §7 offenders with their own,
    fresh computation)."""
    table, offenders = planning_tables_for(product, lambda found: relevant_pairs(product, target, offenders=found))
    return (table, plan_optimal(product, target, servo=table, offenders=offenders),
            plan_paper(product, target, servo=table, offenders=offenders))


def no_geometry_copy(tmp_path):
    """The desktop PC with ``servo.geometry: false`` (its meshes beside it): plans that ignore
    SPEC §7, where the RAM has two routes, for the tests of replanning mechanics."""
    import shutil

    text = DESKTOP.read_text().replace("servo: {enabled: true,", "servo: {enabled: true, geometry: false,")
    assert "geometry: false" in text
    path = tmp_path / "desktop_pc.yaml"
    path.write_text(text)
    shutil.copytree(DESKTOP.parent / "meshes", tmp_path / "meshes")
    return path


def same_steps(a, b):
    assert [(s.action, s.item, s.tool, s.union, s.kind) for s in a] == [(s.action, s.item, s.tool, s.union, s.kind)
                                                                          for s in b]
    for x, y in zip(a, b):
        assert math.isclose(x.cost, y.cost, rel_tol=1e-12) and math.isclose(x.tool_change_cost, y.tool_change_cost)


def test_a_plan_runs_in_the_background_and_matches_the_core_planners(qtbot, make_view):
    view = make_view()
    res = plan_and_wait(qtbot, view, "ram1")
    product = load_product(DESKTOP)
    table, optimal, paper = core_plans(product, "ram1")
    assert res.servo_used and res.servo_table == pytest.approx(table)
    same_steps(view.plan("optimal").steps, optimal.steps)
    same_steps(view.plan("paper").steps, paper.steps)
    assert view.plan("optimal").optimal and not view.plan("paper").feasible
    # the tables list every step with the running total of steps + tool changes
    model = view.panes["optimal"].model
    assert model.rowCount() == len(optimal.steps)
    running = np.cumsum([s.cost + s.tool_change_cost for s in optimal.steps])
    assert [model.index(r, 8).data() for r in range(model.rowCount())] == [f"{x:.2f}" for x in running]
    assert model.index(2, 2).data() == optimal.steps[2].item
    assert f"total {optimal.total_cost:.3f}" in view.panes["optimal"].totals.text()
    assert "NOT FEASIBLE" in view.panes["paper"].totals.text()
    d = paper.total_cost - optimal.total_cost
    assert f"{d:+.3f}" in view.difference.text()
    # the removal order is what the tree and the graph are given
    assert {k: v[0] for k, v in view.highlight().items() if v[0]} == {"side_cover": 1, "ram1": 2}
    assert view.graph.order == {"side_cover": 1, "ram1": 2}


def test_servo_costs_can_be_left_out(qtbot, make_view):
    view = make_view()
    view.bar.servo_check.setChecked(False)
    plan_and_wait(qtbot, view, "ram1")
    product = load_product(DESKTOP)
    same_steps(view.plan("optimal").steps, plan_optimal(product, "ram1").steps)
    assert view.plan("optimal").servo_cost == 0.0


def test_an_unreachable_target_names_what_blocks_it(qtbot, make_view):
    doc = Document.open(DESKTOP)
    for f in doc.product.fasteners:  # no screw can be undone: the shell stays shut
        if f.id.startswith(("side_screw", "top_screw")):
            f.costs = {}
    view = make_view(doc)
    plan_and_wait(qtbot, view, "ram1")
    with pytest.raises(UnreachableTarget) as core:
        plan_optimal(doc.product, "ram1")
    assert view.plan("optimal") is None
    msg = view.controller.results.errors["optimal"]
    assert all(r in msg for r in core.value.reasons)
    assert "cannot be extracted" in view.panes["optimal"].totals.text()


def test_cancel_stops_a_long_plan(qtbot, make_view):
    product = generate_product(200, 0)  # its target c120 is not proven within 12 s here
    view = make_view(Document(product))
    view.bar.servo_check.setChecked(False)
    view.bar.time_limit.setValue(600.0)
    view.set_planners(("optimal",))
    task = view.run("c120")
    qtbot.waitUntil(lambda: task.state.partial is not None and task.state.fraction > 0, timeout=20000)
    assert view.busy() and view.bar.cancel_button.isEnabled()
    view.bar.cancel_button.click()
    qtbot.waitUntil(lambda: not view.busy(), timeout=5000)  # the search checks every 256 states
    assert task.outcome == "cancelled" and not task.thread_running()
    assert task.elapsed_s < 60
    plan = view.plan("optimal")  # the best plan found before the cancel, not proven optimal
    assert plan is not None and not plan.optimal and plan.removal_order[-1] == "c120"
    assert plan.lower_bound is not None and plan.lower_bound <= plan.total_cost + 1e-9
    assert "Cancelled" in view.status.text()
    assert not view.bar.cancel_button.isEnabled()


def test_failure_prefix_keeps_whole_operations():
    product = load_product(DESKTOP)
    plan = plan_optimal(product, "ram1")
    # 1-2 unfasten the top screws, 3-6 remove the top panel (3 separations, extract), 7-9 the RAM
    assert [s.action for s in plan.steps] == ["unfasten"] * 2 + ["separate"] * 3 + ["extract"] + \
        ["separate"] * 2 + ["extract"]
    assert [failure_prefix(plan, i) for i in range(9)] == [0, 1, 2, 2, 2, 2, 6, 6, 6]


def test_a_seized_screw_replans_the_rest_as_the_core_says(qtbot, make_view, tmp_path):
    # without SPEC §7 (with it the side cover hides the RAM and a seized side screw leaves no plan)
    path = no_geometry_copy(tmp_path)
    view = make_view(Document.open(path))
    plan_and_wait(qtbot, view, "ram1")
    before = view.plan("optimal")
    screw = before.steps[0].item
    assert screw.startswith("top_screw")  # the top route: a screw of the top panel first
    view.select_step("optimal", 0)
    assert view.act_fail_item.isEnabled()
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.mark_failed("item")
    after = view.plan("optimal")
    # the core: from the state before step 1 (nothing done), without that screw
    product = load_product(path)
    table, _o, _p = core_plans(product, "ram1")
    expected = plan_optimal(product, "ram1", servo=table, start=PlanState(), exclude_items=(screw,))
    same_steps(after.steps, expected.steps)
    assert after.removal_order == ["side_cover", "ram1"] != before.removal_order
    assert after.excluded_items == (screw,)
    # shown: the failed step and the old rest struck through, then the new rest
    statuses = [r[0] for r in view.panes["optimal"].model.rows]
    assert statuses == ["failed"] + ["dropped"] * (len(before.steps) - 1) + ["new"] * len(expected.steps)
    assert screw in view.replan_label.text() and "seized" in view.replan_label.text()
    assert view.graph.order == {"side_cover": 1, "ram1": 2}
    # and it can be undone
    view.undo_replan()
    same_steps(view.plan("optimal").steps, before.steps)


def test_a_broken_tool_mid_removal_replans_from_before_the_removal(qtbot, make_view):
    view = make_view()
    plan_and_wait(qtbot, view, "ram1")
    before = view.plan("optimal")
    view.select_step("optimal", 3)  # separate side_cover -> motherboard with the gripper
    task = view.mark_failed("tool")
    view.controller.worker.wait(30)
    # the core: from the state after steps 1-2, without the gripper, the RAM cannot come out
    product = load_product(DESKTOP)
    table, _o, _p = core_plans(product, "ram1")
    start = state_after(before.start, before.steps[:2])
    assert start == PlanState(frozenset(), frozenset({"side_screw1", "side_screw2"}), "screwdriver")
    _t, offenders = planning_tables_for(product, lambda found: relevant_pairs(product, "ram1", offenders=found))
    with pytest.raises(UnreachableTarget) as core:
        plan_optimal(product, "ram1", servo=table, start=start, exclude_tools=("gripper",), offenders=offenders)
    assert task.outcome == "failed" and isinstance(task.error, UnreachableTarget)
    assert task.error.reasons == core.value.reasons
    assert "cannot be extracted any more" in view.status.text()
    same_steps(view.plan("optimal").steps, before.steps)  # nothing replaced


def test_a_second_failure_replans_from_the_new_plan(qtbot, make_view):
    view = make_view()
    view.bar.servo_check.setChecked(False)
    plan_and_wait(qtbot, view, "hdd")
    base = view.plan("optimal")
    i = next(k for k, st in enumerate(base.steps) if st.tool == "suction")  # separate hdd -- cage
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.mark_failed("tool", index=i)  # the suction cup broke
    first = view.plan("optimal")
    j = next(k for k, st in enumerate(first.steps) if k >= i and st.item == "cage")
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.mark_failed("item", index=j)  # and the cage is seized
    second = view.plan("optimal")
    product = load_product(DESKTOP)
    kept = first.steps[:failure_prefix(first, j)]
    expected = plan_optimal(product, "hdd", start=state_after(PlanState(), kept),
                            exclude_tools=("suction",), exclude_items=("cage",))
    same_steps(second.steps, list(kept) + list(expected.steps))
    assert second.excluded_tools == ("suction",) and second.excluded_items == ("cage",)
    assert "suction broke" in view.replan_label.text() and "cage is seized" in view.replan_label.text()
    view.undo_replan()
    same_steps(view.plan("optimal").steps, first.steps)


def test_selecting_a_step_loads_its_trajectory(qtbot, make_view):
    view = make_view()
    plan_and_wait(qtbot, view, "ram1")
    selected = []
    view.itemSelected.connect(selected.append)
    view.select_step("optimal", 2)  # separate side_cover with the gripper
    qtbot.waitUntil(lambda: view.servo_panel.traj is not None, timeout=10000)
    traj = view.servo_panel.traj
    assert (traj.item, traj.tool) == ("side_cover", "gripper") and selected == ["side_cover"]
    direct = core_servo.run_servo(servo_tasks.make_task(load_product(DESKTOP), "side_cover", "gripper"))
    np.testing.assert_allclose(traj.features_px, direct.features_px)
    assert view.graph.selected == "side_cover"
    # an extract step plays the move with the tool its separations left mounted
    view.select_step("optimal", 7)
    qtbot.waitUntil(lambda: view.controller.worker.task("trajectory").outcome is not None, timeout=10000)
    assert (view.servo_panel.traj.item, view.servo_panel.traj.tool) == ("side_cover", "gripper")
    # playback advances
    view.servo_panel.set_speed(8.0)
    view.servo_panel.play()
    qtbot.waitUntil(lambda: view.servo_panel.k > 5, timeout=5000)
    view.servo_panel.pause()


def test_the_exported_plan_passes_the_schema(qtbot, make_view, tmp_path):
    view = make_view()
    plan_and_wait(qtbot, view, "ram1")
    schema = json.loads((schemas_dir() / "plan.schema.json").read_text())
    for planner in ("optimal", "paper"):
        path = tmp_path / f"{planner}.json"
        view.ask_path = lambda *_a, p=path: str(p)
        view.set_active(planner)
        assert view.export_dialog() == str(path)
        doc = json.loads(path.read_text())
        jsonschema.validate(doc, schema)
        assert doc == json.loads(json.dumps(plan_to_json(view.plan(planner))))
        assert doc["planner"] == planner and doc["removal_order"] == view.plan(planner).removal_order
        assert math.isclose(doc["total_cost"], doc["operations_cost"] + doc["tool_change_cost"])
    assert doc["feasible"] is False and "closure" in doc["reason"]


def test_export_refuses_a_plan_the_schema_rejects(qtbot, make_view, tmp_path):
    view = make_view()
    plan_and_wait(qtbot, view, "ram1")
    view.plan("optimal").steps[0].tool = "no such tool!"  # not an id: the schema says no
    path = tmp_path / "bad.json"
    view.ask_path = lambda *_a: str(path)
    assert view.export_dialog() is None
    assert not path.exists()
    assert "steps[0].tool" in view.controller.messages[-1]


def test_a_cost_edit_replans_without_recomputing_trajectories(qtbot, make_view, monkeypatch):
    view = make_view()
    plan_and_wait(qtbot, view, "ram1")
    assert view.plan("optimal").removal_order == ["side_cover", "ram1"]
    simulated = []
    real = core_servo.simulate
    monkeypatch.setattr(core_servo, "simulate", lambda tasks, *a, **k: simulated.extend(
        (t.item, t.tool) for t in tasks) or real(tasks, *a, **k))
    cached = len(view.controller.cache)
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.editor.push(SetFastenerCost("side_screw1", "screwdriver", 80.0))  # debounced replan
    assert simulated == [] and len(view.controller.cache) == cached
    product = view.editor.product.copy()
    table, optimal, _p = core_plans(product, "ram1")
    same_steps(view.plan("optimal").steps, optimal.steps)
    # SPEC §7: the side cover hides the RAM from every side, so a dear side screw changes the
    # cost, not the order
    assert view.plan("optimal").removal_order == ["side_cover", "ram1"]
    assert view.plan("optimal").total_cost == pytest.approx(optimal.total_cost)


def test_a_pose_edit_recomputes_only_that_items_trajectories(qtbot, make_view, monkeypatch):
    view = make_view()
    plan_and_wait(qtbot, view, "ram1")
    simulated = []
    real = core_servo.simulate
    monkeypatch.setattr(core_servo, "simulate", lambda tasks, *a, **k: simulated.extend(
        (t.item, t.tool) for t in tasks) or real(tasks, *a, **k))
    pose = view.editor.product.item("top_panel").pose
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.editor.push(SetPose("top_panel", Pose((pose.xyz[0] + 0.01, pose.xyz[1], pose.xyz[2]), pose.rpy)))
    pairs = [pair for pair in relevant_pairs(view.editor.product, "ram1") if pair[0] == "top_panel"]
    assert sorted(simulated) == sorted(pairs) and pairs
    table, optimal, _p = core_plans(view.editor.product.copy(), "ram1")
    same_steps(view.plan("optimal").steps, optimal.steps)


def test_edits_in_a_burst_replan_once(qtbot, make_view):
    view = make_view()
    plan_and_wait(qtbot, view, "ram1")
    planned = []
    view.planned.connect(lambda: planned.append(1))
    for value in (5.0, 6.0, 7.0):
        view.editor.push(SetFastenerCost("top_screw1", "screwdriver", value))
    assert view.controller.debounce.isActive() and not view.busy()  # nothing started yet
    qtbot.waitUntil(lambda: bool(planned), timeout=10000)
    view.controller.worker.wait(10)
    assert len(planned) == 1
    assert view.editor.product.item("top_screw1").costs["screwdriver"] == 7.0
    _table, optimal, _p = core_plans(view.editor.product.copy(), "ram1")  # the plan of the last edit
    same_steps(view.plan("optimal").steps, optimal.steps)


def test_the_target_comes_from_the_selection(qtbot, make_view):
    view = make_view()
    view.set_selection("top_screw1")  # a fastener is no target
    assert not view.bar.from_selection.isEnabled()
    assert not view.use_selection()
    view.set_selection("drive_cage_asm")
    assert view.use_selection() and view.bar.target_combo.currentData() == "drive_cage_asm"
    plan_and_wait(qtbot, view, None)
    assert view.plan("optimal").removal_order[-1] == "drive_cage_asm"


def test_phase_maps_progress_into_its_range():
    from disasm_gui.core.progress import TaskState

    seen = []
    st = TaskState(on_progress=lambda f, m: seen.append((round(f, 6), m)))
    part = pv._Phase(st, 0.4, 0.8, "x: ")
    part.progress(0.0, "a")
    part.progress(0.5, "b")
    part.progress(2.0, "c")
    assert seen == [(0.4, "x: a"), (0.6, "x: b"), (0.8, "x: c")]
    assert not part.cancelled
    st.cancel()
    assert part.cancelled


def test_in_the_window_an_engineer_plans_the_ram_plays_replans_and_exports(qtbot, make_window, tmp_path):
    """The issue's 'done when', through the main window on products/desktop_pc.yaml."""
    # (without SPEC §7 here: with it the side cover hides the RAM, no failure leaves another
    # route, and this walk-through replans onto the other route)
    window = make_window(no_geometry_copy(tmp_path), plan_panels=True, servo_costs=True)
    panels = window.plan_panels
    view, servo = panels.view, panels.servo
    window.select("ram1")  # the tree selection gives the target
    assert view.selection == "ram1" and view.use_selection()
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.bar.plan_button.click()
    assert view.plan("optimal") is not None and view.plan("paper") is not None
    order = view.plan("optimal").removal_order
    # the tree paints the removal order
    assert {k: v[0] for k, v in panels.delegate.marks.items() if v[0]} == {x: i + 1 for i, x in enumerate(order)}
    # a step selects its item everywhere and plays its trajectory
    first_separate = next(i for i, st in enumerate(view.plan("optimal").steps) if st.action == "separate")
    step = view.plan("optimal").steps[first_separate]
    view.select_step("optimal", first_separate)
    assert window.inspector.item_id == step.item
    qtbot.waitUntil(lambda: servo.traj is not None and servo.traj.item == step.item, timeout=10000)
    servo.set_speed(8.0)
    servo.play()
    qtbot.waitUntil(lambda: servo.k >= 5, timeout=5000)
    servo.pause()
    # mark the first step failed (its part seized) and replan
    screw = view.plan("optimal").steps[0].item
    view.select_step("optimal", 0)
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.mark_failed("item")
    assert view.plan("optimal").excluded_items == (screw,)
    assert view.plan("optimal").removal_order != order  # the other route
    # export
    path = tmp_path / "plan.json"
    view.ask_path = lambda *_a: str(path)
    assert view.export_dialog() == str(path)
    doc = json.loads(path.read_text())
    jsonschema.validate(doc, json.loads((schemas_dir() / "plan.schema.json").read_text()))
    assert doc["removal_order"] == view.plan("optimal").removal_order


def test_the_product_graph_draws_the_product_and_numbers_the_removal_order(qtbot):
    from disasm_gui.app.graphview import ProductGraph, box_margin, layout_product
    from disasm_gui.core.product.hierarchy import build_hierarchy

    product = load_product(DESKTOP)
    pos = layout_product(product)
    again = layout_product(product)
    assert all(np.array_equal(pos[k], again[k]) for k in pos)  # deterministic
    assert set(pos) == set(product.component_ids()) | set(product.fastener_ids())
    # a subassembly's box as drawn (its members' bounds plus its margin) holds no other node
    h = build_hierarchy(product)
    for s in product.subassemblies:
        members = {d for d in h.descendants(s.id) if d in pos}
        pts = np.array([pos[m] for m in members])
        margin = box_margin(s.id, h, product)
        lo, hi = pts.min(0) - margin, pts.max(0) + margin
        inside = [x for x in pos if x not in members and np.all((pos[x] > lo) & (pos[x] < hi))]
        assert inside == [], (s.id, inside)

    graph = ProductGraph()
    qtbot.addWidget(graph)
    graph.resize(700, 600)
    graph.show()
    graph.set_product(product)
    contacts = [u for u in product.unions if u.kind == "contact"]
    closures = [u for u in product.unions if u.kind == "closure"]
    assert len(graph.contact_item.getData()[0]) == 2 * len(contacts)  # one segment per contact
    assert len(graph.closure_item.getData()[0]) == 2 * len(closures)
    assert len(graph.arrows) == len(closures)  # an arrow at each closed component
    assert len(graph.route_labels) == sum(1 for u in closures if u.route)
    assert set(graph.boxes) == {s.id for s in product.subassemblies}
    spots = graph.nodes.points()
    sizes = {p.data(): p.size() for p in spots}
    assert all(sizes[f] < sizes[c] for f in product.fastener_ids() for c in product.component_ids())

    plan = plan_optimal(product, "hdd")
    graph.set_plan(plan)
    assert {x: int(t.toPlainText()) for x, t in graph.order_labels.items()} == {
        x: i + 1 for i, x in enumerate(plan.removal_order)}
    target = next(p for p in graph.nodes.points() if p.data() == "hdd")
    assert target.symbol() == "star"
    clicked = []
    graph.itemClicked.connect(clicked.append)
    graph._on_clicked(graph.nodes, [target])
    assert clicked == ["hdd"]


@pytest.mark.parametrize("name", ["optimal", "paper"])
def test_plan_steps_models_pass_qtmodeltester(qtbot, make_view, qtmodeltester, name, tmp_path):
    """A steps table model, with a plan, through a failed-step replan (struck-through rows)
    and with no plan, passes pytest-qt's model tester (one tester per model: it follows one
    model's changes). (Without SPEC §7: there the RAM has a second route to replan onto.)"""
    view = make_view(Document.open(no_geometry_copy(tmp_path)))
    plan_and_wait(qtbot, view, "ram1")
    model = view.panes[name].model
    assert model.rowCount() == len(view.plan(name).steps)
    qtmodeltester.check(model, force_py=True)
    if name == "optimal":  # (the paper plan's first step moves the target itself)
        view.select_step(name, 0)
        with qtbot.waitSignal(view.planned, timeout=30000):
            view.mark_failed("item")
        assert model.rowCount() > len(view.plan(name).steps)  # the struck-through rows stay
    model.set_plan(None)
    assert model.rowCount() == 0


def test_plan_menu_runs_plans_from_the_keyboard(qtbot, make_window):
    """The Plan menu sits before Help; its F5 action shows the Plan tab and plans the target
    the same way the button does."""
    window = make_window(DESKTOP, plan_panels=True)
    titles = [a.text() for a in window.menuBar().actions()]
    assert titles.index("&Plan") == titles.index("&Help") - 1
    act = next(a for a in window.plan_menu.actions() if a.objectName() == "plan-run")
    assert act.shortcut().toString() == "F5"
    view = window.plan_panels.view
    view.bar.target_combo.setCurrentIndex(view.bar.target_combo.findData("ram1"))
    window.tabs.setCurrentIndex(0)
    with qtbot.waitSignal(view.planned, timeout=30000):
        act.trigger()
    assert window.tabs.currentWidget() is view
    assert view.plan("optimal").removal_order[-1] == "ram1"
