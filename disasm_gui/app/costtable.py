"""The inspector's table of base costs per tool of what an item takes part in: a fastener's
removal, or every union of a component (one row each), with each closure's route label.
As in the matrices, a refused cost marks its cell (the reason in the tooltip and on the
status line, no message box), and a cost of 0 that takes a tool away says so."""

from __future__ import annotations

from PySide6.QtCore import QAbstractTableModel, QModelIndex
from PySide6.QtGui import QBrush, QColor

from ..core.product.commands import CommandRefused, SetFastenerCost, SetUnionCost, SetUnionRoute, parse_cost
from .matrixmodels import REFUSED, format_number
from .roles import (
    ALIGN_CENTER, ALIGNMENT, BACKGROUND, DISPLAY, EDIT, EDITABLE, EDITABLE_CELL, HORIZONTAL, NO_FLAGS, READ_ONLY_CELL,
    TOOLTIP,
)

ROUTE = ("route",)  # the route column's key (a tuple: never a tool id)
UNCOSTED_BRUSH = QBrush(QColor(255, 236, 179))  # amber: a union waiting for its costs


class CostTableModel(QAbstractTableModel):
    """Base costs per tool of what the item takes part in: a fastener's removal, or every
    union of a component (one row each). Columns are the tools; for a component a last
    column holds each closure's route label."""

    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.editor = editor
        self.item_id = None
        self._rows = []  # ("fastener", id) or (kind, a, b) of a union
        self._cols = []  # tool ids, then "route" for a component
        self._refused = {}  # (row, col) -> why the last input there was refused

    def _compute(self):
        p = self.editor.product
        rows, cols = [], p.tool_ids()
        kind = p.kind_of(self.item_id) if self.item_id else None
        if kind == "fastener":
            rows = [("fastener", self.item_id)]
        elif kind == "component":
            rows = [(u.kind, u.a, u.b) for u in p.unions if self.item_id in u.between]
            cols = cols + [ROUTE]
        return rows, cols

    def set_item(self, item_id):
        self.beginResetModel()
        self._refused = {}
        self.item_id = item_id
        self._rows, self._cols = self._compute()
        self.endResetModel()

    def refresh(self):
        self._refused = {}
        rows, cols = self._compute()
        if rows != self._rows or cols != self._cols:
            self.beginResetModel()
            self._rows, self._cols = rows, cols
            self.endResetModel()
        elif rows and cols:
            self.dataChanged.emit(self.index(0, 0), self.index(len(rows) - 1, len(cols) - 1))

    def _union(self, r):
        row = self._rows[r]
        for u in self.editor.product.unions:
            if u.kind == row[0] and tuple(u.between) == (row[1], row[2]):
                return u
        return None

    def _costs(self, r):
        row = self._rows[r]
        if row[0] == "fastener":
            return self.editor.product.fastener(row[1]).costs
        u = self._union(r)
        return u.costs if u is not None else {}

    def rowCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(self._rows)

    def columnCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(self._cols)

    def uncosted(self, r) -> bool:
        """A union with no costs yet (SPEC §6: an inferred union waits for its costs)."""
        return self._rows[r][0] != "fastener" and not self._costs(r)

    def headerData(self, section, orientation, role=DISPLAY):
        if role == TOOLTIP and orientation != HORIZONTAL and 0 <= section < len(self._rows) and self.uncosted(section):
            return "no costs yet: no tool can separate this union until you give one a cost"
        if role != DISPLAY:
            return None
        if orientation == HORIZONTAL:
            if not 0 <= section < len(self._cols):
                return None
            return "route" if self._cols[section] == ROUTE else self._cols[section]
        if not 0 <= section < len(self._rows):
            return None
        row = self._rows[section]
        if row[0] == "fastener":
            return f"remove {row[1]}"
        kind, a, b = row
        mark = "  ⚠ no costs" if self.uncosted(section) else ""
        if kind == "contact":
            return f"– {b if a == self.item_id else a}{mark}"
        return (f"closes {b}" if a == self.item_id else f"closed by {a}") + mark

    def data(self, index, role=DISPLAY):
        if not index.isValid():
            return None
        if role == ALIGNMENT:
            return ALIGN_CENTER
        r, col = index.row(), self._cols[index.column()]
        row = self._rows[r]
        if role == BACKGROUND and col != ROUTE and self.uncosted(r):
            return UNCOSTED_BRUSH
        if col == ROUTE:
            if role in (DISPLAY, EDIT):
                u = self._union(r)
                return (u.route or "") if u is not None and u.kind == "closure" else ""
            if role == TOOLTIP:
                return ("route label of this closure: closers sharing a label are alternatives (SPEC §2)"
                        if row[0] == "closure" else "a contact has no route")
            return None
        if role in (DISPLAY, EDIT):
            v = self._costs(r).get(col)
            return "" if v is None else format_number(v)
        refused = self._refused.get((r, index.column()))
        if role == BACKGROUND:
            return REFUSED if refused is not None else None
        if role == TOOLTIP:
            what = f"removing {row[1]}" if row[0] == "fastener" else f"the {row[0]} {row[1]}–{row[2]}"
            tip = f"base cost of {what} with {col}; 0 or empty: the tool cannot do it"
            return tip if refused is None else f"Refused: {refused}\n{tip}"
        return None

    def refused_message(self, row, col):
        return self._refused.get((row, col))

    def _mark(self, index, message):
        self._refused[index.row(), index.column()] = message
        self.dataChanged.emit(index, index)

    def flags(self, index):
        if not index.isValid():
            return NO_FLAGS
        if self._cols[index.column()] == ROUTE and self._rows[index.row()][0] != "closure":
            return READ_ONLY_CELL
        return EDITABLE_CELL

    def setData(self, index, value, role=EDIT):
        if role != EDIT or not index.isValid() or not (self.flags(index) & EDITABLE):
            return False
        row, col = self._rows[index.row()], self._cols[index.column()]
        if col == ROUTE:
            return self.editor.push(SetUnionRoute(row[1], row[2], "" if value is None else str(value)))
        for r, c in list(self._refused):
            del self._refused[r, c]
            self.dataChanged.emit(self.index(r, c), self.index(r, c))
        try:
            cost = parse_cost(value)
        except CommandRefused as exc:
            self._mark(index, exc.message)
            self.editor.refuse(exc.message, in_place=True)
            return False
        had = self._costs(index.row()).get(col)
        if row[0] == "fastener":
            command, what, verb = SetFastenerCost(row[1], col, cost), row[1], "remove"
        else:
            command, what, verb = SetUnionCost(row[1], row[2], row[0], col, cost), f"{row[1]}–{row[2]}", "separate"
        done = self.editor.push(command, in_place=True)
        if not done and self.editor.last_refusal is not None:
            self._mark(index, self.editor.last_refusal)
            return False
        if cost is None:
            left = sorted(self._costs(index.row())) if index.row() < len(self._rows) else []
            others = f"still possible with {', '.join(left)}" if left else f"no tool can {verb} it now"
            self.editor.tell(f"Cost 0: {col} can no longer {verb} {what} ({others})" if had is not None
                             else f"{col} already cannot {verb} {what} (0 or empty: this tool cannot)")
        return done
