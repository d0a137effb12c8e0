"""The product graph (pyqtgraph): components as nodes, unions as edges, the removal order numbered.

- components: round nodes with their id; fasteners: small squares tied by thin lines to the
  components they fasten; subassemblies: tinted boxes around their members (nested boxes
  for nested subassemblies), their id at the top-left corner;
- contact unions: solid grey lines; closure unions: dashed orange lines with an arrow
  pointing at the closed component, the route label (if any) at the middle;
- with a plan: every extracted item gets its place in the removal order (1, 2, …) and a
  colour running from the first to the last, removed fasteners are filled, the target is a
  star with a red ring; a selected item gets a blue ring.

The layout (``layout_product``) is a deterministic force-directed layout (numpy): unions
and fastenings pull, all nodes push each other apart, members are pulled towards the
centre of their subassembly so that groups stay together.
"""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRectF, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QPen
from PySide6.QtWidgets import QGraphicsRectItem, QVBoxLayout, QWidget

from ..core.product.hierarchy import build_hierarchy
from ..core.planning.plan import UNFASTEN

CONTACT_PEN = pg.mkPen((120, 120, 120), width=2)
CLOSURE_PEN = pg.mkPen((230, 120, 0), width=2, style=Qt.DashLine)
FASTEN_PEN = pg.mkPen((90, 90, 90), width=1, style=Qt.DotLine)
NODE_PEN = pg.mkPen((70, 70, 70), width=1.2)
IDLE_BRUSH = pg.mkBrush(235, 235, 235)
FASTENER_BRUSH = pg.mkBrush(255, 255, 255)
FASTENER_REMOVED_BRUSH = pg.mkBrush(60, 60, 60)
TARGET_PEN = pg.mkPen((210, 20, 20), width=3)
SELECT_PEN = pg.mkPen((0, 120, 215), width=3)
BOX_MARGIN = 0.3  # layout units (a union's rest length is 1) between a member and its box
BOX_COLOURS = ((70, 130, 180), (120, 90, 160), (60, 150, 110), (170, 120, 60))


def order_colour(i: int, n: int) -> tuple:
    """RGB of the i-th of n removals (0-based): from blue (first) through green to amber (last)."""
    stops = np.array([[49, 104, 200], [32, 165, 140], [130, 195, 60], [245, 170, 30]], float)
    t = 0.0 if n <= 1 else i / (n - 1)
    x = t * (len(stops) - 1)
    k = min(int(x), len(stops) - 2)
    c = stops[k] + (stops[k + 1] - stops[k]) * (x - k)
    return tuple(int(round(v)) for v in c)


def layout_key(product) -> tuple:
    """What the layout depends on: ids, unions, fastenings and membership (not poses or costs)."""
    return (
        tuple(product.component_ids()),
        tuple((f.id, tuple(f.fastens)) for f in product.fasteners),
        tuple((u.a, u.b, u.kind) for u in product.unions),
        tuple((s.id, tuple(s.members)) for s in product.subassemblies),
    )


