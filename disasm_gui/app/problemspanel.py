"""The Problems panel: every located problem of the open product, kept up to date.

A product file with problems opens anyway (``Document.read``) so it can be fixed here; the
panel lists the document's problems as they are now (``Document.problems``: revalidated
after every edit, undo and redo) with the item each one is about and where it is in the
file. Clicking a problem selects its item and puts the focus on the field in the
inspector (``show_problem``). While the product has problems the panel's header says that
planning and the servo are off (the plan controller and the window refuse to start them);
problems of the file the product cannot hold (a misspelt key) are listed, marked, and do
not stop them.

A file that cannot be made into a product at all (not YAML, not a mapping, unreadable) is
not opened: the window keeps what it shows and the panel lists why (``show_unreadable``).
"""

from __future__ import annotations

import os
import re
from typing import Optional

from PySide6.QtCore import QAbstractTableModel, QModelIndex, Qt, Signal
from PySide6.QtGui import QBrush, QColor
from PySide6.QtWidgets import QAbstractItemView, QHeaderView, QLabel, QTableView, QVBoxLayout, QWidget

from ..core.product.model import Product
from .roles import DISPLAY, HORIZONTAL, READ_ONLY_CELL, TOOLTIP, USER

FOREGROUND = int(Qt.ItemDataRole.ForegroundRole)

COLUMNS = ("Item", "Problem", "Where")
ProblemRole = USER + 11  # the Problem of a row
_LIST_PATH = re.compile(r"(tools|components|fasteners|subassemblies|unions)\[(\d+)\](.*)\Z")
_GREY = QBrush(QColor("#777777"))
SETTINGS_SECTIONS = ("robot", "camera", "servo", "planner", "geometry")


def problem_target(product: Product, path: str):
    """(item id or None, field) a problem's document path points at.

    ``field`` names what to show in the inspector: an item field ("id", "name", "pose",
    "features", "members", "fastens", "costs", "change_cost", "standoff", "yaw", "shape",
    "extract"), ``("union", union, tool)`` for a union's costs (the item is the component
    that lists it), ``(section, key)`` for a product setting, or None.
    """
    m = _LIST_PATH.match(path or "")
    if m:
        section, i, rest = m.group(1), int(m.group(2)), m.group(3)
        items = getattr(product, section)
        if i >= len(items):
            return None, None
        key = re.match(r"\.([A-Za-z_]+)", rest)
        key = key.group(1) if key else None
        if section == "unions":
            u = items[i]
            ends = [x for x in u.between if product.kind_of(x) == "component"]
            tool = rest.split(".", 2)[2] if rest.startswith(".costs.") else None
            return (ends[0] if ends else None), ("union", u, tool)
        return items[i].id or None, key
    head, _, key = (path or "").partition(".")
    if head in SETTINGS_SECTIONS:
        return None, (head, key.split(".")[0] or None)
    return None, None


