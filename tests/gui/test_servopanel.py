"""The servo playback panel: what it draws is the trajectory's data, playback advances, exports."""

import math

import cv2
import numpy as np
import pytest
from PySide6.QtGui import QImage

from disasm_gui.app.servopanel import TICK_MS, ServoPanel
from disasm_gui.core.servo import render, servo
from disasm_gui.core.servo import tasks as servo_tasks
from disasm_gui.core.product.paths import products_dir
from disasm_gui.core.loading import load_product


@pytest.fixture(scope="module")
def product():
    return load_product(products_dir() / "desktop_pc.yaml")


@pytest.fixture(scope="module")
def ram_traj(product):
    traj = servo.run_servo(servo_tasks.make_task(product, "ram1", "gripper"))
    assert traj.converged and traj.samples > 20
    return traj


@pytest.fixture(scope="module")
def failed_traj(product):
    p = load_product(products_dir() / "desktop_pc.yaml")
    p.servo.max_iterations = 12
    traj = servo.run_servo(servo_tasks.make_task(p, "ram1", "gripper"))
    assert not traj.converged and traj.failure == "max_iterations"
    return traj


@pytest.fixture
def panel(qtbot, product):
    w = ServoPanel()
    qtbot.addWidget(w)
    w.resize(1200, 520)
    w.set_product(product)
    w.show()
    yield w
    w.shutdown()
    assert not w.timer.isActive()


def scatter_xy(item):
    x, y = item.getData()
    return np.column_stack([x, y])


def test_the_image_plane_shows_the_frame_and_the_features_of_the_sample(panel, product, ram_traj):
    panel.show_trajectory(ram_traj, servo.servo_cost(ram_traj, product.servo))
    panel.seek(17)
    assert panel.k == 17
    # current, desired features and traces are the trajectory's numbers
    np.testing.assert_allclose(scatter_xy(panel.image.current_item), ram_traj.features_px[17])
    np.testing.assert_allclose(scatter_xy(panel.image.desired_item), ram_traj.desired_px)
    for j in range(ram_traj.features_px.shape[1]):
        x, y = panel.image.trace_items[j].getData()
        np.testing.assert_allclose(x, ram_traj.features_px[:18, j, 0])
        np.testing.assert_allclose(y, ram_traj.features_px[:18, j, 1])
    # the image behind them is OpenCV's frame at that camera pose, RGB, the camera's size
    expected = render.render_frame(product.camera, ram_traj.camera_poses[17], render.scene_items(product), "ram1")
    np.testing.assert_array_equal(panel.image.frame_item.image, expected[:, :, ::-1])
    assert panel.image.frame_item.image.shape == (product.camera.height, product.camera.width, 3)
    # pixel (u, v) is centred on (u, v): the image spans [-0.5, W-0.5] × [-0.5, H-0.5], y down
    rect = panel.image.frame_item.mapRectToParent(panel.image.frame_item.boundingRect())
    assert (rect.left(), rect.top(), rect.width(), rect.height()) == (-0.5, -0.5, 640.0, 480.0)
    assert panel.image.getPlotItem().getViewBox().yInverted()
    assert not panel.image.fail_text.isVisible()


def test_the_omega_plot_marks_c_r_and_follows_the_cursor(panel, product, ram_traj):
    panel.show_trajectory(ram_traj)
    x, y = panel.plots.omega_curves["omega"].getOriginalDataset()
    np.testing.assert_allclose(y, ram_traj.omega)
    np.testing.assert_allclose(panel.plots.omega_curves["omega_r"].getOriginalDataset()[1], ram_traj.omega_r)
    np.testing.assert_allclose(panel.plots.omega_curves["omega_v"].getOriginalDataset()[1], ram_traj.omega_v)
    # C_r = min over the samples of k_r·ω_r + k_v·ω_v, computed here from the two terms
    s = product.servo
    c_r = float(np.min(s.k_r * ram_traj.omega_r + s.k_v * ram_traj.omega_v))
    assert math.isclose(ram_traj.c_r, c_r, rel_tol=1e-9)
    assert panel.plots.cr_line.isVisible()
    assert math.isclose(panel.plots.cr_line.value(), math.log10(c_r), rel_tol=1e-9)  # log axis
    assert "C_r" in panel.plots.cr_line.label.toPlainText() and f"{c_r:.4g}" in panel.plots.cr_line.label.toPlainText()
    panel.seek(33)
    assert [c.value() for c in panel.plots.cursors] == [33, 33, 33]
    np.testing.assert_allclose(panel.plots.joint_curves[2].getData()[1], ram_traj.q[:, 2])
    np.testing.assert_allclose(panel.plots.velocity_curves[0].getData()[1], ram_traj.camera_velocity[:, 0])


def test_playback_advances_frames_and_stops_at_the_end(qtbot, panel, ram_traj):
    panel.show_trajectory(ram_traj)
    seen = []
    panel.frameChanged.connect(seen.append)
    panel.set_speed(8.0)
    panel.play()
    assert panel.is_playing()
    qtbot.waitUntil(lambda: panel.k >= 10, timeout=5000)
    assert seen == sorted(seen) and seen[0] > 0  # forward only
    np.testing.assert_allclose(scatter_xy(panel.image.current_item), ram_traj.features_px[panel.k])
    assert panel.transport.slider.value() == panel.k
    qtbot.waitUntil(lambda: not panel.is_playing(), timeout=10000)
    assert panel.k == ram_traj.samples - 1  # played to the last sample, then paused


