"""The servo playback panel: one visual-servoing trajectory (SPEC §3) played back.

Left, the image plane in pixels (the camera's width × height, y down): behind it the
simulated camera frame drawn by OpenCV (``core.servo.render``: the work table, the items with a
pose, the servoed item highlighted), on top the current features, the desired features
and each feature's trace so far. Right, against the iteration: ω_r, ω_v and ω (log scale,
they differ by orders of magnitude) with C_r = min ω marked; the camera velocity; the arm's
joint angles. A cursor at the current sample runs through all three and can be dragged.

Playback (play, pause, step, speed, slider) is driven by a QTimer of the main thread;
speed 1× plays the trajectory in its own time (one sample per ``servo.dt`` seconds).
A failed trajectory shows its reason where it failed: next to the features in the image
and as a line at its last sample in the plots.

The image plane is servoimage.ImagePlane, the plots servoplots.ServoPlots, the transport
servotransport.Transport; this panel holds them, plays back and exports.

The panel only shows trajectories. It does not compute them: picking an item and a tool
in its combos emits ``requestTrajectory(item, tool)``; whoever owns the trajectories (the
plan view) answers with ``show_trajectory``.
"""

from __future__ import annotations

import math

import numpy as np
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QMenu, QSizePolicy, QSplitter, QToolButton, QVBoxLayout, QWidget

from ..core.servo import render
from ..core.servo.servo import FAILURES
from ..core.servo.tasks import ServoInputError, resolve_camera
from .servoimage import ImagePlane
from .servoplots import ServoPlots
from .servotransport import Transport
from .windowstate import SPLITTER_HANDLE
from .worker import Worker

TICK_MS = 40