class ProblemsModel(QAbstractTableModel):
    """The rows of the panel: the problems of a file that could not be opened (if any), then
    those of the document."""

    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.editor = editor
        self._unreadable = []  # problems of a file that could not be opened
        self._problems = []
        self._file_only = set()  # ids of the rows that are the file's, kept until saved
        self._items = []
        self.refresh()
        editor.changed.connect(self._on_change)
        editor.documentReplaced.connect(self._on_replaced)

    def _on_change(self, change):
        if change.kind in ("edit", "saved"):
            self.refresh()

    def _on_replaced(self, _doc):
        self._unreadable = []
        self.refresh(force=True)

    def set_unreadable(self, problems) -> None:
        self._unreadable = list(problems)
        self.refresh(force=True)

    def refresh(self, force: bool = False) -> None:
        doc = self.editor.document
        problems = self._unreadable + doc.problems()
        if not force and problems == self._problems:
            return
        self.beginResetModel()
        self._problems = problems
        file_only = getattr(doc, "file_problems", ())
        self._file_only = {id(p) for p in file_only}
        product = doc.product
        n = len(self._unreadable)
        self._items = [None] * n + [problem_target(product, p.path)[0] for p in problems[n:]]
        self.endResetModel()

    # --- what the panel shows --------------------------------------------------------------
    def problems(self) -> list:
        return list(self._problems)

    def document_problems(self) -> list:
        return self._problems[len(self._unreadable):]

    def unreadable(self) -> list:
        return list(self._unreadable)

    def target(self, row: int):
        """(item id, field) of a row; (None, None) for a file that could not be opened."""
        if row < len(self._unreadable):
            return None, None
        return problem_target(self.editor.product, self._problems[row].path)

    # --- QAbstractTableModel ----------------------------------------------------------------
    def rowCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(self._problems)

    def columnCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(COLUMNS)

    def headerData(self, section, orientation, role=DISPLAY):
        if orientation == HORIZONTAL and role == DISPLAY and 0 <= section < len(COLUMNS):
            return COLUMNS[section]
        return None

    def flags(self, index):
        return READ_ONLY_CELL if index.isValid() else Qt.NoItemFlags

    def data(self, index, role=DISPLAY):
        if not index.isValid() or not 0 <= index.row() < len(self._problems):
            return None
        r, col = index.row(), index.column()
        p = self._problems[r]
        if role == ProblemRole:
            return p
        if role == DISPLAY:
            if col == 0:
                return self._items[r] or ("(file)" if r < len(self._unreadable) else "(product)")
            if col == 1:
                return p.message
            where = (os.path.basename(p.file) if p.file else "")
            if p.line is not None:
                where += f":{p.line}"
            if p.path:
                where += f"  {p.path}"
            if id(p) in self._file_only:
                where += "  (in the file)"
            return where.strip()
        if role == TOOLTIP:
            tip = str(p)
            if r < len(self._unreadable):
                tip += "\n(this file could not be opened; the window shows what it showed before)"
            elif id(p) in self._file_only:
                tip += ("\n(in the file: the product in the window cannot hold it, so no edit here changes it and "
                        "saving keeps it; it does not stop planning)")
            return tip
        if role == FOREGROUND and col == 2:
            return _GREY
        return None


class ProblemsPanel(QWidget):
    """A header line and the list; ``problemChosen(item id or None, field)`` on a click."""

    problemChosen = Signal(object, object)

    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.editor = editor
        self.model = ProblemsModel(editor, self)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        self.header = QLabel()
        self.header.setWordWrap(True)
        lay.addWidget(self.header)
        self.view = QTableView()
        self.view.setModel(self.model)
        self.view.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.view.setSelectionMode(QAbstractItemView.SingleSelection)
        self.view.setWordWrap(False)
        self.view.verticalHeader().hide()
        h = self.view.horizontalHeader()
        h.setSectionResizeMode(0, QHeaderView.Interactive)
        h.resizeSection(0, 130)
        h.setSectionResizeMode(1, QHeaderView.Stretch)
        h.setSectionResizeMode(2, QHeaderView.Interactive)
        h.resizeSection(2, 260)
        self.view.clicked.connect(self._on_clicked)
        self.view.activated.connect(self._on_clicked)
        lay.addWidget(self.view, 1)
        self.model.modelReset.connect(self._update_header)
        self._update_header()

    def show_unreadable(self, path, problems) -> None:
        """A file that could not be opened: list why (the document stays as it is)."""
        self.unreadable_path = path
        self.model.set_unreadable(problems)

    def _update_header(self):
        bad = self.model.unreadable()
        mine = self.model.document_problems()
        lines = []
        if bad:
            path = getattr(self, "unreadable_path", None) or (bad[0].file or "the file")
            lines.append(f"<b>{os.path.basename(str(path))} could not be opened</b> "
                         f"({len(bad)} problem{'s' if len(bad) != 1 else ''}); the window shows what it showed.")
        doc = self.editor.document
        own = [p for p in mine if id(p) not in self.model._file_only]
        theirs = len(mine) - len(own)
        if own:
            n = len(own)
            lines.append(f"<b>{n} problem{'s' if n != 1 else ''}</b> in {doc.display_name()}: "
                         "planning and servo are off until they are fixed. Click one to go to it.")
        if theirs:
            lines.append(f"{theirs} in the file that the product cannot hold (marked “in the file”): they do not "
                         "stop planning; saving keeps them; fix them in a text editor.")
        if not mine and not bad:
            lines.append(f"No problems in {self.editor.document.display_name()}.")
        self.header.setText("<br>".join(lines))

    def _on_clicked(self, index):
        if index.isValid():
            item, field = self.model.target(index.row())
            if item is not None or field is not None:
                self.problemChosen.emit(item, field)