def test_speed_sets_samples_per_tick_from_the_servo_dt(panel, product, ram_traj):
    panel.show_trajectory(ram_traj)
    dt = product.servo.dt
    for speed in (0.5, 1.0, 2.0):
        panel.set_speed(speed)
        panel.seek(0)
        panel._carry = 0.0
        for _ in range(10):
            panel._tick()
        # real time: 10 ticks of TICK_MS ms at speed x are 10·TICK_MS·x/1000 s = that / dt samples
        assert panel.k == math.floor(10 * TICK_MS / 1000 * speed / dt + 1e-9)


def test_step_and_slider(panel, ram_traj):
    panel.show_trajectory(ram_traj)
    panel.step(3)
    assert panel.k == 3
    panel.step(-5)
    assert panel.k == 0
    panel.transport.slider.setValue(25)
    assert panel.k == 25
    panel.seek(10**6)
    assert panel.k == ram_traj.samples - 1


def test_a_failed_trajectory_shows_its_reason_where_it_failed(panel, failed_traj):
    panel.show_trajectory(failed_traj, math.inf)
    assert not panel.image.fail_text.isVisible()
    assert "FAILED" in panel.summary.text() and "max_iterations" in panel.summary.text()
    panel.seek(panel.last())
    assert panel.image.fail_text.isVisible()
    assert "max_iterations" in panel.image.fail_text.toPlainText()
    assert failed_traj.failure_message in panel.image.fail_text.toPlainText()
    # placed just above where the features stopped
    last = failed_traj.features_px[-1]
    pos = panel.image.fail_text.pos()
    assert abs(pos.x() - last[:, 0].mean()) < 1e-6 and pos.y() < last[:, 1].min()
    assert all(line.isVisible() and line.value() == failed_traj.samples - 1 for line in panel.plots.fail_lines)


def test_a_trajectory_without_samples(panel, product):
    p = load_product(products_dir() / "desktop_pc.yaml")
    p.components[0].pose.xyz = (3.0, 3.0, 0.0)  # far out of view: fails before its first sample
    traj = servo.run_servo(servo_tasks.make_task(p, p.components[0].id, "gripper"))
    assert traj.samples == 0 and not traj.converged
    panel.show_trajectory(traj, math.inf)
    assert panel.image.fail_text.isVisible() and traj.failure in panel.image.fail_text.toPlainText()
    assert not panel.transport.play_button.isEnabled()
    panel.play()
    assert not panel.is_playing()


def test_picking_an_item_and_tool_asks_for_that_trajectory(qtbot, panel, product):
    asked = []
    panel.requestTrajectory.connect(lambda i, t: asked.append((i, t)))
    panel.item_combo.setCurrentIndex(panel.item_combo.findData("cpu"))
    panel.tool_combo.setCurrentIndex(panel.tool_combo.findData("suction"))
    panel.tool_combo.activated.emit(panel.tool_combo.currentIndex())
    assert asked == [("cpu", "suction")]
    with_pose = [c.id for g in (product.components, product.fasteners, product.subassemblies) for c in g
                 if c.pose is not None]
    assert [panel.item_combo.itemData(i) for i in range(panel.item_combo.count())] == with_pose


def test_plots_export_as_png(panel, ram_traj, tmp_path):
    panel.show_trajectory(ram_traj)
    out = panel.export_plots(tmp_path / "plots.png", width=900)
    img = QImage(str(out))
    assert img.width() == 900 and img.height() > 100
    out2 = panel.export_image(tmp_path / "image.png", width=640)
    assert QImage(str(out2)).width() == 640


def test_playback_exports_as_a_video(qtbot, panel, ram_traj, tmp_path):
    panel.show_trajectory(ram_traj)
    path = tmp_path / "playback.avi"
    task = panel.export_video(path, fps=25, stride=4)
    with qtbot.waitSignal(panel.videoWritten, timeout=30000):
        pass
    assert task.outcome == "finished"
    cap = cv2.VideoCapture(str(path))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    cap.release()
    n = ram_traj.samples
    assert frames == len(range(0, n, 4)) + (0 if (n - 1) % 4 == 0 else 1)  # every 4th sample and the last
    assert (w, h) == (640, 480)
    assert any("wrote" in m for m in panel.messages)


def test_clearing_keeps_every_item_in_its_plot_and_the_plots_fit_the_panel(panel, product, ram_traj, qtbot):
    """pyqtgraph widgets carry a ``clear`` of their own that removes every item: clearing the
    panel must not use it (it once left the image plane and the plots blank)."""
    panel.clear("nothing")
    panel.show_trajectory(ram_traj, servo.servo_cost(ram_traj, product.servo))
    panel.clear("again")
    panel.show_trajectory(ram_traj, servo.servo_cost(ram_traj, product.servo))
    plots = panel.plots
    assert [p.scene() for p in plots.plots()] == [plots.scene()] * 3
    assert plots.omega_curves["omega"] in plots.omega_plot.listDataItems()
    assert all(c in plots.velocity_plot.listDataItems() for c in plots.velocity_curves)
    image_items = panel.image.getPlotItem().items
    assert panel.image.frame_item in image_items and panel.image.current_item in image_items
    qtbot.wait(50)
    # the three plots share the plots widget's height: none runs off its bottom
    bottom = max(p.geometry().bottom() for p in plots.plots())
    assert bottom <= plots.viewport().height() + 1
