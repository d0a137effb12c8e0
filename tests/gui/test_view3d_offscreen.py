"""The 3D view offscreen: it says why it cannot draw, and nothing else breaks; the
triangles it draws the robot's primitives with are closed and the right size."""

import math
from pathlib import Path

import numpy as np
import pytest

from disasm_gui.app.exporting import ExportError
from disasm_gui.app.view3d import View3D, box_triangles, cylinder_triangles, follow_playback
from disasm_gui.core.loading import load_product
from disasm_gui.core.servo.servo import run_servo
from disasm_gui.core.servo.tasks import make_task

DESKTOP = Path(__file__).resolve().parents[2] / "products" / "desktop_pc.yaml"


def test_offscreen_the_panel_says_opengl_is_missing_and_every_call_is_harmless(qtbot, tmp_path):
    view = View3D()
    qtbot.addWidget(view)
    assert not view.available
    assert "OpenGL" in view.reason and "offscreen" in view.reason
    assert view.message.text() == view.reason
    product = load_product(DESKTOP)
    task = make_task(product, "ram1", "gripper")
    traj = run_servo(task)
    view.set_product(product)
    view.set_trajectory(traj, task)
    view.set_sample(5)
    view.set_selected("ram1")
    view.set_offenders({"cpu"})
    view.set_plan_state({"side_cover"}, {"side_screw1"})
    view.set_ghosts(False)
    view.fit()
    view.set_view("top")
    assert view.image() is None
    with pytest.raises(ExportError, match="OpenGL"):
        view.export_png(tmp_path / "v.png")
    assert not (tmp_path / "v.png").exists()


def test_offscreen_following_the_servo_panel_changes_nothing_there(qtbot):
    from disasm_gui.app.servopanel import ServoPanel

    product = load_product(DESKTOP)
    traj = run_servo(make_task(product, "ram1", "gripper"))
    panel = ServoPanel()
    qtbot.addWidget(panel)
    view = View3D()
    qtbot.addWidget(view)
    follow_playback(view, panel)
    panel.show_trajectory(traj, product=product)
    panel.seek(7)
    assert panel.k == 7
    panel.shutdown()


def _volume_and_edges(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    volume = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)  # divergence theorem
    edges = {}
    for tri in F:
        for i in range(3):
            e = tuple(sorted((int(tri[i]), int(tri[(i + 1) % 3]))))
            edges[e] = edges.get(e, 0) + 1
    return volume, edges


def test_box_triangles_are_closed_outward_and_of_the_box_volume():
    V, F = box_triangles((0.2, 0.1, 0.04))
    volume, edges = _volume_and_edges(V, F)
    assert volume == pytest.approx(0.2 * 0.1 * 0.04)  # positive: faces wound outwards
    assert set(edges.values()) == {2}  # every edge between two faces: closed
    np.testing.assert_allclose(V.max(0) - V.min(0), (0.2, 0.1, 0.04))


def test_cylinder_triangles_are_closed_outward_and_of_the_prism_volume():
    n = 28
    V, F = cylinder_triangles(0.06, 0.3, sections=n)
    volume, edges = _volume_and_edges(V, F)
    # the inscribed regular n-gon's area times the length
    assert volume == pytest.approx(n / 2 * 0.06 ** 2 * math.sin(2 * math.pi / n) * 0.3)
    assert set(edges.values()) == {2}
    np.testing.assert_allclose(np.hypot(V[:-2, 0], V[:-2, 1]), 0.06)
    assert V[:, 2].min() == pytest.approx(-0.15) and V[:, 2].max() == pytest.approx(0.15)