class ServoPanel(QWidget):
    requestTrajectory = Signal(str, str)  # item, tool picked in the combos
    frameChanged = Signal(int)  # the sample shown
    videoWritten = Signal(str)  # a video export finished (its path)
    offendersShown = Signal(object)  # the set of SPEC §7 offender ids of the trajectory shown

    def __init__(self, parent=None):
        super().__init__(parent)
        self.product = None
        self.traj = None
        self.cost = None
        self.offences = []  # SPEC §7 offenders of the trajectory shown (core servo.offenders.Offence)
        self.offences_known = False  # whether the caller gave them (the 3D view computes them if not)
        self.k = 0
        self.speed = 1.0
        self._carry = 0.0
        self._scene = None
        self._camera = None
        self.ask_path = None  # tests set it: (title, suggested name, filter) -> path or None
        self.worker = Worker(self)  # video export
        self.messages = []  # what the panel reported (export done, export failed)

        self.timer = QTimer(self)
        self.timer.setInterval(TICK_MS)
        self.timer.timeout.connect(self._tick)

        self._make_ui()
        self.clear("No trajectory: select a plan step, or pick an item and a tool.")

    # --- construction ---------------------------------------------------------------------------
    def _make_ui(self):
        top = QHBoxLayout()
        self.item_combo = QComboBox()
        self.item_combo.setToolTip("the item moved (items with a pose)")
        self.item_combo.setSizeAdjustPolicy(QComboBox.AdjustToContents)
        self.tool_combo = QComboBox()
        self.tool_combo.setToolTip("the tool (its standoff and yaw shape the goal camera pose)")
        self.item_combo.activated.connect(lambda _i: self._on_pick())
        self.tool_combo.activated.connect(lambda _i: self._on_pick())
        top.addWidget(QLabel("Item:"))
        top.addWidget(self.item_combo)
        top.addWidget(QLabel("Tool:"))
        top.addWidget(self.tool_combo)
        self.summary = QLabel()
        self.summary.setTextInteractionFlags(Qt.TextSelectableByMouse)
        self.summary.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Preferred)
        top.addWidget(self.summary, 1)
        self.export_button = QToolButton()
        self.export_button.setText("Export")
        self.export_button.setPopupMode(QToolButton.InstantPopup)
        menu = QMenu(self.export_button)
        self.act_export_plots = menu.addAction("Plots as PNG…", self.export_plots_dialog)
        self.act_export_image = menu.addAction("Image plane as PNG…", self.export_image_dialog)
        self.act_export_video = menu.addAction("Playback as video…", self.export_video_dialog)
        self.act_export_json = menu.addAction("Trajectory as JSON (disasm-servo/1)…", self.export_json_dialog)
        self.export_button.setMenu(menu)
        top.addWidget(self.export_button)

        self.image = ImagePlane()
        self.image.setMinimumSize(220, 200)
        self.plots = ServoPlots()
        self.plots.seekRequested.connect(self.seek)
        split = QSplitter(Qt.Horizontal)
        split.setHandleWidth(SPLITTER_HANDLE)
        split.setChildrenCollapsible(False)
        split.addWidget(self.image)
        split.addWidget(self.plots)
        split.setStretchFactor(0, 5)
        split.setStretchFactor(1, 4)
        self.splitter = split

        self.transport = Transport()
        self.transport.seekRequested.connect(self.seek)
        self.transport.stepRequested.connect(self.step)
        self.transport.toggleRequested.connect(self.toggle)
        self.transport.toEndRequested.connect(lambda: self.seek(self.last()))
        self.transport.speedChosen.connect(self.set_speed)

        lay = QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        lay.addLayout(top)
        lay.addWidget(split, 1)
        lay.addWidget(self.transport)

    # --- input ----------------------------------------------------------------------------------
    def set_product(self, product) -> None:
        """The product trajectories come from (fills the item and tool choices)."""
        self.product = product
        self._scene = None
        self._camera = None
        keep_item, keep_tool = self.item_combo.currentData(), self.tool_combo.currentData()
        self.item_combo.blockSignals(True)
        self.tool_combo.blockSignals(True)
        self.item_combo.clear()
        self.tool_combo.clear()
        if product is not None:
            for kind, group in (("component", product.components), ("fastener", product.fasteners),
                                ("subassembly", product.subassemblies)):
                for it in group:
                    if it.pose is not None:
                        self.item_combo.addItem(it.id, it.id)
                        self.item_combo.setItemData(self.item_combo.count() - 1, f"{kind} {it.name}", Qt.ToolTipRole)
            for t in product.tools:
                self.tool_combo.addItem(t.id, t.id)
        self._set_combo(self.item_combo, keep_item)
        self._set_combo(self.tool_combo, keep_tool)
        self.item_combo.blockSignals(False)
        self.tool_combo.blockSignals(False)

    @staticmethod
    def _set_combo(combo, value):
        i = combo.findData(value)
        if i >= 0:
            combo.setCurrentIndex(i)

    def follow_selection(self, item_id) -> None:
        """The item selected in the window: the Item choice follows it (items with a pose) and,
        when it is not the one shown, its trajectory with the chosen tool is asked for."""
        i = self.item_combo.findData(item_id)
        if i < 0:
            return
        self.item_combo.setCurrentIndex(i)
        if self.traj is None or self.traj.item != item_id:
            self._on_pick()

    def _on_pick(self):
        item, tool = self.item_combo.currentData(), self.tool_combo.currentData()
        if item is not None and tool is not None:
            self.requestTrajectory.emit(item, tool)

    def clear(self, message: str = "") -> None:
        """Show no trajectory, with a message."""
        self.pause()
        self.traj = None
        self.cost = None
        self.k = 0
        self.summary.setText(message)
        self.image.reset()
        self.plots.reset()
        self.plots.set_offences([])
        if self.offences:
            self.offences = []
            self.offendersShown.emit(set())
        self.transport.set_range(0)
        self.transport.position_label.setText("")
        self._enable_controls(False)
        camera = self.camera()
        W = float(camera.width) if camera is not None else 640.0
        H = float(camera.height) if camera is not None else 480.0
        self.image.frame_to(W, H)

    def show_message(self, message: str) -> None:
        """A line above the plots (computing..., no pose...) without dropping the trajectory."""
        self.summary.setText(message)

    def show_trajectory(self, traj, cost=None, product=None, offences=None) -> None:
        """Load a trajectory (a core servo.Trajectory) and its SPEC §7 offences (a list of
        core servo.offenders.Offence) and show its first sample."""
        if product is not None and product is not self.product:
            self.set_product(product)
        self.pause()
        self.traj = traj
        self.cost = cost
        self.offences = list(offences or ())
        self.offences_known = offences is not None  # None: the caller did not check
        self.k = 0
        self._carry = 0.0
        self._set_combo(self.item_combo, traj.item)
        self._set_combo(self.tool_combo, traj.tool)
        camera = self.camera()
        self.image.frame_to(float(camera.width), float(camera.height),
                            f"image plane ({camera.width} × {camera.height} px, y down)")
        self.summary.setText(self.describe())
        self.summary.setToolTip(self.describe())
        self.image.load(traj)
        self.plots.load(traj)
        self.plots.set_offences(self.offences)
        self.offendersShown.emit({o.item for o in self.offences})
        self.transport.set_range(traj.samples - 1)
        self._enable_controls(traj.samples > 1)
        self._update_frame()

    def _enable_controls(self, on: bool) -> None:
        self.transport.set_enabled(on)
        has = self.traj is not None
        self.act_export_plots.setEnabled(has)
        self.act_export_image.setEnabled(has)
        self.act_export_video.setEnabled(has and self.traj.samples > 0)
        self.act_export_json.setEnabled(has)

    def camera(self):
        if self._camera is None and self.product is not None:
            try:
                self._camera = resolve_camera(self.product)
            except ServoInputError:
                self._camera = self.product.camera
        return self._camera

    def scene(self):
        if self._scene is None and self.product is not None:
            self._scene = render.scene_items(self.product)
        return self._scene or []

    def describe(self) -> str:
        """One line on the trajectory shown."""
        t = self.traj
        if t is None:
            return ""
        head = f"<b>{t.item}</b> with <b>{t.tool}</b>: "
        if t.converged:
            head += f"converged in {t.iterations} steps"
        else:
            reason = FAILURES.get(t.failure, t.failure or "failed")
            head += f"<span style='color:#c00'><b>FAILED</b> ({t.failure}) after {t.iterations} steps: {reason}</span>"
        if t.c_r is not None:
            head += f" · C_r = {t.c_r:.4g}"
        if self.cost is not None:
            head += " · servo cost " + (f"{self.cost:.4g}" if math.isfinite(self.cost) else "∞ (tool unusable)")
        if self.offences:
            head += (" · <span style='color:#e06e00'>offenders (SPEC §7): "
                     + "; ".join(o.reason() for o in self.offences) + "</span>")
        return head

    # --- playback -------------------------------------------------------------------------------
    def last(self) -> int:
        return max(0, self.traj.samples - 1) if self.traj is not None else 0

    def is_playing(self) -> bool:
        return self.timer.isActive()

    def play(self) -> None:
        if self.traj is None or self.traj.samples < 2:
            return
        if self.k >= self.last():
            self.seek(0)
        self._carry = 0.0
        self.timer.start()
        self.transport.set_playing(True)

    def pause(self) -> None:
        self.timer.stop()
        self.transport.set_playing(False)

    def toggle(self) -> None:
        self.pause() if self.is_playing() else self.play()

    def set_speed(self, speed: float) -> None:
        self.speed = float(speed)
        self.transport.set_speed(self.speed)

    def step(self, n: int = 1) -> None:
        self.pause()
        self.seek(self.k + int(n))

    def seek(self, k: int) -> None:
        if self.traj is None:
            return
        k = int(np.clip(k, 0, self.last()))
        if k == self.k and self.transport.slider.value() == k and self.image.frame_item.image is not None:
            return
        self.k = k
        self.transport.set_position(k)
        self._update_frame()

    def samples_per_tick(self) -> float:
        dt = float(self.product.servo.dt) if self.product is not None and self.product.servo.dt > 0 else 0.04
        return self.speed * (TICK_MS / 1000.0) / dt

    def _tick(self) -> None:
        if self.traj is None:
            self.pause()
            return
        self._carry += self.samples_per_tick()
        n = int(self._carry)
        if n <= 0:
            return
        self._carry -= n
        self.seek(min(self.k + n, self.last()))
        if self.k >= self.last():
            self.pause()

    def keyPressEvent(self, event):
        if event.key() == Qt.Key_Space:
            self.toggle()
        elif event.key() == Qt.Key_Right:
            self.step(1)
        elif event.key() == Qt.Key_Left:
            self.step(-1)
        else:
            super().keyPressEvent(event)

    # --- drawing --------------------------------------------------------------------------------
    def frame_image(self, k: int) -> np.ndarray:
        """The OpenCV camera frame (BGR) behind sample k: the scene, without the overlays."""
        camera = self.camera()
        t = self.traj
        wMc = t.camera_poses[k] if len(t.camera_poses) > k else None
        return render.render_frame(camera, wMc, self.scene(), target=t.item)

    def _update_frame(self) -> None:
        t = self.traj
        if t is None:
            return
        k = self.k
        n = t.samples
        camera = self.camera()
        img = self.frame_image(k) if n else render.render_frame(camera, None)
        err = self.image.show_sample(t, k, img, float(camera.width), float(camera.height))
        self.image.show_offences(t, k, self.offences)
        self.plots.set_cursor(k)
        if n:
            self.transport.position_label.setText(
                f"sample {k}/{n - 1} · t = {k * self._dt():.2f} s · max error {err:.1f} px · ω = {t.omega[k]:.4g}")
        else:
            self.transport.position_label.setText("no samples")
        self.frameChanged.emit(k)

    def _dt(self) -> float:
        return float(self.product.servo.dt) if self.product is not None else 0.04

    # --- export -----------------------------------------------------------------------------------
    def export_plots(self, path, width: int = 1200) -> str:
        from .exporting import export_png

        return export_png(self.plots.scene(), path, width)

    def export_image(self, path, width: int = 1280) -> str:
        from .exporting import export_png

        return export_png(self.image.getPlotItem(), path, width)

    def _ask(self, title, name, filt):
        if self.ask_path is not None:
            return self.ask_path(title, name, filt)
        from PySide6.QtWidgets import QFileDialog

        path, _ = QFileDialog.getSaveFileName(self, title, name, filt)
        return path or None

    def _stem(self) -> str:
        return f"servo-{self.traj.item}-{self.traj.tool}" if self.traj is not None else "servo"

    def export_plots_dialog(self):
        path = self._ask("Export plots", f"{self._stem()}-plots.png", "PNG images (*.png)")
        if path:
            self.export_plots(path)
        return path

    def export_image_dialog(self):
        path = self._ask("Export the image plane", f"{self._stem()}-image.png", "PNG images (*.png)")
        if path:
            self.export_image(path)
        return path

    def export_video_dialog(self):
        path = self._ask("Export the playback as a video", f"{self._stem()}.avi",
                         "Videos (*.avi *.mp4);;All files (*)")
        if path:
            self.export_video(path)
        return path

    def export_json(self, path) -> dict:
        """Write the trajectory shown as SPEC §5's disasm-servo/1 JSON, byte for byte what
        ``disasm servo --json`` writes for the same item and tool; returns the document."""
        from .exporting import export_trajectory

        return export_trajectory(self.traj, self.cost, path, self.offences)

    def export_json_dialog(self):
        path = self._ask("Export the trajectory", f"{self._stem()}.json", "Servo JSON (*.json)")
        if path:
            from .exporting import ExportError

            try:
                self.export_json(path)
            except ExportError as exc:
                self._report(f"export failed: {exc}")
                return None
            self._report(f"wrote {path}")
        return path

    def export_video(self, path, fps: float | None = None, stride: int = 1):
        """Render the playback to a video in the background (OpenCV); returns the Task."""
        from .exporting import export_video

        if self.traj is None or self.product is None:
            return None
        if fps is None:  # the trajectory's own time at 1×
            fps = min(60.0, max(1.0, 1.0 / self._dt()))
        traj, product = self.traj, self.product
        side_view = getattr(self, "side_view", None)  # the 3D view (planpanels sets it)
        if side_view is not None and side_view.can_render():
            return self._export_video_beside(side_view, path, fps, stride)
        task = self.worker.start("video", export_video, product, traj, str(path), fps, stride)
        task.progress.connect(lambda f, _m: self.show_message(f"writing {path}: {100 * f:.0f} %"))
        task.finished.connect(lambda n: self._video_done(path, n))
        task.failed.connect(lambda exc: self._report(f"video export failed: {exc}"))
        task.cancelled.connect(lambda _r: self._report("video export cancelled"))
        return task

    def _export_video_beside(self, side_view, path, fps, stride):
        """The video with the 3D view beside the camera image: OpenGL draws in this (the GUI)
        thread, so this runs here, frame by frame, keeping the window responsive."""
        from PySide6.QtWidgets import QApplication

        from ..core.progress import TaskState
        from .exporting import ExportError, export_video

        height = int(self.camera().height)
        k_now = self.k
        state = TaskState()

        def side(k):
            self.show_message(f"writing {path}: sample {k + 1}/{self.traj.samples}")
            QApplication.processEvents()
            return side_view.frame_bgr(k, height)

        try:
            frames = export_video(self.product, self.traj, str(path), fps, stride, state=state, side=side)
        except ExportError as exc:
            self._report(f"video export failed: {exc}")
            return None
        finally:
            side_view.set_sample(k_now)
        self._video_done(path, frames)
        return None

    def _video_done(self, path, frames):
        self._report(f"wrote {path} ({frames} frames)")
        self.videoWritten.emit(str(path))

    def _report(self, message):
        self.messages.append(message)
        self.summary.setText(self.describe() + " · " + message if self.traj is not None else message)

    def shutdown(self) -> None:
        """Stop playback and background work (the window is closing)."""
        self.pause()
        self.worker.shutdown()
