"""SPEC §7 in the app: the servo panel marks where an offender hides a feature or is hit,
the plan view plans with offenders and hands them to the panel, the tree frames them."""

from pathlib import Path

import numpy as np

from disasm_gui.app.planview import PlanView
from disasm_gui.app.servopanel import ServoPanel
from disasm_gui.core.document import Document
from disasm_gui.core.product.commands import SetPose
from disasm_gui.core.product.model import Pose
from disasm_gui.core.servo import costs
from disasm_gui.core.servo import offenders as geo

ROOT = Path(__file__).resolve().parents[2]


def shaped_minimal(tmp_path) -> Path:
    """products/minimal.yaml with a cover plate over a board plate (the cover hides the board)."""
    text = (ROOT / "products" / "minimal.yaml").read_text()
    text = text.replace("    pose: {xyz: [0.49, 0.11, 0.12], rpy: [0, 0, -1.5708]}\n",
                        "    pose: {xyz: [0.49, 0.11, 0.12], rpy: [0, 0, -1.5708]}\n    shape: {box: [0.2, 0.2, 0.004]}\n")
    text = text.replace("    pose: {xyz: [0.48, 0.10, 0.08], rpy: [0, 0, -1.5708]}\n",
                        "    pose: {xyz: [0.48, 0.10, 0.08], rpy: [0, 0, -1.5708]}\n    shape: {box: [0.1, 0.1, 0.004]}\n")
    text = text.replace("pose: {xyz: [0.52, 0.14, 0.12], rpy", "pose: {xyz: [0.52, 0.14, 0.1225], rpy")
    assert text.count("shape:") == 2
    path = tmp_path / "minimal_shapes.yaml"
    path.write_text(text)
    return path


def test_the_panel_marks_the_offence_on_the_plots_and_the_image(qtbot, tmp_path):
    doc = Document.open(shaped_minimal(tmp_path))
    product = doc.product
    traj, cost, offences = costs.run_one(product, "board", "gripper")
    assert [o.item for o in offences] == ["cover"]
    o = offences[0]
    panel = ServoPanel()
    qtbot.addWidget(panel)
    panel.set_product(product)
    with qtbot.waitSignal(panel.offendersShown) as shown:
        panel.show_trajectory(traj, cost, product, offences)
    assert shown.args == [{"cover"}]
    # a line at the offence's sample on each plot, named on the ω plot
    lines = panel.plots.offence_lines
    assert len(lines) == 3 and all(line.value() == o.occludes.sample for _plot, line in lines)
    assert "cover hides feature 0" in lines[0][1].label.format
    assert o.reason() in panel.describe()
    # the image: a ring round the hidden feature where it is at the sample shown
    panel.seek(5)
    x, y = panel.image.offence_rings.getData()
    np.testing.assert_allclose(np.column_stack([x, y]), traj.features_px[5, [o.occludes.feature]])
    assert panel.image.offence_text.isVisible()
    with qtbot.waitSignal(panel.offendersShown) as shown:
        panel.clear("nothing")
    assert shown.args == [set()] and panel.plots.offence_lines == []


def test_the_plan_view_plans_with_offenders_and_a_pose_edit_recomputes_only_what_it_touches(qtbot, tmp_path):
    from disasm_gui.app.undo import Editor

    editor = Editor(Document.open(shaped_minimal(tmp_path)))
    panel = ServoPanel()
    view = PlanView(editor, panel)
    qtbot.addWidget(view)
    qtbot.addWidget(panel)
    with qtbot.waitSignal(view.planned, timeout=30000):
        task = view.run("board")
    assert task.outcome == "finished", task.error
    results = view.controller.results
    assert list(results.offenders[("board", "gripper")]) == ["cover"]
    assert view.plan("optimal").removal_order == ["cover", "board"]
    # the trajectory of a step reaches the panel with its offenders
    with qtbot.waitSignal(panel.offendersShown, timeout=30000) as shown:
        view.show_trajectory("board", "gripper")
    assert shown.args == [{"cover"}]
    # a pose edit: the edited item's trajectories against every obstacle, the others' only
    # against it (live replans keep the cache)
    cache = view.controller.cache
    before = cache.checks_computed
    pose = editor.product.item("cover").pose
    with qtbot.waitSignal(view.planned, timeout=30000):
        editor.push(SetPose("cover", Pose((pose.xyz[0] + 0.01, pose.xyz[1], pose.xyz[2]), pose.rpy)))
    product = editor.product
    obstacles = [o.id for o in geo.product_obstacles(product)]
    pairs = list(results.servo_table)
    expected = sum((len(obstacles) - 1) if item == "cover" else ("cover" in obstacles and item != "cover")
                   for item, _tool in pairs if product.item(item).pose is not None)
    assert cache.checks_computed - before == expected
    assert view.plan("optimal").removal_order == ["cover", "board"]