# --------------------------------------------------------------------------------------------
# Going to a problem: select the item, focus the field in the inspector
# --------------------------------------------------------------------------------------------
def field_widget(inspector, field):
    """The inspector widget that edits ``field`` (problem_target's), or None."""
    if isinstance(field, tuple):
        if field[0] == "union":
            return inspector.cost_view
        section, key = field
        if section == "planner":
            return inspector.initial_combo
        w = inspector.setting_widgets.get((section, key))
        return w if w is not None else inspector.settings_box
    return {
        "id": inspector.id_edit, "name": inspector.name_edit, "members": inspector.member_box,
        "fastens": inspector.fastens_list, "pose": inspector.xyz[0], "features": inspector.features_edit,
        "costs": inspector.cost_view, "change_cost": inspector.change_cost, "standoff": inspector.standoff,
        "yaw": inspector.yaw,
    }.get(field, inspector.item_box)


def show_problem(window, item_id: Optional[str], field) -> None:
    """Select the item a problem is about (everywhere) and focus its field in the inspector."""
    product = window.document.product
    if item_id is not None and product.kind_of(item_id) is None:
        item_id = None
    window.select(item_id)
    ins = window.inspector
    if item_id is None and isinstance(field, tuple) and field[0] != "union":
        ins.show_item(None)  # the product's settings
    window.inspector_dock.show()
    window.inspector_dock.raise_()
    w = field_widget(ins, field)
    if isinstance(field, tuple) and field[0] == "union":
        _, union, tool = field
        costs = ins.costs
        for r in range(costs.rowCount()):
            row = costs._rows[r]
            if row[0] == union.kind and tuple(row[1:]) == tuple(union.between):
                cols = costs._cols
                c = cols.index(tool) if tool in cols else 0
                ins.cost_view.setCurrentIndex(costs.index(r, c))
                break
    if w is not None:
        # scroll the inspector down (never sideways) to the field
        top = w.mapTo(ins.widget(), w.rect().topLeft()).y()
        ins.ensureVisible(0, top + w.height() // 2, 0, w.height() // 2 + 24)
        w.setFocus(Qt.OtherFocusReason)
    window.statusBar().showMessage("Fix it here: the problem list follows every edit.", 5000)


def show_problems_dock(window) -> None:
    """Show and raise the Problems dock; where another panel is shown in the bottom area
    (the servo playback) it goes into a tab beside it rather than squeezing it."""
    from PySide6.QtWidgets import QDockWidget

    dock = window.problems_dock
    if not dock.isVisible() and not dock.isFloating():
        area = window.dockWidgetArea(dock)
        others = [d for d in window.findChildren(QDockWidget)
                  if d is not dock and d.isVisible() and not d.isFloating() and window.dockWidgetArea(d) == area]
        if others and dock not in window.tabifiedDockWidgets(others[0]):
            window.tabifyDockWidget(others[0], dock)
    dock.show()
    dock.raise_()


def install_problems_panel(window):
    """The Problems dock at the bottom of the window (hidden while there is nothing to
    show, unless a saved layout says otherwise); returns the panel."""
    from .windowstate import has_layout

    panel = ProblemsPanel(window.editor, window)
    window.problems_dock = window.add_panel(panel, "Problems", Qt.BottomDockWidgetArea, name="problems")
    if not has_layout(window.settings) and not panel.model.rowCount():
        window.problems_dock.hide()  # shown when a file with problems is opened (View › Problems)
    panel.problemChosen.connect(lambda item, field: show_problem(window, item, field))
    return panel
