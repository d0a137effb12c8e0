"""Make the 3D scene screenshots of the README (run in a real X server, Mesa is enough):

    xvfb-run -a -s "-screen 0 1920x1200x24" .venv/bin/python docs/screenshots_3d.py

- ``docs/screenshot-3d.png``: the main window, 3D scene tab, the desktop PC's RAM module 1
  taken with the gripper (the paper's Figure 1): the arm halfway, its ghosts at the start
  (blue) and at the end (green), the camera, its frustum, path and lines of sight, the goal.
- ``docs/screenshot-3d-view.png``: the 3D view alone at the same sample (its PNG export).
- ``docs/screenshot-3d-gear-pump.png``: the gear pump with its SPEC §6 shapes, planned for the
  driven gear, at the plan's last step, the items extracted so far moved out along their
  extraction directions, with the trajectory of that step.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def settle(app, seconds=0.6):
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.01)


def open_with_trajectory(app, win, product, item, tool):
    assert win.open_path(str(ROOT / "products" / product), ask=False)
    pp = win.plan_panels
    pp.view.show_trajectory(item, tool)
    start = time.perf_counter()
    while (pp.servo.traj is None or pp.servo.traj.item != item) and time.perf_counter() - start < 120:
        app.processEvents()
        time.sleep(0.01)
    win.tabs.setCurrentWidget(pp.scene3d)
    settle(app)
    return pp


def main():
    from PySide6.QtCore import QCoreApplication, QSettings, Qt

    QCoreApplication.setAttribute(Qt.ApplicationAttribute.AA_ShareOpenGLContexts)
    from PySide6.QtWidgets import QApplication

    app = QApplication([sys.argv[0]])
    from disasm_gui.app.mainwindow import MainWindow
    from disasm_gui.core.planning.planner import plan_optimal

    docs = ROOT / "docs"
    with tempfile.TemporaryDirectory() as tmp:
        win = MainWindow(settings=QSettings(str(Path(tmp) / "s.ini"), QSettings.IniFormat), servo_costs=False)
        win.resize(1700, 1050)
        win.show()
        settle(app)

        pp = open_with_trajectory(app, win, "desktop_pc.yaml", "ram1", "gripper")
        win.select("ram1")
        pp.servo.seek(pp.servo.traj.samples // 2)
        pp.scene3d.set_view("iso")
        settle(app)
        win.grab().save(str(docs / "screenshot-3d.png"))
        pp.scene3d.export_png(docs / "screenshot-3d-view.png")

        pp = open_with_trajectory(app, win, "gear_pump.yaml", "driven_gear", "gripper")
        product = win.document.product
        plan = plan_optimal(product, "driven_gear", servo=None)
        last = len(plan.steps) - 1
        pp.scene3d.set_plan(plan)
        pp.scene3d.set_mode("move")
        pp.scene3d.show_plan_step(plan, last)
        win.select("driven_gear")
        pp.servo.seek(pp.servo.traj.samples - 1)
        pp.scene3d.set_view("iso")
        settle(app)
        pp.scene3d.export_png(docs / "screenshot-3d-gear-pump.png")
        win.close()
    for name in ("screenshot-3d.png", "screenshot-3d-view.png", "screenshot-3d-gear-pump.png"):
        print(docs / name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