def layout_product(product, iterations: int = None, seed: int = 0) -> dict:
    """id -> (x, y) for every component and fastener: a deterministic spring layout.

    Each iteration is O(n²); large products get fewer iterations (400 up to 120 nodes)."""
    comps = product.component_ids()
    fasts = product.fastener_ids()
    ids = comps + fasts
    n = len(ids)
    if n == 0:
        return {}
    if iterations is None:
        iterations = 400 if n <= 120 else max(100, 48000 // n)
    index = {x: i for i, x in enumerate(ids)}
    h = build_hierarchy(product)
    rng = np.random.default_rng(seed)
    pos = np.zeros((n, 2))
    for i, x in enumerate(ids):  # start on a circle, in file order
        a = 2 * math.pi * i / n
        pos[i] = (math.cos(a), math.sin(a))
    pos += rng.normal(scale=0.05, size=pos.shape)

    edges = []  # (i, j, rest length, strength)
    for u in product.unions:
        if u.a in index and u.b in index:
            edges.append((index[u.a], index[u.b], 1.0, 1.0))
    for f in product.fasteners:
        for c in f.fastens:
            if c in index:
                edges.append((index[f.id], index[c], 0.45, 1.5))
    groups = []  # (member indices, the other indices) of each subassembly
    for s in product.subassemblies:
        members = [index[d] for d in h.descendants(s.id) if d in index]
        if members:
            others = np.array(sorted(set(range(n)) - set(members)), dtype=int)
            groups.append((np.array(members), others, box_margin(s.id, h, product)))
    E = np.array(edges, dtype=float).reshape(-1, 4)
    ei, ej = E[:, 0].astype(int), E[:, 1].astype(int)
    weight = np.where(np.arange(n) < len(comps), 1.0, 0.4)  # fasteners push less

    step = 0.08
    for it in range(iterations):
        d = pos[:, None, :] - pos[None, :, :]
        dist2 = (d ** 2).sum(-1) + 1e-4
        push = (weight[:, None] * weight[None, :] / dist2)[:, :, None] * d / np.sqrt(dist2)[:, :, None]
        force = 0.9 * push.sum(1)
        if len(E):
            dv = pos[ej] - pos[ei]
            length = np.sqrt((dv ** 2).sum(-1)) + 1e-9
            pull = (E[:, 3] * (length - E[:, 2]) / length)[:, None] * dv
            np.add.at(force, ei, pull)
            np.add.at(force, ej, -pull)
        for members, outside, _margin in groups:
            centre = pos[members].mean(0)
            force[members] += 1.2 * (centre - pos[members])
            # non-members are pushed out of the group's box (as drawn), across its nearest side
            lo = pos[members].min(0) - BOX_MARGIN
            hi = pos[members].max(0) + BOX_MARGIN
            q = pos[outside]
            within = np.all((q > lo - 0.15) & (q < hi + 0.15), axis=1)
            if within.any():
                q = q[within]
                gaps = np.column_stack([q[:, 0] - lo[0], hi[0] - q[:, 0], q[:, 1] - lo[1], hi[1] - q[:, 1]]) + 0.15
                side = np.argmin(gaps, axis=1)
                depth = gaps[np.arange(len(q)), side]
                direction = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]], float)[side]
                force[outside[within]] += 3.0 * depth[:, None] * direction
                force[members] -= (3.0 * depth.sum() / len(members)) * direction.mean(0)
        force -= 0.02 * pos  # gravity: keep unconnected parts close
        norm = np.sqrt((force ** 2).sum(-1, keepdims=True)) + 1e-9
        pos += step * force / np.maximum(norm, 1.0)
        step = max(0.005, step * 0.992)
        if it >= iterations // 2:  # second half: no non-member inside a group's box, strictly
            _project_out(pos, groups)
    pos -= pos.mean(0)
    return {x: pos[i].copy() for i, x in enumerate(ids)}


def box_margin(sub_id: str, h, product) -> float:
    """Between a subassembly's members and its box: outer boxes leave room for inner ones."""
    depth = len(h.ancestors(sub_id))
    max_depth = max((len(h.ancestors(s.id)) for s in product.subassemblies), default=0)
    return BOX_MARGIN * (1.0 + 0.45 * (max_depth - depth))


def _project_out(pos: np.ndarray, groups, gap: float = 0.35) -> None:
    """Move every non-member found inside a group's box (plus gap) just outside its nearest side."""
    for members, outside, margin in groups:
        lo = pos[members].min(0) - margin - gap
        hi = pos[members].max(0) + margin + gap
        q = pos[outside]
        within = np.all((q > lo) & (q < hi), axis=1)
        if not within.any():
            continue
        idx = outside[within]
        q = q[within]
        gaps = np.column_stack([q[:, 0] - lo[0], hi[0] - q[:, 0], q[:, 1] - lo[1], hi[1] - q[:, 1]])
        side = np.argmin(gaps, axis=1)
        pos[idx[side == 0], 0] = lo[0]
        pos[idx[side == 1], 0] = hi[0]
        pos[idx[side == 2], 1] = lo[1]
        pos[idx[side == 3], 1] = hi[1]


