"""3D view benchmark (run on demand, in a real X server; not part of the test run).

    xvfb-run -a -s "-screen 0 1920x1200x24" .venv/bin/python tests/benchmarks/bench_view3d.py
    ... bench_view3d.py --product products/desktop_pc.yaml --item ram1 --tool gripper --size 1000 700

What it measures, for one servo trajectory (default: the desktop PC's ram1 with the gripper):

1. the headless scene (``core.servo.scene.trajectory_scene``: link, camera and frustum poses
   for every sample through Pinocchio) and the robot geometry, once per trajectory;
2. one frame of the 3D view alone: ``View3D.set_sample(k)`` then ``grabFramebuffer()``
   (which runs paintGL and reads the pixels back: an upper bound of a frame on screen), for
   every sample; reported per frame as wall time and as the paintGL time (the GL drawing:
   Mesa's llvmpipe on a machine without GPU);
3. playing in the main window: the servo playback's timer at 1×, every frame the servo
   panel's camera image and plots, with the Plan tab shown (no 3D drawing) and then with
   the 3D tab shown; reported as samples shown per second and, with the 3D tab, the median
   interval between two 3D paints.

Times are wall clock and, in brackets, this process's CPU time (the machine is shared).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def clocks():
    return time.perf_counter(), time.process_time()


def since(t):
    w, c = clocks()
    return 1000.0 * (w - t[0]), 1000.0 * (c - t[1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--product", default=str(ROOT / "products" / "desktop_pc.yaml"))
    ap.add_argument("--item", default="ram1")
    ap.add_argument("--tool", default="gripper")
    ap.add_argument("--size", type=int, nargs=2, default=(1000, 700), help="3D view size in pixels")
    ap.add_argument("--play-seconds", type=float, default=20.0)
    args = ap.parse_args(argv)

    from PySide6.QtCore import QCoreApplication, QSettings, Qt

    QCoreApplication.setAttribute(Qt.ApplicationAttribute.AA_ShareOpenGLContexts)
    from PySide6.QtWidgets import QApplication

    app = QApplication([sys.argv[0]])
    from disasm_gui.app.view3d import View3D
    from disasm_gui.core.loading import load_product
    from disasm_gui.core.servo import scene as sc
    from disasm_gui.core.servo.robotgeometry import robot_geometry
    from disasm_gui.core.servo.servo import run_servo
    from disasm_gui.core.servo.tasks import make_task

    product = load_product(args.product)
    task = make_task(product, args.item, args.tool)
    traj = run_servo(task)
    print(f"{Path(args.product).name}: {args.item} with {args.tool}, {traj.samples} samples, "
          f"converged {traj.converged}")

    t = clocks()
    geometry = robot_geometry(task.robot) if task.robot is not None else None
    w, c = since(t)
    print(f"robot geometry: {w:.1f} ms ({c:.1f} ms CPU), {len(geometry.shapes) if geometry else 0} shapes")
    t = clocks()
    scene = sc.trajectory_scene(traj, task, geometry)
    w, c = since(t)
    print(f"trajectory scene: {w:.1f} ms ({c:.1f} ms CPU) for {scene.samples} samples")

    view = View3D()
    if not view.available:
        print(f"no 3D view here: {view.reason}")
        return 1
    view.resize(*args.size)
    view.show()
    for _ in range(10):
        app.processEvents()
        time.sleep(0.02)
    t = clocks()
    view.set_product(product)
    view.set_trajectory(traj, task)
    w, c = since(t)
    print(f"view: product + trajectory loaded in {w:.1f} ms ({c:.1f} ms CPU), "
          f"{len(view.meshes)} items, {len(view._arm_items)} arm shapes")
    app.processEvents()
    frame_w, frame_c = [], []
    view.view.paint_ms.clear()
    for k in range(traj.samples):
        t = clocks()
        view.set_sample(k)
        view.view.grabFramebuffer()
        w, c = since(t)
        frame_w.append(w)
        frame_c.append(c)
    paint = list(view.view.paint_ms)
    print(f"view alone, {args.size[0]}x{args.size[1]} px: per frame median {statistics.median(frame_w):.1f} ms "
          f"(CPU {statistics.median(frame_c):.1f} ms), worst {max(frame_w):.1f} ms; "
          f"paintGL median {statistics.median(paint):.1f} ms over {len(paint)} paints")
    view.close()

    from disasm_gui.app.mainwindow import MainWindow
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        settings = QSettings(str(Path(tmp) / "s.ini"), QSettings.IniFormat)
        win = MainWindow(settings=settings, servo_costs=False)
        win.resize(1800, 1100)
        win.show()
        win.open_path(args.product, ask=False)
        pp = win.plan_panels
        pp.view.show_trajectory(args.item, args.tool)
        start = time.perf_counter()
        while pp.servo.traj is None and time.perf_counter() - start < 60:
            app.processEvents()
            time.sleep(0.01)
        for tab in (pp.view, pp.scene3d):
            win.tabs.setCurrentWidget(tab)
            for _ in range(20):
                app.processEvents()
                time.sleep(0.01)
            v = pp.scene3d.view
            v.paint_ms.clear()
            v.paint_times.clear()
            pp.servo.seek(0)
            pp.servo.play()
            t = clocks()
            while pp.servo.is_playing() and time.perf_counter() - t[0] < args.play_seconds:
                app.processEvents()
            w, c = since(t)
            shown = pp.servo.k + 1
            pp.servo.pause()
            name = "3D tab" if tab is pp.scene3d else "Plan tab"
            line = (f"playing in the main window, {name} shown (1x, servo dt {product.servo.dt} s): "
                    f"{shown} samples in {w / 1000:.2f} s ({c / 1000:.2f} s CPU) = "
                    f"{w / shown:.1f} ms per sample shown")
            pt = list(v.paint_times)
            if len(pt) > 2:
                gaps = [1000.0 * (b - a) for a, b in zip(pt, pt[1:])]
                line += (f"; 3D frame interval median {statistics.median(gaps):.1f} ms, paintGL median "
                         f"{statistics.median(v.paint_ms):.1f} ms over {len(v.paint_ms)} paints")
            print(line)
        pp.servo.pause()
        win.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
