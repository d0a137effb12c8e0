"""One plan on screen: the step table's model (kept steps, the failed step and the old rest
struck through, then the new rest) and the pane holding its title, totals and table."""

from __future__ import annotations

from typing import Optional

from PySide6.QtCore import QAbstractTableModel, QModelIndex, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QFont
from PySide6.QtWidgets import QAbstractItemView, QHeaderView, QLabel, QTableView, QVBoxLayout, QWidget

from ..core.planning.plan import Plan, route_text
from .planjobs import TITLES, Replan, totals_text

COLUMNS = ("#", "action", "item", "union", "tool", "cost", "servo", "tool change", "running total")
HEADERS = ("#", "action", "item", "union", "tool", "cost", "servo", "change", "total")  # short, on screen
UNION_COLUMN = 3
UNION_MAX_WIDTH = 260  # px: past it the union is elided (its tooltip has it whole)
STATUS_TEXT = {"done": "done before the failure", "failed": "failed", "dropped": "replaced by the new rest",
               "new": "replanned", "normal": ""}


def union_text(step) -> str:
    if step.union is None:
        return ""
    sign = "→" if step.kind == "closure" else "—"
    return f"{step.union[0]} {sign} {step.union[1]}" + (f" [{route_text(step.route)}]" if step.route else "")


