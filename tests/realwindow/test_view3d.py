"""The 3D view in a real X server (Mesa's OpenGL): the arm where it is at sample k, the view
following the servo playback's slider, an extracted item hidden, a click selecting an item."""

from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from disasm_gui.app.view3d import SELECTED, View3D, follow_playback
from disasm_gui.core.loading import load_product
from disasm_gui.core.product.model import Shape
from disasm_gui.core.servo.servo import run_servo
from disasm_gui.core.servo.tasks import make_task

DESKTOP = Path(__file__).resolve().parents[2] / "products" / "desktop_pc.yaml"
BACKGROUND = np.array([246, 247, 250])


def shaped_desktop():
    """The desktop PC with box shapes on the chassis, the motherboard and the RAM modules,
    and no pose on the other items (so no marker of theirs covers these)."""
    p = load_product(DESKTOP)
    # RAM modules of their real size, long along world x (item y): side by side, 2 cm apart
    boxes = {"chassis": (0.40, 0.18, 0.01), "motherboard": (0.24, 0.24, 0.004), "ram1": (0.008, 0.133, 0.03),
             "ram2": (0.008, 0.133, 0.03)}
    for it in p.components + p.fasteners:
        if it.id in boxes:
            it.shape = Shape(kind="box", size=boxes[it.id])
        else:
            it.pose = None
            it.shape = None
    return p


@pytest.fixture(scope="module")
def ram1():
    product = shaped_desktop()
    task = make_task(product, "ram1", "gripper")
    traj = run_servo(task)
    assert traj.converged
    return product, task, traj


@pytest.fixture
def view(qtbot, ram1):
    product, task, traj = ram1
    v = View3D()
    assert v.available, v.reason  # a real X server has OpenGL: a failure here, never a skip
    v.resize(900, 700)
    qtbot.addWidget(v)
    v.show()
    qtbot.waitExposed(v)
    v.set_product(product)
    return v


def pixels(view, qtbot):
    qtbot.wait(30)
    img = view.image().convertToFormat(view.image().Format.Format_RGB888)
    arr = np.frombuffer(img.constBits(), dtype=np.uint8).reshape(img.height(), img.bytesPerLine())
    return arr[:, : img.width() * 3].reshape(img.height(), img.width(), 3).astype(int)


def at(arr, view, point):
    """The pixel (RGB) where the view draws a world point (image may be HiDPI-scaled)."""
    x, y = view.project(point)
    s = arr.shape[1] / view.view.width()
    return arr[int(round(y * s)), int(round(x * s))]


def arm_grey(rgb) -> bool:
    """The UR5's grey, shaded: nearly neutral, darker than the background."""
    return int(rgb.max()) - int(rgb.min()) < 24 and 40 < rgb.mean() < 232


def test_the_view_shows_the_arm_where_it_is_at_sample_k(qtbot, view, ram1):
    product, task, traj = ram1
    view.set_trajectory(traj, task)
    view.set_ghosts(False)
    view.set_view("iso")
    s = view.scene
    last = traj.samples - 1
    centres = {k: s.link_poses[k, :, :3, 3] for k in (0, last)}
    moved = [i for i in range(centres[0].shape[0]) if np.linalg.norm(centres[0][i] - centres[last][i]) > 0.04]
    assert len(moved) >= 3  # the wrist and forearm links move over the trajectory
    for k, other in ((0, last), (last, 0)):
        view.set_sample(k)
        arr = pixels(view, qtbot)
        grey = [arm_grey(at(arr, view, centres[k][i])) for i in moved]
        assert sum(grey) >= 0.7 * len(moved), (k, grey)
        # where those links are at the other end of the trajectory, the arm is not now
        # (background, or something else than the arm's grey) for at least one of them
        away = [not arm_grey(at(arr, view, centres[other][i])) for i in moved]
        assert any(away), k


