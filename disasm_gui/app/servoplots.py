"""The servo playback's plots against the iteration (one shared axis, at the bottom): ω_r,
ω_v and ω (log scale: they differ by orders of magnitude) with C_r = min ω marked; the
camera velocity; the arm's joint angles. A cursor at the current sample runs through all
three and can be dragged; a failed trajectory gets a line at its last sample."""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal

from .servoimage import FAIL_COLOUR, OFFENCE_COLOUR

OMEGA_PENS = {
    "omega_r": pg.mkPen((40, 110, 220), width=1.5),
    "omega_v": pg.mkPen((230, 130, 20), width=1.5),
    "omega": pg.mkPen((20, 20, 20), width=2.5),
}
VELOCITY_NAMES = ("vx", "vy", "vz", "ωx", "ωy", "ωz")
VELOCITY_COLOURS = ((200, 40, 40), (40, 150, 40), (40, 80, 220), (230, 140, 30), (150, 60, 190), (30, 170, 180))
JOINT_COLOURS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                 (140, 86, 75), (227, 119, 194), (127, 127, 127))


def _legend_title(entries) -> str:
    """A plot title naming its curves in their colours (instead of a legend over the data)."""
    parts = []
    for name, rgb in entries:
        r, g, b = rgb[:3]
        parts.append(f"<span style='color:#{r:02x}{g:02x}{b:02x}'>&#9632; {name}</span>")
    return " &nbsp; ".join(parts)


def _style_plot(plot: pg.PlotItem, left: str, bottom: bool = True):
    """``bottom``: the iteration axis with its numbers and label; the plots above the last
    share its x range and keep only its grid lines, so their data get that height."""
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.setLabel("left", left)
    if bottom:
        plot.setLabel("bottom", "iteration")
    else:
        plot.getAxis("bottom").setStyle(showValues=False)
    plot.getAxis("left").setWidth(54)
    plot.getAxis("left").enableAutoSIPrefix(False)
    plot.getAxis("left").setStyle(maxTickLevel=0)  # major ticks only: log axes stay readable
    plot.setMenuEnabled(False)


# px, each plot with its title and axes: the last one also holds the iteration axis
PLOT_MIN_HEIGHTS = (85, 85, 120)