class PlanStepsModel(QAbstractTableModel):
    """The rows of one plan: (status, step, index in the current plan or None)."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.rows = []
        self.plan = None
        self._strike = QFont()
        self._strike.setStrikeOut(True)
        self.dim = False  # a stale plan: every row greyed

    def set_dim(self, dim: bool) -> None:
        if dim != self.dim:
            self.dim = dim
            if self.rows:
                self.dataChanged.emit(self.index(0, 0), self.index(len(self.rows) - 1, len(COLUMNS) - 1))

    def set_plan(self, plan: Optional[Plan], replan: Optional[Replan] = None) -> None:
        self.beginResetModel()
        self.plan = plan
        self.rows = []
        if plan is not None:
            if replan is None:
                self.rows = [("normal", s, i) for i, s in enumerate(plan.steps)]
            else:
                keep = len(replan.kept)
                self.rows = [("done", s, i) for i, s in enumerate(replan.kept)]
                for j in range(keep, len(replan.old_steps)):
                    status = "failed" if j == replan.failed_index else "dropped"
                    self.rows.append((status, replan.old_steps[j], None))
                self.rows += [("new", s, i) for i, s in enumerate(plan.steps) if i >= keep]
        self._running = []
        total = 0.0
        for status, s, i in self.rows:
            if i is not None:
                total += s.cost + s.tool_change_cost
                self._running.append(total)
            else:
                self._running.append(None)
        self.endResetModel()

    def row_of_plan_index(self, index: int) -> int:
        for r, (_st, _s, i) in enumerate(self.rows):
            if i == index:
                return r
        return -1

    def rowCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(self.rows)

    def columnCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(COLUMNS)

    def headerData(self, section, orientation, role=Qt.DisplayRole):
        if orientation == Qt.Horizontal and role == Qt.DisplayRole:
            return HEADERS[section]
        if orientation == Qt.Horizontal and role == Qt.ToolTipRole:
            return {5: "the step's cost, servo included", 6: "the servo part of the cost",
                    7: "tool change paid before the step", 8: "running total (steps + tool changes)"}.get(
                section, COLUMNS[section])
        return None

    def data(self, index, role=Qt.DisplayRole):
        if not index.isValid():
            return None
        status, s, i = self.rows[index.row()]
        col = index.column()
        if role == Qt.DisplayRole:
            if col == 0:
                return str(i + 1) if i is not None else ("✗" if status == "failed" else "")
            if col == 1:
                return s.action
            if col == 2:
                return s.item
            if col == 3:
                return union_text(s)
            if col == 4:
                return s.tool or "–"
            if col == 5:
                return f"{s.cost:.2f}"
            if col == 6:
                return f"{s.servo_cost:.2f}" if s.servo_cost else "0"
            if col == 7:
                return f"{s.tool_change_cost:.2f}" if s.tool_change_cost else ""
            if col == 8:
                run = self._running[index.row()]
                return f"{run:.2f}" if run is not None else ""
        if role == Qt.TextAlignmentRole and col in (0, 5, 6, 7, 8):
            return int(Qt.AlignRight | Qt.AlignVCenter)
        if role == Qt.BackgroundRole:
            return {"failed": QBrush(QColor(255, 205, 205)), "new": QBrush(QColor(214, 245, 214)),
                    "dropped": QBrush(QColor(243, 243, 243))}.get(status)
        if role == Qt.ForegroundRole and (self.dim or status in ("done", "dropped")):
            return QBrush(QColor(130, 130, 130))
        if role == Qt.FontRole and status in ("failed", "dropped"):
            return self._strike
        if role == Qt.ToolTipRole:
            tip = f"{s.action} {s.item}" + (f" ({union_text(s)})" if s.union else "")
            if s.tool:
                tip += f" with {s.tool}: {s.base_cost:.3f} + servo {s.servo_cost:.3f}"
            if s.tool_change_cost:
                tip += f"; mounting {s.tool} first costs {s.tool_change_cost:.3f}"
            if STATUS_TEXT[status]:
                tip += f" — {STATUS_TEXT[status]}"
            if self.dim:
                tip += " — stale: see above the table"
            return tip
        return None

    def step_at(self, row: int):
        return self.rows[row] if 0 <= row < len(self.rows) else None


class PlanPane(QWidget):
    """One plan: its title and totals, and the step table."""

    stepChosen = Signal(str, int)  # planner, row

    def __init__(self, planner: str, parent=None):
        super().__init__(parent)
        self.planner = planner
        self.title = QLabel(f"<b>{TITLES[planner]}</b>")
        self.totals = QLabel()
        self.totals.setWordWrap(True)
        self.totals.setTextFormat(Qt.RichText)
        self.model = PlanStepsModel(self)
        self.table = QTableView()
        self.table.setModel(self.model)
        self.table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SingleSelection)
        self.table.setEditTriggers(QAbstractItemView.NoEditTriggers)
        self.table.verticalHeader().hide()
        self.table.verticalHeader().setDefaultSectionSize(22)
        self.table.setAlternatingRowColors(False)
        hh = self.table.horizontalHeader()
        hh.setSectionResizeMode(QHeaderView.ResizeToContents)
        # the union is as wide as its longest text up to UNION_MAX_WIDTH (then elided, the
        # tooltip has it all), never squeezed by the others; the last column takes the rest
        hh.setSectionResizeMode(UNION_COLUMN, QHeaderView.Interactive)
        hh.setStretchLastSection(True)
        self.table.setTextElideMode(Qt.ElideRight)
        self.table.selectionModel().currentRowChanged.connect(
            lambda cur, _prev: self.stepChosen.emit(self.planner, cur.row()) if cur.isValid() else None)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.banner = QLabel()  # why the plan shown no longer holds
        self.banner.setWordWrap(True)
        self.banner.setStyleSheet("background: #fff1d6; color: #7a4a00; border: 1px solid #e0b060; padding: 3px")
        self.banner.setVisible(False)
        lay.addWidget(self.title)
        lay.addWidget(self.totals)
        lay.addWidget(self.banner)
        lay.addWidget(self.table, 1)
        self.stale = ""

    def set_stale(self, why: str) -> None:
        """Mark the plan shown stale (greyed, with why above it), or fresh again with ""."""
        self.stale = why if self.model.plan is not None else ""
        self.banner.setText(self.stale)
        self.banner.setVisible(bool(self.stale))
        self.model.set_dim(bool(self.stale))

    def set_plan(self, plan, replan=None, message=""):
        self.model.set_plan(plan, replan)
        self._fit_union_column()
        if plan is None:
            self.totals.setText(f"<span style='color:#a00'>{message}</span>" if message else "")
        else:
            extra = f"<br><i>{message}</i>" if message else ""
            self.totals.setText(totals_text(plan) + extra)

    def _fit_union_column(self) -> None:
        fm = self.table.fontMetrics()
        texts = [union_text(s) for _st, s, _i in self.model.rows] + [HEADERS[UNION_COLUMN]]
        widest = max(fm.horizontalAdvance(t) for t in texts) + 16
        self.table.horizontalHeader().resizeSection(UNION_COLUMN, min(widest, UNION_MAX_WIDTH))

    def select_plan_index(self, index: int) -> None:
        row = self.model.row_of_plan_index(index)
        if row >= 0:
            self.table.selectRow(row)