def test_the_view_follows_the_servo_playback_slider(qtbot, view, ram1):
    from disasm_gui.app.servopanel import ServoPanel

    product, task, traj = ram1
    panel = ServoPanel()
    qtbot.addWidget(panel)
    follow_playback(view, panel)
    panel.show_trajectory(traj, product=product)
    assert view.traj is traj and view.k == 0
    panel.transport.slider.setValue(25)
    assert view.k == 25
    before = pixels(view, qtbot)
    panel.transport.slider.setValue(traj.samples - 1)
    assert view.k == traj.samples - 1
    np.testing.assert_allclose(view.scene.camera_poses[view.k], traj.camera_poses[-1], atol=1e-9)
    after = pixels(view, qtbot)
    assert np.abs(after - before).sum(axis=2).astype(bool).mean() > 0.002  # the arm moved on screen
    panel.play()
    qtbot.waitUntil(lambda: not panel.is_playing(), timeout=20000)
    assert view.k == panel.k == traj.samples - 1
    panel.shutdown()


def _is_selected_colour(rgb) -> bool:
    want = np.array(SELECTED[:3]) * 255
    # shaded: a darker orange keeps the hue (red high, blue low)
    return rgb[0] > 120 and rgb[2] < 0.45 * rgb[0] and abs(rgb[1] / max(rgb[0], 1) - want[1] / want[0]) < 0.2


def test_an_extracted_item_is_hidden_and_comes_back_before_its_step(qtbot, view, ram1):
    from disasm_gui.core.planning.plan import EXTRACT
    from disasm_gui.core.planning.planner import plan_optimal

    product, task, traj = ram1
    plan = plan_optimal(product, "ram1", servo=None)
    view.set_selected("ram1")
    view.set_view("top")
    centre = product.component("ram1").pose.matrix()[:3, 3]
    i = next(j for j, s in enumerate(plan.steps) if s.action == EXTRACT and s.item == "ram1")
    view.show_plan_step(plan, i)  # before ram1's extraction: seen, orange
    assert view.item_colour("ram1") == SELECTED
    assert _is_selected_colour(at(pixels(view, qtbot), view, centre))
    view.show_plan_step(plan, i + 1)  # after it: gone
    assert view.item_colour("ram1") is None
    assert not _is_selected_colour(at(pixels(view, qtbot), view, centre))
    # moved out instead: orange again, beside the product
    view.set_mode("move")
    T = view.poses["ram1"]
    assert T is not None and np.linalg.norm(T[:3, 3] - centre) > 0.05
    view.fit()
    assert _is_selected_colour(at(pixels(view, qtbot), view, T[:3, 3]))


def test_a_click_on_an_item_picks_it(qtbot, view, ram1):
    product, task, traj = ram1
    view.set_view("top")
    view.set_selected("motherboard")  # orange: we see where it is drawn
    # a point of its top face away from the RAM modules standing on it
    mb = view.meshes["motherboard"]
    rams = [view.meshes[r] for r in ("ram1", "ram2")]
    top = mb.hi[2]
    candidates = [np.array([x, y, top]) for x in np.linspace(mb.lo[0] + 0.02, mb.hi[0] - 0.02, 7)
                  for y in np.linspace(mb.lo[1] + 0.02, mb.hi[1] - 0.02, 7)]
    point = next(c for c in candidates
                 if all(not np.all((c[:2] > r.lo[:2] - 0.02) & (c[:2] < r.hi[:2] + 0.02)) for r in rams))
    arr = pixels(view, qtbot)
    assert _is_selected_colour(at(arr, view, point))
    view.set_selected(None)
    x, y = view.project(point)
    with qtbot.waitSignal(view.itemPicked, timeout=2000) as sig:
        qtbot.mouseClick(view.view, Qt.LeftButton, pos=QPoint(int(round(x)), int(round(y))))
    assert sig.args == ["motherboard"]
    assert view.selected == "motherboard"
    # a click on the floor picks nothing
    x, y = view.project((0.0, -0.4, 0.0))
    qtbot.mouseClick(view.view, Qt.LeftButton, pos=QPoint(int(round(x)), int(round(y))))
    assert view.selected == "motherboard"


