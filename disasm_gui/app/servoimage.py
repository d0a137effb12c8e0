"""The servo playback's image plane: the simulated camera frame in pixels (the camera's
width × height, y down) with the current features, the desired features, each feature's
trace so far and, where a trajectory failed, its reason next to the features."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRectF

from ..core.servo import render
from ..core.servo.servo import FAILURES

FAIL_COLOUR = (210, 30, 30)
OFFENCE_COLOUR = (230, 110, 0)  # SPEC §7 occlusions and collisions
DESIRED_COLOUR = tuple(reversed(render.DESIRED))


def feature_colour(j: int) -> tuple:
    """The RGB colour of feature j (the BGR colours core.servo.render uses, turned around)."""
    b, g, r = render.FEATURE_COLOURS[j % len(render.FEATURE_COLOURS)]
    return (r, g, b)


class ImagePlane(pg.PlotWidget):
    def __init__(self, parent=None):
        super().__init__(parent, background="w")
        ip = self.getPlotItem()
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
        self.offence_rings = pg.ScatterPlotItem(symbol="o", size=26, pen=pg.mkPen(OFFENCE_COLOUR, width=3), brush=None)
        self.offence_rings.setZValue(15)
        ip.addItem(self.offence_rings)
        self.offence_text = pg.TextItem(color=OFFENCE_COLOUR, anchor=(0.0, 0.0), fill=pg.mkBrush(255, 255, 255, 215),
                                        border=pg.mkPen(OFFENCE_COLOUR))
        self.offence_text.setZValue(21)
        self.offence_text.setVisible(False)
        ip.addItem(self.offence_text)

    def reset(self) -> None:
        """No trajectory shown. (Not ``clear``: pyqtgraph's PlotWidget sets its own ``clear`` on
        each instance, which removes every item from the plot.)"""
        self.frame_item.clear()
        self.border.setData([], [])
        for c in self.trace_items:
            c.setData([], [])
        self.current_item.setData([])
        self.desired_item.setData([])
        self.fail_text.setText("")
        self.fail_text.setVisible(False)
        self.image_message.setText("")
        self.offence_rings.setData([])
        self.offence_text.setVisible(False)

    def show_offences(self, traj, k: int, offences) -> list:
        """SPEC §7 at sample k: a ring round each feature an offender hides (from the first
        sample it does), and a note naming what occludes or collides since then; returns
        the note's lines."""
        rings, lines = [], []
        for o in offences or ():
            if o.occludes is not None and k >= o.occludes.sample:
                n = o.occludes.feature
                if traj.samples and n < traj.features_px.shape[1]:
                    rings.append(np.asarray(traj.features_px[k, n], float))
                lines.append(f"{o.item} hides feature {n} (since sample {o.occludes.sample})")
            if o.collides is not None and k >= o.collides.sample:
                lines.append(f"{o.collides.link} hits {o.item} (since sample {o.collides.sample})")
        self.offence_rings.setData(pos=np.array(rings).reshape(-1, 2))
        self.offence_text.setText("\n".join(lines))
        self.offence_text.setPos(8.0, 8.0)
        self.offence_text.setVisible(bool(lines))
        return lines

    def frame_to(self, W: float, H: float, title: str = None) -> None:
        """The axes and the border of a W × H image."""
        self.border.setData([0, W, W, 0, 0], [0, 0, H, H, 0])
        ip = self.getPlotItem()
        ip.setXRange(0, W, padding=0.02)
        ip.setYRange(0, H, padding=0.02)
        if title:
            ip.setTitle(title, size="9pt")

    def load(self, traj) -> None:
        """A new trajectory: one trace per feature, the desired features."""
        ip = self.getPlotItem()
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

    def show_sample(self, traj, k: int, img: np.ndarray, W: float, H: float) -> float:
        """Sample k over the camera frame ``img`` (BGR); returns the largest feature error (px)."""
        n = traj.samples
        self.frame_item.setImage(np.ascontiguousarray(img[:, :, ::-1]), autoLevels=False, levels=(0, 255))
        self.frame_item.setRect(QRectF(-0.5, -0.5, W, H))  # pixel centres on integer coordinates
        self.image_message.setText("")
        if n:
            f = np.asarray(traj.features_px[k], float)
            self.current_item.setData(pos=f, brush=[pg.mkBrush(feature_colour(j)) for j in range(len(f))])
            for j, item in enumerate(self.trace_items[: f.shape[0]]):
                item.setData(traj.features_px[: k + 1, j, 0], traj.features_px[: k + 1, j, 1])
            err = float(np.sqrt(((f - traj.desired_px) ** 2).sum(-1)).max())
        else:
            self.current_item.setData([])
            err = float("nan")
            self.image_message.setText("no sample: the trajectory failed before its first sample")
            self.image_message.setPos(W / 2, H / 2)
        failed_here = (not traj.converged) and (n == 0 or k == n - 1)
        if failed_here:
            if n:  # just above the features where they stopped
                last_f = np.asarray(traj.features_px[-1], float)
                where = np.array([last_f[:, 0].mean(), last_f[:, 1].min() - 10.0])
            else:
                where = np.array([W / 2, H / 2 - 20])
            where = np.clip(where, [0.2 * W, 45.0], [0.8 * W, H - 5.0])
            self.fail_text.setText(f"FAILED: {traj.failure}\n{traj.failure_message or FAILURES.get(traj.failure, '')}")
            self.fail_text.setPos(float(where[0]), float(where[1]))
            self.fail_text.setVisible(True)
        else:
            self.fail_text.setText("")
            self.fail_text.setVisible(False)
        return err
