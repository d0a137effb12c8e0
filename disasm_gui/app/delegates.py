"""Item delegates for the matrix cells: a line editor whose text is checked before it is
stored. Text the core would refuse (a negative cost, words, a 2 in a 0/1 matrix) never
reaches the product: the model marks the cell with the reason (MatrixModel.refuse_cell)
and the status line says it; no message box."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLineEdit, QStyledItemDelegate

from ..core.product.commands import CommandRefused, parse_binary, parse_cost


class CellDelegate(QStyledItemDelegate):
    """Editor for a matrix cell: 0/1 for the binary matrices, a cost for C and C_fasteners."""

    def __init__(self, editor, binary: bool, parent=None):
        super().__init__(parent)
        self.editor = editor
        self.binary = binary

    def createEditor(self, parent, option, index):
        line = QLineEdit(parent)
        line.setAlignment(Qt.AlignCenter)
        line.setFrame(False)
        line.setPlaceholderText("0/1" if self.binary else "cost")
        line.setToolTip("0 or 1" if self.binary else "a cost > 0; 0 or empty: the tool cannot do it")
        return line

    def setEditorData(self, line, index):
        value = index.data(Qt.EditRole)
        line.setText("" if value is None else str(value))
        line.selectAll()

    def check(self, text: str):
        """The value the text stands for; raises CommandRefused when it is not allowed."""
        return parse_binary(text) if self.binary else parse_cost(text)

    def setModelData(self, line, model, index):
        text = line.text()
        try:
            value = self.check(text)
        except CommandRefused as exc:
            refuse_cell = getattr(model, "refuse_cell", None)
            if refuse_cell is not None:
                refuse_cell(index, exc.message)
            else:
                self.editor.refuse(exc.message)
            return
        model.setData(index, int(value) if self.binary else ("" if value is None else value), Qt.EditRole)
