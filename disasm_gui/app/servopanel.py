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

The panel only shows trajectories. It does not compute them: picking an item and a tool
in its combos emits ``requestTrajectory(item, tool)``; whoever owns the trajectories (the
plan view) answers with ``show_trajectory``.
"""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRectF, Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QComboBox, QHBoxLayout, QLabel, QMenu, QSizePolicy, QSlider, QSplitter, QStyle, QToolButton,
    QVBoxLayout, QWidget,
)

from ..core.servo import render
from ..core.servo.servo import FAILURES
from ..core.servo.tasks import ServoInputError, resolve_camera
from .worker import Worker

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
TICK_MS = 40
OMEGA_PENS = {
    "omega_r": pg.mkPen((40, 110, 220), width=1.5),
    "omega_v": pg.mkPen((230, 130, 20), width=1.5),
    "omega": pg.mkPen((20, 20, 20), width=2.5),
}
VELOCITY_NAMES = ("vx", "vy", "vz", "ωx", "ωy", "ωz")
VELOCITY_COLOURS = ((200, 40, 40), (40, 150, 40), (40, 80, 220), (230, 140, 30), (150, 60, 190), (30, 170, 180))
JOINT_COLOURS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                 (140, 86, 75), (227, 119, 194), (127, 127, 127))
FAIL_COLOUR = (210, 30, 30)
DESIRED_COLOUR = tuple(reversed(render.DESIRED))


def feature_colour(j: int) -> tuple:
    """The RGB colour of feature j (the BGR colours core.servo.render uses, turned around)."""
    b, g, r = render.FEATURE_COLOURS[j % len(render.FEATURE_COLOURS)]
    return (r, g, b)


def _legend_title(entries) -> str:
    """A plot title naming its curves in their colours (instead of a legend over the data)."""
    parts = []
    for name, rgb in entries:
        r, g, b = rgb[:3]
        parts.append(f"<span style='color:#{r:02x}{g:02x}{b:02x}'>&#9632; {name}</span>")
    return " &nbsp; ".join(parts)


def _style_plot(plot: pg.PlotItem, left: str, bottom: str = "iteration"):
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.setLabel("left", left)
    plot.setLabel("bottom", bottom)
    plot.getAxis("left").setWidth(54)
    plot.getAxis("left").enableAutoSIPrefix(False)
    plot.getAxis("left").setStyle(maxTickLevel=0)  # major ticks only: log axes stay readable
    plot.setMenuEnabled(False)


class ServoPanel(QWidget):
    requestTrajectory = Signal(str, str)  # item, tool picked in the combos
    frameChanged = Signal(int)  # the sample shown
    videoWritten = Signal(str)  # a video export finished (its path)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.product = None
        self.traj = None
        self.cost = None
        self.k = 0
        self.speed = 1.0
        self._carry = 0.0
        self._scene = None
        self._camera = None
        self._log_omega = True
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
        st = self.style()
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
        self.export_button.setMenu(menu)
        top.addWidget(self.export_button)

        # the image plane
        self.image_widget = pg.PlotWidget(background="w")
        ip = self.image_widget.getPlotItem()
        ip.setMenuEnabled(False)
        ip.setLabel("bottom", "u (px)")
        ip.setLabel("left", "v (px)")
        ip.setTitle("image plane")
        vb = ip.getViewBox()
        vb.invertY(True)
        vb.setAspectLocked(True)
        self.frame_item = pg.ImageItem(axisOrder="row-major")
        ip.addItem(self.frame_item)
        self.border = pg.PlotDataItem(pen=pg.mkPen((90, 90, 90), width=1))
        ip.addItem(self.border)
        self.trace_items = []
        self.desired_item = pg.ScatterPlotItem(symbol="+", size=16, pen=pg.mkPen(DESIRED_COLOUR, width=2.5),
                                               brush=None, name="desired")
        self.current_item = pg.ScatterPlotItem(symbol="o", size=11, pen=pg.mkPen("w", width=1.2), name="current")
        ip.addItem(self.desired_item)
        ip.addItem(self.current_item)
        self.fail_text = pg.TextItem(color=FAIL_COLOUR, anchor=(0.5, 1.0), fill=pg.mkBrush(255, 255, 255, 215),
                                     border=pg.mkPen(FAIL_COLOUR))
        self.fail_text.setZValue(20)
        ip.addItem(self.fail_text)
        self.image_message = pg.TextItem(color=(240, 240, 240), anchor=(0.5, 0.5))
        ip.addItem(self.image_message)

        # the curves
        self.plots_widget = pg.GraphicsLayoutWidget()
        self.plots_widget.setBackground("w")
        self.omega_plot = self.plots_widget.addPlot(row=0, col=0)
        _style_plot(self.omega_plot, "ω (log)")
        self.omega_plot.setTitle(_legend_title([("ω_r (arm)", OMEGA_PENS["omega_r"].color().getRgb()),
                                                ("ω_v (camera)", OMEGA_PENS["omega_v"].color().getRgb()),
                                                ("ω = k_r·ω_r + k_v·ω_v", OMEGA_PENS["omega"].color().getRgb()),
                                                ("C_r = min ω", (200, 0, 0))]), size="9pt")
        self.omega_curves = {
            "omega_r": self.omega_plot.plot(pen=OMEGA_PENS["omega_r"], name="ω_r (arm)", antialias=True),
            "omega_v": self.omega_plot.plot(pen=OMEGA_PENS["omega_v"], name="ω_v (camera)", antialias=True),
            "omega": self.omega_plot.plot(pen=OMEGA_PENS["omega"], name="ω = k_r·ω_r + k_v·ω_v", antialias=True),
        }
        self.cr_line = pg.InfiniteLine(angle=0, pen=pg.mkPen((200, 0, 0), width=1.5, style=Qt.DashLine),
                                       label="C_r", labelOpts={"position": 0.55, "color": (200, 0, 0),
                                                               "anchors": [(0.5, 0), (0.5, 0)]})
        self.omega_plot.addItem(self.cr_line, ignoreBounds=True)
        self.cr_point = pg.ScatterPlotItem(symbol="o", size=9, pen=pg.mkPen((200, 0, 0), width=1.5), brush=None)
        self.omega_plot.addItem(self.cr_point)

        self.velocity_plot = self.plots_widget.addPlot(row=1, col=0)
        _style_plot(self.velocity_plot, "velocity")
        self.velocity_plot.setTitle("camera velocity (m/s, rad/s): "
                                    + _legend_title(list(zip(VELOCITY_NAMES, VELOCITY_COLOURS))), size="9pt")
        self.velocity_curves = [
            self.velocity_plot.plot(pen=pg.mkPen(c, width=1.5), name=n, antialias=True)
            for n, c in zip(VELOCITY_NAMES, VELOCITY_COLOURS)
        ]
        self.joint_plot = self.plots_widget.addPlot(row=2, col=0)
        _style_plot(self.joint_plot, "angle (rad)")
        self.joint_curves = []
        self.joint_message = pg.TextItem(color=(90, 90, 90), anchor=(0.5, 0.5))
        self.joint_plot.addItem(self.joint_message, ignoreBounds=True)
        self.velocity_plot.setXLink(self.omega_plot)
        self.joint_plot.setXLink(self.omega_plot)

        self.cursors = []
        for plot in (self.omega_plot, self.velocity_plot, self.joint_plot):
            line = pg.InfiniteLine(angle=90, movable=True, pen=pg.mkPen((60, 60, 60), width=1.2),
                                   hoverPen=pg.mkPen((0, 120, 215), width=2.5))
            line.sigDragged.connect(lambda ln: self.seek(int(round(ln.value()))))
            plot.addItem(line, ignoreBounds=True)
            self.cursors.append(line)
        self.fail_lines = []
        for plot in (self.omega_plot, self.velocity_plot, self.joint_plot):
            line = pg.InfiniteLine(angle=90, pen=pg.mkPen(FAIL_COLOUR, width=2, style=Qt.DotLine),
                                   label="", labelOpts={"position": 0.2, "color": FAIL_COLOUR,
                                                        "anchors": [(1, 0), (1, 0)]})
            line.setVisible(False)
            plot.addItem(line, ignoreBounds=True)
            self.fail_lines.append(line)

        split = QSplitter(Qt.Horizontal)
        split.addWidget(self.image_widget)
        split.addWidget(self.plots_widget)
        split.setStretchFactor(0, 5)
        split.setStretchFactor(1, 4)

        # playback controls
        controls = QHBoxLayout()
        self.start_button = self._button(st.standardIcon(QStyle.SP_MediaSkipBackward), "To the first sample",
                                         lambda: self.seek(0))
        self.back_button = self._button(st.standardIcon(QStyle.SP_MediaSeekBackward), "One sample back",
                                        lambda: self.step(-1))
        self.play_button = self._button(st.standardIcon(QStyle.SP_MediaPlay), "Play / pause (space)", self.toggle)
        self.forward_button = self._button(st.standardIcon(QStyle.SP_MediaSeekForward), "One sample forward",
                                           lambda: self.step(1))
        self.end_button = self._button(st.standardIcon(QStyle.SP_MediaSkipForward), "To the last sample",
                                       lambda: self.seek(self.last()))
        for b in (self.start_button, self.back_button, self.play_button, self.forward_button, self.end_button):
            controls.addWidget(b)
        self.speed_combo = QComboBox()
        for s in SPEEDS:
            self.speed_combo.addItem(f"{s:g}×", s)
        self.speed_combo.setCurrentIndex(SPEEDS.index(1.0))
        self.speed_combo.setToolTip("playback speed (1× = the trajectory's own time, one sample per servo dt)")
        self.speed_combo.currentIndexChanged.connect(lambda i: self.set_speed(self.speed_combo.itemData(i)))
        controls.addWidget(self.speed_combo)
        self.slider = QSlider(Qt.Horizontal)
        self.slider.setMinimum(0)
        self.slider.valueChanged.connect(self._on_slider)
        controls.addWidget(self.slider, 1)
        self.position_label = QLabel()
        self.position_label.setMinimumWidth(280)
        controls.addWidget(self.position_label)

        lay = QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        lay.addLayout(top)
        lay.addWidget(split, 1)
        lay.addLayout(controls)

    def _button(self, icon, tip, slot):
        b = QToolButton()
        b.setIcon(icon)
        b.setToolTip(tip)
        b.setAutoRaise(True)
        b.clicked.connect(lambda _c=False: slot())
        return b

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
        self.frame_item.clear()
        self.border.setData([], [])
        for c in self.trace_items:
            c.setData([], [])
        self.current_item.setData([])
        self.desired_item.setData([])
        self.fail_text.setText("")
        self.fail_text.setVisible(False)
        self.image_message.setText("")
        for c in self.omega_curves.values():
            c.setData([], [])
        for c in self.velocity_curves + self.joint_curves:
            c.setData([], [])
        self.cr_line.setVisible(False)
        self.cr_point.setData([])
        for line in self.fail_lines:
            line.setVisible(False)
        self.joint_message.setText("")
        self.slider.blockSignals(True)
        self.slider.setMaximum(0)
        self.slider.setValue(0)
        self.slider.blockSignals(False)
        self.position_label.setText("")
        self._enable_controls(False)
        self._empty_ranges()

    def _empty_ranges(self) -> None:
        """Sensible axes with nothing to show: the image plane of the camera, ω over 0..100."""
        camera = self.camera()
        W = float(camera.width) if camera is not None else 640.0
        H = float(camera.height) if camera is not None else 480.0
        self.border.setData([0, W, W, 0, 0], [0, 0, H, H, 0])
        ip = self.image_widget.getPlotItem()
        ip.setXRange(0, W, padding=0.02)
        ip.setYRange(0, H, padding=0.02)
        self.omega_plot.setLogMode(y=False)
        self.omega_plot.setLabel("left", "ω")
        for plot, (low, high) in ((self.omega_plot, (0.0, 0.1)), (self.velocity_plot, (-0.05, 0.05)),
                                  (self.joint_plot, (-3.2, 3.2))):
            plot.setXRange(0, 100, padding=0.02)
            plot.setYRange(low, high, padding=0.02)

    def show_message(self, message: str) -> None:
        """A line above the plots (computing..., no pose...) without dropping the trajectory."""
        self.summary.setText(message)

    def show_trajectory(self, traj, cost=None, product=None) -> None:
        """Load a trajectory (a core servo.Trajectory) and show its first sample."""
        if product is not None and product is not self.product:
            self.set_product(product)
        self.pause()
        self.traj = traj
        self.cost = cost
        self.k = 0
        self._carry = 0.0
        self._set_combo(self.item_combo, traj.item)
        self._set_combo(self.tool_combo, traj.tool)
        camera = self.camera()
        W, H = float(camera.width), float(camera.height)
        self.border.setData([0, W, W, 0, 0], [0, 0, H, H, 0])
        ip = self.image_widget.getPlotItem()
        ip.setXRange(0, W, padding=0.02)
        ip.setYRange(0, H, padding=0.02)
        ip.setTitle(f"image plane ({camera.width} × {camera.height} px, y down)", size="9pt")
        self.summary.setText(self.describe())
        self.summary.setToolTip(self.describe())
        n_feat = int(traj.desired_px.shape[0])
        while len(self.trace_items) < n_feat:
            j = len(self.trace_items)
            item = pg.PlotDataItem(pen=pg.mkPen(feature_colour(j), width=1.6), antialias=True)
            ip.addItem(item)
            self.trace_items.append(item)
        for j, item in enumerate(self.trace_items):
            item.setVisible(j < n_feat)
            item.setData([], [])
        self.desired_item.setData(pos=np.asarray(traj.desired_px, float))

        n = traj.samples
        x = np.arange(n)
        self._log_omega = bool(n) and bool(np.all(traj.omega > 0)) and bool(np.all(traj.omega_v > 0)) and (
            traj.omega_r is None or bool(np.all(traj.omega_r > 0)))
        self.omega_plot.setLogMode(y=self._log_omega)
        self.omega_plot.setLabel("left", "ω (log)" if self._log_omega else "ω")
        self.omega_curves["omega"].setData(x, traj.omega)
        self.omega_curves["omega_v"].setData(x, traj.omega_v)
        if traj.omega_r is not None:
            self.omega_curves["omega_r"].setData(x, traj.omega_r)
        else:
            self.omega_curves["omega_r"].setData([], [])
        if traj.c_r is not None and n:
            k_min = int(np.argmin(traj.omega))
            y = math.log10(traj.c_r) if self._log_omega else traj.c_r
            self.cr_line.setVisible(True)  # (a hidden label ignores its new text)
            self.cr_line.setValue(y)
            self.cr_line.label.setFormat(f"C_r = min ω = {traj.c_r:.4g} (iteration {k_min})")
            self.cr_point.setData([k_min], [y])
        else:
            self.cr_line.setVisible(False)
            self.cr_point.setData([])

        v = np.asarray(traj.camera_velocity, float).reshape(-1, 6)
        for i, c in enumerate(self.velocity_curves):
            c.setData(np.arange(v.shape[0]), v[:, i])
        for c in self.joint_curves:
            self.joint_plot.removeItem(c)
        self.joint_curves = []
        if traj.q is not None and len(traj.q):
            q = np.asarray(traj.q, float)
            for i in range(q.shape[1]):
                c = self.joint_plot.plot(np.arange(q.shape[0]), q[:, i],
                                         pen=pg.mkPen(JOINT_COLOURS[i % len(JOINT_COLOURS)], width=1.5),
                                         name=f"q{i + 1}", antialias=True)
                self.joint_curves.append(c)
            self.joint_plot.setTitle("joint angles: " + _legend_title(
                [(f"q{i + 1}", JOINT_COLOURS[i % len(JOINT_COLOURS)]) for i in range(q.shape[1])]), size="9pt")
            self.joint_message.setText("")
        else:
            self.joint_plot.setTitle("joint angles", size="9pt")
            self.joint_message.setText("free-flying camera: no joints" if traj.free_camera else "no samples")
            self.joint_message.setPos(0, 0)

        failed = not traj.converged
        for line in self.fail_lines:
            line.setVisible(failed and n > 0)
            line.setValue(max(0, n - 1))
        if failed and n > 0:
            self.fail_lines[0].label.setFormat(f"failed: {traj.failure}")
        for plot in (self.omega_plot, self.velocity_plot, self.joint_plot):
            plot.enableAutoRange()
        self.omega_plot.setXRange(0, max(1, n - 1), padding=0.02)

        self.slider.blockSignals(True)
        self.slider.setMaximum(max(0, n - 1))
        self.slider.setValue(0)
        self.slider.blockSignals(False)
        self._enable_controls(n > 1)
        self._update_frame()

    def _enable_controls(self, on: bool) -> None:
        for w in (self.start_button, self.back_button, self.play_button, self.forward_button, self.end_button,
                  self.slider, self.speed_combo):
            w.setEnabled(on)
        has = self.traj is not None
        self.act_export_plots.setEnabled(has)
        self.act_export_image.setEnabled(has)
        self.act_export_video.setEnabled(has and self.traj.samples > 0)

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
        self.play_button.setIcon(self.style().standardIcon(QStyle.SP_MediaPause))

    def pause(self) -> None:
        self.timer.stop()
        self.play_button.setIcon(self.style().standardIcon(QStyle.SP_MediaPlay))

    def toggle(self) -> None:
        self.pause() if self.is_playing() else self.play()

    def set_speed(self, speed: float) -> None:
        self.speed = float(speed)
        i = self.speed_combo.findData(self.speed)
        if i >= 0 and i != self.speed_combo.currentIndex():
            self.speed_combo.setCurrentIndex(i)

    def step(self, n: int = 1) -> None:
        self.pause()
        self.seek(self.k + int(n))

    def seek(self, k: int) -> None:
        if self.traj is None:
            return
        k = int(np.clip(k, 0, self.last()))
        if k == self.k and self.slider.value() == k and self.frame_item.image is not None:
            return
        self.k = k
        self.slider.blockSignals(True)
        self.slider.setValue(k)
        self.slider.blockSignals(False)
        self._update_frame()

    def _on_slider(self, value: int) -> None:
        self.seek(value)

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
        W, H = float(camera.width), float(camera.height)
        img = self.frame_image(k) if n else render.render_frame(camera, None)
        self.frame_item.setImage(np.ascontiguousarray(img[:, :, ::-1]), autoLevels=False, levels=(0, 255))
        self.frame_item.setRect(QRectF(-0.5, -0.5, W, H))  # pixel centres on integer coordinates
        self.image_message.setText("")
        if n:
            f = np.asarray(t.features_px[k], float)
            self.current_item.setData(pos=f, brush=[pg.mkBrush(feature_colour(j)) for j in range(len(f))])
            for j, item in enumerate(self.trace_items[: f.shape[0]]):
                item.setData(t.features_px[: k + 1, j, 0], t.features_px[: k + 1, j, 1])
            err = float(np.sqrt(((f - t.desired_px) ** 2).sum(-1)).max())
        else:
            self.current_item.setData([])
            err = float("nan")
            self.image_message.setText("no sample: the trajectory failed before its first sample")
            self.image_message.setPos(W / 2, H / 2)
        failed_here = (not t.converged) and (n == 0 or k == n - 1)
        if failed_here:
            if n:  # just above the features where they stopped
                last_f = np.asarray(t.features_px[-1], float)
                where = np.array([last_f[:, 0].mean(), last_f[:, 1].min() - 10.0])
            else:
                where = np.array([W / 2, H / 2 - 20])
            where = np.clip(where, [0.2 * W, 45.0], [0.8 * W, H - 5.0])
            self.fail_text.setText(f"FAILED: {t.failure}\n{t.failure_message or FAILURES.get(t.failure, '')}")
            self.fail_text.setPos(float(where[0]), float(where[1]))
            self.fail_text.setVisible(True)
        else:
            self.fail_text.setText("")
            self.fail_text.setVisible(False)
        for line in self.cursors:
            line.blockSignals(True)
            line.setValue(k)
            line.blockSignals(False)
        if n:
            omega = t.omega[k]
            self.position_label.setText(
                f"sample {k}/{n - 1} · t = {k * self._dt():.2f} s · max error {err:.1f} px · ω = {omega:.4g}")
        else:
            self.position_label.setText("no samples")
        self.frameChanged.emit(k)

    def _dt(self) -> float:
        return float(self.product.servo.dt) if self.product is not None else 0.04

    # --- export -----------------------------------------------------------------------------------
    def export_plots(self, path, width: int = 1200) -> str:
        from .exporting import export_png

        return export_png(self.plots_widget.scene(), path, width)

    def export_image(self, path, width: int = 1280) -> str:
        from .exporting import export_png

        return export_png(self.image_widget.getPlotItem(), path, width)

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

    def export_video(self, path, fps: float | None = None, stride: int = 1):
        """Render the playback to a video in the background (OpenCV); returns the Task."""
        from .exporting import export_video

        if self.traj is None or self.product is None:
            return None
        if fps is None:  # the trajectory's own time at 1×
            fps = min(60.0, max(1.0, 1.0 / self._dt()))
        traj, product = self.traj, self.product
        task = self.worker.start("video", export_video, product, traj, str(path), fps, stride)
        task.progress.connect(lambda f, _m: self.show_message(f"writing {path}: {100 * f:.0f} %"))
        task.finished.connect(lambda n: self._video_done(path, n))
        task.failed.connect(lambda exc: self._report(f"video export failed: {exc}"))
        task.cancelled.connect(lambda _r: self._report("video export cancelled"))
        return task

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