class ProductGraph(QWidget):
    itemClicked = Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.product = None
        self.plan = None
        self.selected = None
        self.positions = {}
        self.order = {}  # item id -> place in the removal order (1-based)
        self.labels = {}  # id -> TextItem
        self.order_labels = {}  # id -> TextItem with the number
        self.boxes = {}  # subassembly id -> QGraphicsRectItem
        self._stale = False  # set_product called while hidden: draw when shown
        self._layout_key = None  # the layout_key the positions were computed for
        self.widget = pg.PlotWidget(background="w")
        self.plot = self.widget.getPlotItem()
        self.plot.hideAxis("left")
        self.plot.hideAxis("bottom")
        self.plot.setMenuEnabled(False)
        self.plot.getViewBox().setAspectLocked(True)
        self.plot.getViewBox().sigResized.connect(self._fit)
        self.plot.setTitle(
            "<span style='color:#787878'>━ contact</span> &nbsp; "
            "<span style='color:#e67800'>╌► closure (arrow at the closed part)</span> &nbsp; "
            "<span style='color:#444'>▪ fastener (filled: removed)</span><br>"
            "<span style='color:#d21414'>★ target</span> &nbsp; numbers: the removal order of the highlighted plan",
            size="9pt")
        self.contact_item = pg.PlotDataItem(pen=CONTACT_PEN, connect="pairs", antialias=True)
        self.closure_item = pg.PlotDataItem(pen=CLOSURE_PEN, connect="pairs", antialias=True)
        self.fasten_item = pg.PlotDataItem(pen=FASTEN_PEN, connect="pairs", antialias=True)
        for it in (self.fasten_item, self.contact_item, self.closure_item):
            self.plot.addItem(it)
        self.arrows = []
        self.route_labels = []
        self.nodes = pg.ScatterPlotItem(pxMode=True, hoverable=True, tip=None)
        self.nodes.setZValue(10)
        self.nodes.sigClicked.connect(self._on_clicked)
        self.plot.addItem(self.nodes)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.widget)

    # --- data ---------------------------------------------------------------------------------
    def set_product(self, product) -> None:
        """Show a product. The layout is computed when the graph is (or becomes) visible, and
        again only when the structure changed: a pose or cost edit keeps the positions."""
        self.product = product
        self._stale = True
        if self.isVisible():
            self.ensure_drawn()

    def ensure_drawn(self) -> None:
        """Lay out (if the structure changed) and draw what set_product/set_plan asked for."""
        if not self._stale:
            return
        self._stale = False
        key = layout_key(self.product) if self.product is not None else None
        if key != self._layout_key:
            self.positions = layout_product(self.product) if self.product is not None else {}
            self._layout_key = key
        self._build_static()
        self._refresh_nodes()
        self.plot.getViewBox().autoRange(padding=0.08)

    def showEvent(self, event):
        super().showEvent(event)
        self.ensure_drawn()

    def set_plan(self, plan) -> None:
        """Number the plan's removal order (None: no plan)."""
        self.plan = plan
        self.order = {x: i + 1 for i, x in enumerate(plan.removal_order)} if plan is not None else {}
        if not self._stale:
            self._refresh_nodes()

    def select(self, item_id) -> None:
        self.selected = item_id
        if not self._stale:
            self._refresh_nodes()

    def centre_of(self, item_id):
        """Where an item is drawn: a node, or a subassembly's box centre."""
        self.ensure_drawn()
        if item_id in self.positions:
            return self.positions[item_id]
        box = self.boxes.get(item_id)
        if box is not None:
            r = box.rect()
            return np.array([r.center().x(), r.center().y()])
        return None

    # --- drawing ------------------------------------------------------------------------------
    def _clear_static(self):
        for it in list(self.labels.values()) + list(self.order_labels.values()) + self.arrows + self.route_labels:
            self.plot.removeItem(it)
        for box in self.boxes.values():
            self.plot.removeItem(box)
        self.labels, self.order_labels, self.boxes = {}, {}, {}
        self.arrows, self.route_labels = [], []

    def _build_static(self):
        self._clear_static()
        p = self.product
        if p is None:
            for it in (self.contact_item, self.closure_item, self.fasten_item):
                it.setData([], [])
            self.nodes.setData([])
            return
        pos = self.positions

        def segments(pairs):
            pts = [pos[a] for pair in pairs for a in pair]
            arr = np.array(pts, float).reshape(-1, 2)
            return arr[:, 0], arr[:, 1]

        contacts = [(u.a, u.b) for u in p.unions if u.kind != "closure"]
        closures = [u for u in p.unions if u.kind == "closure"]
        self.contact_item.setData(*segments(contacts)) if contacts else self.contact_item.setData([], [])
        if closures:
            xs, ys = [], []
            for u in closures:
                a, b = pos[u.a], pos[u.b]
                d = b - a
                length = float(np.hypot(*d)) or 1.0
                tip = b - d / length * 0.17  # stop short of the node
                xs += [a[0], tip[0]]
                ys += [a[1], tip[1]]
                angle = math.degrees(math.atan2(d[1], d[0]))
                arrow = pg.ArrowItem(pos=(float(tip[0]), float(tip[1])), angle=180 - angle, headLen=13, tipAngle=32,
                                     pen=pg.mkPen((230, 120, 0)), brush=pg.mkBrush(230, 120, 0))
                arrow.setZValue(5)
                self.plot.addItem(arrow)
                self.arrows.append(arrow)
                if u.route:
                    mid = (a + tip) / 2
                    t = pg.TextItem(u.route, color=(200, 100, 0), anchor=(0.5, 0.5))
                    t.setPos(*mid)
                    self.plot.addItem(t)
                    self.route_labels.append(t)
            self.closure_item.setData(xs, ys)
        else:
            self.closure_item.setData([], [])
        links = [(f.id, c) for f in p.fasteners for c in f.fastens if c in pos]
        self.fasten_item.setData(*segments(links)) if links else self.fasten_item.setData([], [])

        for c in p.components:
            t = pg.TextItem(c.id, color=(40, 40, 40), anchor=(0.5, -0.55))
            t.setPos(*pos[c.id])
            t.setZValue(12)
            self.plot.addItem(t)
            self.labels[c.id] = t

        h = build_hierarchy(p)
        depth = {s.id: len(h.ancestors(s.id)) for s in p.subassemblies}
        for s in sorted(p.subassemblies, key=lambda s: depth[s.id]):
            pts = np.array([pos[d] for d in h.descendants(s.id) if d in pos], float).reshape(-1, 2)
            if not len(pts):
                continue
            margin = box_margin(s.id, h, p)
            lo, hi = pts.min(0) - margin, pts.max(0) + margin
            box = QGraphicsRectItem(QRectF(lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]))
            r, g, b = BOX_COLOURS[depth[s.id] % len(BOX_COLOURS)]
            box.setPen(QPen(QColor(r, g, b, 200), 0))
            box.setBrush(QBrush(QColor(r, g, b, 28)))
            box.setZValue(-10 + depth[s.id])
            self.plot.addItem(box)
            self.boxes[s.id] = box
            t = pg.TextItem(s.id, color=(r, g, b), anchor=(0, 1))
            t.setPos(lo[0], hi[1])
            t.setZValue(12)
            self.plot.addItem(t)
            self.labels[s.id] = t

    def _refresh_nodes(self):
        for t in self.order_labels.values():
            self.plot.removeItem(t)
        self.order_labels = {}
        p = self.product
        if p is None:
            self.nodes.setData([])
            return
        n = len(self.order)
        target = self.plan.target if self.plan is not None else None
        removed = set()
        if self.plan is not None:
            removed = {s.item for s in self.plan.steps if s.action == UNFASTEN}
        spots = []
        for c in p.components:
            place = self.order.get(c.id)
            brush = pg.mkBrush(order_colour(place - 1, n)) if place else IDLE_BRUSH
            pen = SELECT_PEN if c.id == self.selected else (TARGET_PEN if c.id == target else NODE_PEN)
            spots.append({"pos": tuple(self.positions[c.id]), "data": c.id, "size": 26 if c.id == target else 18,
                          "symbol": "star" if c.id == target else "o", "brush": brush, "pen": pen})
        for f in p.fasteners:
            pen = SELECT_PEN if f.id == self.selected else NODE_PEN
            spots.append({"pos": tuple(self.positions[f.id]), "data": f.id, "size": 8, "symbol": "s",
                          "brush": FASTENER_REMOVED_BRUSH if f.id in removed else FASTENER_BRUSH, "pen": pen})
        self.nodes.setData(spots)
        for x, place in self.order.items():
            where = self.centre_of(x)
            if where is None:
                continue
            box = self.boxes.get(x)
            colour = order_colour(place - 1, n)
            t = pg.TextItem(str(place), color=(255, 255, 255), fill=pg.mkBrush(colour),
                            border=pg.mkPen((40, 40, 40)), anchor=(1.15, 1.15) if box is None else (0, 0))
            if box is not None:  # a subassembly: on its box's corner
                r = box.rect()
                t.setPos(r.right() - 0.03, r.bottom() - 0.03)
                t.setAnchor((1, 0))
                box.setPen(QPen(QColor(*colour), 0))
            else:
                t.setPos(*where)
            t.setZValue(15)
            self.plot.addItem(t)
            self.order_labels[x] = t
        for s, box in self.boxes.items():
            if s not in self.order:
                depth_colour = box.brush().color()
                box.setPen(QPen(QColor(depth_colour.red(), depth_colour.green(), depth_colour.blue(), 200), 0))
            if s == self.selected:
                box.setPen(QPen(QColor(0, 120, 215), 0))

    def _fit(self, *_args):
        if self.positions:  # the whole graph stays in view when the widget is resized
            self.plot.getViewBox().autoRange(padding=0.06)

    def _on_clicked(self, _plot, points, _ev=None):
        if len(points):
            item_id = points[0].data()
            if item_id:
                self.itemClicked.emit(item_id)

    def export_png(self, path, width: int = 1400) -> str:
        from .exporting import export_png

        self.ensure_drawn()
        return export_png(self.plot, path, width)
