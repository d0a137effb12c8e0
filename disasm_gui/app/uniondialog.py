"""Edit › Add union…: a contact or a closure between two components, with its route and its
base cost per tool, in one undoable step (the U matrices' double click adds a bare one).

``union_command`` turns what the dialog holds into the core command, or says why not (no
Qt); the dialog shows that reason in place and stays open.
"""

from __future__ import annotations

from PySide6.QtWidgets import (
    QButtonGroup, QComboBox, QDialog, QDialogButtonBox, QFormLayout, QGroupBox, QLabel, QLineEdit,
    QRadioButton, QVBoxLayout,
)

from ..core.product.commands import CommandRefused, SetUnion, find_union, parse_cost
from ..core.product.model import CLOSURE, CONTACT


def union_command(product, a, b, kind, route, cost_texts: dict):
    """(SetUnion adding the union, None) or (None, why not). ``cost_texts``: tool -> the text
    typed for its base cost ("" or 0: the tool cannot separate the union)."""
    if not a or not b:
        return None, "pick the two components"
    if a == b:
        return None, f"a union joins two different components, not '{a}' with itself"
    if find_union(product, a, b, kind) is not None:
        sign = "closes" if kind == CLOSURE else "touches"
        return None, f"{a} already {sign} {b}"
    costs = {}
    for tool, text in cost_texts.items():
        try:
            value = parse_cost(text)
        except CommandRefused as exc:
            return None, f"cost with {tool}: {exc.message}"
        if value:
            costs[tool] = value
    route = (route or "").strip() or None if kind == CLOSURE else None
    return SetUnion(a, b, kind, True, costs, route), None


class UnionDialog(QDialog):
    def __init__(self, product, a=None, b=None, parent=None):
        super().__init__(parent)
        self.product = product
        self.command = None
        self.setWindowTitle("Add union")
        lay = QVBoxLayout(self)
        ends = QFormLayout()
        ids = product.component_ids()
        self.a_combo, self.b_combo = QComboBox(), QComboBox()
        for combo, chosen in ((self.a_combo, a), (self.b_combo, b)):
            combo.addItems(ids)
            if chosen in ids:
                combo.setCurrentIndex(ids.index(chosen))
        if b is None and len(ids) > 1 and self.b_combo.currentText() == self.a_combo.currentText():
            self.b_combo.setCurrentIndex(1 if self.a_combo.currentIndex() == 0 else 0)
        self.contact = QRadioButton("contact (the two touch)")
        self.closure = QRadioButton("closure (the first closes the second: it must go first)")
        self.contact.setChecked(True)
        kinds = QButtonGroup(self)
        kinds.addButton(self.contact)
        kinds.addButton(self.closure)
        kind_box = QVBoxLayout()
        kind_box.addWidget(self.contact)
        kind_box.addWidget(self.closure)
        self.route = QLineEdit()
        self.route.setPlaceholderText("closers sharing a route label are alternatives (SPEC §2)")
        self.route.setEnabled(False)
        self.closure.toggled.connect(self.route.setEnabled)
        ends.addRow("First component", self.a_combo)
        ends.addRow("Second component", self.b_combo)
        ends.addRow("Kind", kind_box)
        ends.addRow("Route", self.route)
        lay.addLayout(ends)
        costs_box = QGroupBox("Base cost per tool (empty or 0: the tool cannot separate it)")
        costs = QFormLayout(costs_box)
        self.cost_edits = {}
        for t in product.tool_ids():
            edit = QLineEdit()
            edit.setPlaceholderText("cannot")
            self.cost_edits[t] = edit
            costs.addRow(t, edit)
        if not self.cost_edits:
            costs.addRow(QLabel("The product has no tools yet: add one to give costs."))
        lay.addWidget(costs_box)
        self.problem = QLabel()
        self.problem.setStyleSheet("color: #b00")
        self.problem.setWordWrap(True)
        lay.addWidget(self.problem)
        buttons = QDialogButtonBox(QDialogButtonBox.Ok | QDialogButtonBox.Cancel)
        buttons.button(QDialogButtonBox.Ok).setText("Add")
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        lay.addWidget(buttons)

    def kind(self) -> str:
        return CLOSURE if self.closure.isChecked() else CONTACT

    def set_values(self, a, b, kind=CONTACT, route="", costs=None) -> None:
        """Fill the dialog (tests, and a U cell's double click)."""
        self.a_combo.setCurrentText(a)
        self.b_combo.setCurrentText(b)
        (self.closure if kind == CLOSURE else self.contact).setChecked(True)
        self.route.setText(route or "")
        for t, v in (costs or {}).items():
            self.cost_edits[t].setText(str(v))

    def accept(self):
        command, why_not = union_command(self.product, self.a_combo.currentText(), self.b_combo.currentText(),
                                         self.kind(), self.route.text(),
                                         {t: e.text() for t, e in self.cost_edits.items()})
        if command is None:
            self.problem.setText(why_not)
            return
        self.command = command
        super().accept()

