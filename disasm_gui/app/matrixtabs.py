"""The centre of the main window: one tab per matrix (SPEC's U, F, A, C^t ...), each a
MatrixView over a MatrixModel with a line saying what it holds; the C^t tab has its tool
choice. Panels the window adds as tabs (the plan view) sit beside them."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QTabWidget, QVBoxLayout, QWidget

from .icons import icon
from .matrixmodels import MATRIX_NAMES, TITLES, MatrixModel
from .matrixview import MatrixView


class MatrixTabs(QTabWidget):
    rowChosen = Signal(object, str)  # the view, the id labelling the row its current cell moved to

    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.setDocumentMode(True)
        self.models = {}
        self.views = {}
        for name in MATRIX_NAMES:
            model = MatrixModel(editor, name, parent=self)
            view = MatrixView(editor)
            view.setModel(model)
            view.selectionModel().currentChanged.connect(lambda cur, _prev, v=view: self._on_current(v, cur))
            page = QWidget()
            lay = QVBoxLayout(page)
            lay.setContentsMargins(4, 4, 4, 4)
            top = QHBoxLayout()
            if name == "C":
                self.tool_combo = QComboBox()
                self.tool_combo.setToolTip("the tool t of C^t")
                self.tool_combo.currentIndexChanged.connect(self._on_tool_chosen)
                top.addWidget(QLabel("Tool t:"))
                top.addWidget(self.tool_combo)
            desc = QLabel(model.describe())
            desc.setStyleSheet("color: #555")
            desc.setWordWrap(True)  # all of it, in a narrow window too
            top.addWidget(desc, 1)
            lay.addLayout(top)
            lay.addWidget(view, 1)
            self.addTab(page, TITLES[name])
            self.models[name] = model
            self.views[name] = view
        # after the models' own handlers (connected above): the choice shows the tool they show
        editor.documentReplaced.connect(lambda _doc: self.fill_tool_combo(editor.product.tool_ids()))

    def _on_current(self, view, current):
        if current.isValid():
            self.rowChosen.emit(view, view.model().row_ids()[current.row()])

    def fill_tool_combo(self, tools) -> None:
        """The product's tools in the C^t tool choice (keeping the tool shown when it stays)."""
        model = self.models["C"]
        combo = self.tool_combo
        current = [combo.itemData(i) for i in range(combo.count())]
        if current == tools and combo.currentData() == model.tool:
            return
        combo.blockSignals(True)
        combo.clear()
        for t in tools:
            combo.addItem(icon("tool"), t, t)
        if model.tool in tools:
            combo.setCurrentIndex(tools.index(model.tool))
        combo.blockSignals(False)
        model.set_tool(combo.currentData())  # one truth: the table is the tool the choice says

    def _on_tool_chosen(self, row):
        if row >= 0:
            self.models["C"].set_tool(self.tool_combo.itemData(row))

    def show_item(self, item_id, source=None) -> None:
        """Select the item in every table but ``source``."""
        for view in self.views.values():
            if view is not source:
                show_in_table(view, item_id)


def show_in_table(view, item_id) -> None:
    """Select the row (or else the column) an item labels, and scroll to it."""
    model = view.model()
    sel = view.selectionModel()
    flags = sel.SelectionFlag
    if item_id in model.row_ids() and model.columnCount():
        r = model.row_ids().index(item_id)
        ix = model.index(r, max(view.currentIndex().column(), 0))
        sel.setCurrentIndex(ix, flags.ClearAndSelect | flags.Rows)
        view.scrollTo(ix)
    elif item_id in model.column_ids() and model.rowCount():
        c = model.column_ids().index(item_id)
        ix = model.index(max(view.currentIndex().row(), 0), c)
        sel.clearCurrentIndex()
        sel.select(ix, flags.ClearAndSelect | flags.Columns)
        view.scrollTo(ix)
    else:
        sel.clearCurrentIndex()
        sel.clearSelection()