class ServoPlots(pg.GraphicsLayoutWidget):
    seekRequested = Signal(int)  # a cursor was dragged to this sample

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setBackground("w")
        self.omega_plot = self.addPlot(row=0, col=0)
        _style_plot(self.omega_plot, "ω (log)", bottom=False)
        # short titles: a title wider than the plots widget pushes the plots out of it
        self.omega_plot.setTitle(_legend_title([("ω_r arm", OMEGA_PENS["omega_r"].color().getRgb()),
                                                ("ω_v camera", OMEGA_PENS["omega_v"].color().getRgb()),
                                                ("ω", OMEGA_PENS["omega"].color().getRgb()),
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

        self.velocity_plot = self.addPlot(row=1, col=0)
        _style_plot(self.velocity_plot, "m/s, rad/s", bottom=False)
        self.velocity_plot.setTitle(_legend_title(list(zip(VELOCITY_NAMES, VELOCITY_COLOURS))), size="9pt")
        self.velocity_curves = [
            self.velocity_plot.plot(pen=pg.mkPen(c, width=1.5), name=n, antialias=True)
            for n, c in zip(VELOCITY_NAMES, VELOCITY_COLOURS)
        ]
        self.joint_plot = self.addPlot(row=2, col=0)
        _style_plot(self.joint_plot, "q (rad)")
        self.joint_curves = []
        self.joint_message = pg.TextItem(color=(90, 90, 90), anchor=(0.5, 0.5))
        self.joint_plot.addItem(self.joint_message, ignoreBounds=True)
        self.velocity_plot.setXLink(self.omega_plot)
        self.joint_plot.setXLink(self.omega_plot)

        self.cursors = []
        for plot in self.plots():
            line = pg.InfiniteLine(angle=90, movable=True, pen=pg.mkPen((60, 60, 60), width=1.2),
                                   hoverPen=pg.mkPen((0, 120, 215), width=2.5))
            line.sigDragged.connect(lambda ln: self.seekRequested.emit(int(round(ln.value()))))
            plot.addItem(line, ignoreBounds=True)
            self.cursors.append(line)
        self.fail_lines = []
        for plot in self.plots():
            line = pg.InfiniteLine(angle=90, pen=pg.mkPen(FAIL_COLOUR, width=2, style=Qt.DotLine),
                                   label="", labelOpts={"position": 0.2, "color": FAIL_COLOUR,
                                                        "anchors": [(1, 0), (1, 0)]})
            line.setVisible(False)
            plot.addItem(line, ignoreBounds=True)
            self.fail_lines.append(line)

        for row, (plot, height) in enumerate(zip(self.plots(), PLOT_MIN_HEIGHTS)):
            plot.setMinimumHeight(height)  # each readable: below this its ticks overlap, its title is cut
            self.ci.layout.setRowStretchFactor(row, height)
        self.setMinimumHeight(sum(PLOT_MIN_HEIGHTS) + 2 * 9 + 2 * 6)  # the layout's margins and spacing
        self._fit_titles()

    def _fit_titles(self) -> None:
        """At least as wide as the widest title and its axis: narrower, pyqtgraph lays the
        plots out wider than the widget and their right part is cut off."""
        widest = max(p.titleLabel.minimumWidth() for p in self.plots())
        self.setMinimumWidth(int(widest + self.omega_plot.getAxis("left").width() + 40))

    def plots(self) -> tuple:
        return (self.omega_plot, self.velocity_plot, self.joint_plot)

    def reset(self) -> None:
        """No curves, and sensible empty axes: ω over 0..100. (Not ``clear``: pyqtgraph's
        GraphicsLayoutWidget sets its own ``clear`` on each instance, which removes the plots.)"""
        for c in self.omega_curves.values():
            c.setData([], [])
        for c in self.velocity_curves + self.joint_curves:
            c.setData([], [])
        self.cr_line.setVisible(False)
        self.cr_point.setData([])
        for line in self.fail_lines:
            line.setVisible(False)
        self.joint_message.setText("")
        self.omega_plot.setLogMode(y=False)
        self.omega_plot.setLabel("left", "ω")
        for plot, (low, high) in ((self.omega_plot, (0.0, 0.1)), (self.velocity_plot, (-0.05, 0.05)),
                                  (self.joint_plot, (-3.2, 3.2))):
            plot.setXRange(0, 100, padding=0.02)
            plot.setYRange(low, high, padding=0.02)

    def load(self, traj) -> None:
        """Draw a trajectory's curves (a core servo.Trajectory)."""
        n = traj.samples
        x = np.arange(n)
        log_omega = bool(n) and bool(np.all(traj.omega > 0)) and bool(np.all(traj.omega_v > 0)) and (
            traj.omega_r is None or bool(np.all(traj.omega_r > 0)))
        self.omega_plot.setLogMode(y=log_omega)
        self.omega_plot.setLabel("left", "ω (log)" if log_omega else "ω")
        self.omega_curves["omega"].setData(x, traj.omega)
        self.omega_curves["omega_v"].setData(x, traj.omega_v)
        if traj.omega_r is not None:
            self.omega_curves["omega_r"].setData(x, traj.omega_r)
        else:
            self.omega_curves["omega_r"].setData([], [])
        if traj.c_r is not None and n:
            k_min = int(np.argmin(traj.omega))
            y = math.log10(traj.c_r) if log_omega else traj.c_r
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
            self.joint_plot.setTitle("joints: " + _legend_title(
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
        self._fit_titles()
        for plot in self.plots():
            plot.enableAutoRange()
        self.omega_plot.setXRange(0, max(1, n - 1), padding=0.02)

    def set_offences(self, offences) -> None:
        """SPEC §7: a line at the first sample of each offence (occlusion or collision), named
        on the ω plot; none for an empty list."""
        for plot, line in getattr(self, "offence_lines", []):
            plot.removeItem(line)
        self.offence_lines = []
        for o in offences or ():
            for what, hit in (("hides feature", o.occludes), ("is hit by", o.collides)):
                if hit is None:
                    continue
                detail = f"{hit.feature}" if what == "hides feature" else f"{hit.link}"
                for i, plot in enumerate(self.plots()):
                    line = pg.InfiniteLine(angle=90, pos=hit.sample, pen=pg.mkPen(OFFENCE_COLOUR, width=1.6, style=Qt.DashDotLine),
                                           label=f"{o.item} {what} {detail}" if i == 0 else None,
                                           labelOpts={"position": 0.12, "color": OFFENCE_COLOUR,
                                                      "anchors": [(0, 1), (0, 1)]})
                    plot.addItem(line, ignoreBounds=True)
                    self.offence_lines.append((plot, line))

    def set_cursor(self, k: int) -> None:
        for line in self.cursors:
            line.blockSignals(True)
            line.setValue(k)
            line.blockSignals(False)