def test_the_video_puts_the_3d_view_beside_the_camera_image(qtbot, view, ram1, tmp_path):
    import cv2

    from disasm_gui.app.servopanel import ServoPanel

    product, task, traj = ram1
    panel = ServoPanel()
    qtbot.addWidget(panel)
    panel.side_view = view
    follow_playback(view, panel)
    panel.show_trajectory(traj, product=product)
    panel.seek(12)
    path = tmp_path / "beside.avi"
    with qtbot.waitSignal(panel.videoWritten, timeout=60000):
        panel.export_video(path, stride=10)
    assert view.k == 12  # the view is back where the playback is
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    cap.release()
    H, W = task.camera.height, task.camera.width
    assert len(frames) == len(range(0, traj.samples, 10)) + (0 if (traj.samples - 1) % 10 == 0 else 1)
    assert frames[0].shape == (H, W + round(H * 4 / 3), 3)
    # the right part is the 3D view (its background, the grey arm), not the camera image
    right = frames[0][:, W:].astype(int)
    assert (np.abs(right - BACKGROUND[::-1]).sum(axis=2) < 30).mean() > 0.3
    assert np.any([arm_grey(px[::-1]) for px in right.reshape(-1, 3)[::97]])
    # the 3D half changes with the sample (the arm moves)
    assert np.abs(frames[-1][:, W:].astype(int) - right).sum() > 0
    panel.shutdown()


def test_offenders_of_the_trajectory_are_drawn_red(qtbot, view, ram1):
    """A box put across the camera's path to ram1 occludes or collides (SPEC §7): the view
    marks it red, and only it."""
    from disasm_gui.app.view3d import OFFENDER
    from disasm_gui.core.product.model import Component, Pose

    product, task, traj = ram1
    p = shaped_desktop()
    mid = traj.camera_poses[traj.samples // 2][:3, 3]
    p.components.append(Component("blocker", pose=Pose(tuple(mid), (0, 0, 0)), shape=Shape(kind="box", size=(0.2, 0.2, 0.01))))
    view.set_product(p)
    view.set_trajectory(traj, task)
    assert view.offenders == {"blocker"}
    assert view.item_colour("blocker") == OFFENDER
    assert "blocker" in view.status.text()
    view.set_plan_state(extracted={"blocker"})  # extracted, in nobody's way: not red
    view.set_mode("move")
    assert view.item_colour("blocker") not in (None, OFFENDER)


def test_standard_views_look_along_the_world_axes(qtbot, view):
    def screen(p):
        return np.array(view.project(p))

    o = np.array([0.5, 0.1, 0.05])
    ex, ey, ez = np.eye(3) * 0.1
    view.set_view("top")  # looking down: +x right, +y up the screen
    d = screen(o + ex) - screen(o)
    assert d[0] > 20 and abs(d[1]) < 1
    d = screen(o + ey) - screen(o)
    assert d[1] < -20 and abs(d[0]) < 1
    view.set_view("front")  # from -y: +x right, +z up
    d = screen(o + ex) - screen(o)
    assert d[0] > 20 and abs(d[1]) < 1
    d = screen(o + ez) - screen(o)
    assert d[1] < -20 and abs(d[0]) < 1
    view.set_view("side")  # from +x: +y right, +z up
    d = screen(o + ey) - screen(o)
    assert d[0] > 20 and abs(d[1]) < 1
    d = screen(o + ez) - screen(o)
    assert d[1] < -20 and abs(d[0]) < 1
    # fit: every drawn item's box corner is inside the view
    view.set_view("iso")
    lo, hi = view.bounds()
    for corner in [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]:
        x, y = screen(corner)
        assert 0 <= x <= view.view.width() and 0 <= y <= view.view.height()
