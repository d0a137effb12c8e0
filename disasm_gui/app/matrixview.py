"""The table view the matrices are shown in: compact cells, ids as headers (the column
headers written upward so long ids fit), toggling 0/1 cells with a double click or Space."""

from __future__ import annotations

from PySide6.QtCore import QRect, QSize, Qt
from PySide6.QtGui import QColor, QPainter, QPalette
from PySide6.QtWidgets import QAbstractItemView, QHeaderView, QStyle, QStyleOptionHeader, QTableView

from .delegates import CellDelegate
from .roles import DISPLAY, HORIZONTAL

CELL = 30  # px, width of a column and height of a row


class VerticalTextHeader(QHeaderView):
    """A horizontal header that writes its labels bottom-to-top."""

    def __init__(self, parent=None):
        super().__init__(Qt.Horizontal, parent)
        self._height = None
        self.setDefaultSectionSize(CELL)
        self.setMinimumSectionSize(16)
        self.setSectionResizeMode(QHeaderView.Fixed)
        self.setSectionsClickable(True)
        self.setHighlightSections(False)

    def setModel(self, model):
        old = self.model()
        if old is not None:
            for sig in (old.modelReset, old.headerDataChanged, old.columnsInserted, old.columnsRemoved):
                sig.disconnect(self._forget_height)
        super().setModel(model)
        self._height = None
        if model is not None:
            for sig in (model.modelReset, model.headerDataChanged, model.columnsInserted, model.columnsRemoved):
                sig.connect(self._forget_height)

    def _forget_height(self, *_):
        self._height = None
        self.updateGeometry()

    def sizeHint(self):
        """Tall enough for the longest label (at most 160 px); computed once per label change."""
        if getattr(self, "_height", None) is None:
            model = self.model()
            fm = self.fontMetrics()
            longest = 40
            if model is not None:
                for c in range(min(model.columnCount(), 400)):
                    longest = max(longest, fm.horizontalAdvance(str(model.headerData(c, HORIZONTAL, DISPLAY) or "")))
            self._height = min(longest + 14, 160)
        return QSize(super().sizeHint().width(), self._height)

    def paintSection(self, painter: QPainter, rect: QRect, section: int):
        if not rect.isValid():
            return
        opt = QStyleOptionHeader()
        self.initStyleOption(opt)
        opt.rect = rect
        opt.section = section
        opt.text = ""
        sel = self.selectionModel()
        if sel is not None and self.highlightSections() and sel.columnIntersectsSelection(section, self.rootIndex()):
            opt.state |= QStyle.State_On
        painter.save()
        self.style().drawControl(QStyle.CE_Header, opt, painter, self)
        text = str(self.model().headerData(section, HORIZONTAL, DISPLAY) or "")
        painter.translate(rect.left(), rect.bottom())
        painter.rotate(-90)
        box = QRect(6, 0, rect.height() - 10, rect.width())
        elided = self.fontMetrics().elidedText(text, Qt.ElideRight, box.width())
        painter.drawText(box, Qt.AlignVCenter | Qt.AlignLeft, elided)
        painter.restore()


class MatrixView(QTableView):
    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.editor = editor
        self.setHorizontalHeader(VerticalTextHeader(self))
        vh = self.verticalHeader()
        vh.setDefaultSectionSize(22)
        vh.setSectionResizeMode(QHeaderView.Fixed)
        vh.setHighlightSections(False)
        pal = self.palette()  # a light selection that keeps the cells' own colours readable
        pal.setColor(QPalette.Highlight, QColor("#9cc3ec"))
        pal.setColor(QPalette.HighlightedText, QColor("#000000"))
        self.setPalette(pal)
        self.setSelectionMode(QAbstractItemView.SingleSelection)
        self.setEditTriggers(QAbstractItemView.EditKeyPressed | QAbstractItemView.AnyKeyPressed)
        self.setWordWrap(False)
        self.setCornerButtonEnabled(False)
        self.doubleClicked.connect(self._on_double_click)

    def setModel(self, model):
        super().setModel(model)
        self.setItemDelegate(CellDelegate(self.editor, model.binary, self))
        if not model.binary:
            self.horizontalHeader().setDefaultSectionSize(48)
            self.setEditTriggers(self.editTriggers() | QAbstractItemView.DoubleClicked)

    def _on_double_click(self, index):
        model = self.model()
        if model is not None and model.binary:
            model.toggle(index)

    def keyPressEvent(self, event):
        model = self.model()
        if event.key() == Qt.Key_Space and model is not None and model.binary and self.currentIndex().isValid():
            model.toggle(self.currentIndex())
            return
        super().keyPressEvent(event)
