"""Talking to the user: questions and messages go through a ``Prompter`` so tests can answer
them without dialogs (tests/gui/conftest.py has a scripted one with the same methods)."""

from __future__ import annotations

import os

from PySide6.QtWidgets import (
    QDialog, QDialogButtonBox, QFileDialog, QHeaderView, QLabel, QMessageBox, QTreeWidget, QTreeWidgetItem,
    QVBoxLayout,
)

PRODUCT_SUFFIXES = (".yaml", ".yml")


class ProblemsDialog(QDialog):
    """Lists each problem of a product file with its location."""

    def __init__(self, title, intro, problems, parent=None):
        super().__init__(parent)
        self.setWindowTitle(title)
        lay = QVBoxLayout(self)
        lay.addWidget(QLabel(intro))
        self.list = QTreeWidget()
        self.list.setHeaderLabels(["Where", "Problem"])
        self.list.setRootIsDecorated(False)
        for p in problems:
            where = (os.path.basename(p.file) if p.file else "") + (f":{p.line}" if p.line else "")
            if p.path:
                where += f"  {p.path}"
            QTreeWidgetItem(self.list, [where.strip(), p.message]).setToolTip(1, str(p))
        self.list.header().setSectionResizeMode(0, QHeaderView.ResizeToContents)
        lay.addWidget(self.list)
        buttons = QDialogButtonBox(QDialogButtonBox.Close)
        buttons.rejected.connect(self.reject)
        lay.addWidget(buttons)
        self.resize(760, 360)


class Prompter:
    """Dialogs. Tests replace it with an object that has the same methods."""

    def __init__(self, window):
        self.window = window

    def warn(self, title, text):
        QMessageBox.warning(self.window, title, text)

    def problems(self, title, intro, problems):
        ProblemsDialog(title, intro, problems, self.window).exec()

    def ask_unsaved(self, name) -> str:
        """"save", "discard" or "cancel"."""
        box = QMessageBox(QMessageBox.Warning, "Unsaved changes", f"{name} has unsaved changes. Save them?",
                          QMessageBox.Save | QMessageBox.Discard | QMessageBox.Cancel, self.window)
        box.setDefaultButton(QMessageBox.Save)
        answer = box.exec()
        return {QMessageBox.Save: "save", QMessageBox.Discard: "discard"}.get(answer, "cancel")

    def ask_recover(self, recovery) -> str:
        """"recover", "discard" or "later"."""
        what = recovery.original or "an unsaved document"
        box = QMessageBox(QMessageBox.Question, "Recover unsaved changes",
                          f"disasm-gui stopped without saving {what}.\n"
                          f"An autosave from {recovery.when()} is available. Recover it?",
                          QMessageBox.Yes | QMessageBox.Discard | QMessageBox.Cancel, self.window)
        box.setDefaultButton(QMessageBox.Yes)
        answer = box.exec()
        return {QMessageBox.Yes: "recover", QMessageBox.Discard: "discard"}.get(answer, "later")

    def open_assembly(self, start, folder=False):
        """An assembly file (or, with folder, a folder of part meshes) to import, or None."""
        from .geometryactions import open_assembly

        return open_assembly(self.window, start, folder)

    def review_inference(self, summary, details, can_add) -> bool:
        """Show inferred unions and the differences; True to add the suggestions."""
        from .geometryactions import review_inference

        return review_inference(self.window, summary, details, can_add)
    def confirm(self, title, text) -> bool:
        """A yes / cancel question (Cancel is the default)."""
        box = QMessageBox(QMessageBox.Question, title, text, QMessageBox.Yes | QMessageBox.Cancel, self.window)
        box.setDefaultButton(QMessageBox.Cancel)
        return box.exec() == QMessageBox.Yes

    def ask_union(self, product, a=None, b=None):
        """The Add union dialog; the SetUnion command to push, or None (cancelled)."""
        from .uniondialog import UnionDialog

        dialog = UnionDialog(product, a, b, self.window)
        return dialog.command if dialog.exec() == QDialog.Accepted else None

    def open_file(self, start) -> str:
        path, _ = QFileDialog.getOpenFileName(self.window, "Open product", start, "Products (*.yaml *.yml);;All files (*)")
        return path or None

    def save_file(self, start) -> str:
        path, _ = QFileDialog.getSaveFileName(self.window, "Save product", start, "Products (*.yaml *.yml)")
        if path and not path.lower().endswith(PRODUCT_SUFFIXES):
            path += ".yaml"
        return path or None
