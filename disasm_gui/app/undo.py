"""The bridge between the core document and Qt: a QUndoStack over the core command stack.

Every edit in the app goes through ``Editor.push(command)``. The core stack runs and checks
the command first; only an accepted command gets a QUndoCommand proxy on the QUndoStack,
whose undo()/redo() call the core stack's. So the QUndoStack (its actions, texts and clean
state) mirrors the core history step for step. Document changes arrive as the ``changed``
signal; a refused edit as ``refused(message)`` (the window shows it in a message box), or
as ``refusedInPlace(message)`` when the view the edit came from shows it itself (a table
cell marks the cell: the window only puts it on the status line). ``notice(message)`` tells
the user what an accepted edit meant ("0: the gripper can no longer ...").
"""

from __future__ import annotations

from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from ..core.product.commands import Command, CommandRefused
from ..core.document import Change, Document


class _Proxy(QUndoCommand):
    """Stands for one core command on the QUndoStack."""

    def __init__(self, editor: "Editor", command: Command):
        super().__init__(command.text)
        self._editor = editor
        self._pushed = False  # QUndoStack.push calls redo() once: the core already did it

    def redo(self):
        if not self._pushed:
            self._pushed = True
            return
        self._editor.document.redo()

    def undo(self):
        self._editor.document.undo()


class Editor(QObject):
    """The open document, its undo stack, and the signals views listen to."""

    changed = Signal(object)  # a core Change
    documentReplaced = Signal(object)  # the new Document
    refused = Signal(str)
    refusedInPlace = Signal(str)  # refused, and already shown where the edit was made
    notice = Signal(str)  # what an accepted edit did, for the status line

    def __init__(self, document: Document = None, parent=None):
        super().__init__(parent)
        self.undo_stack = QUndoStack(self)
        self.last_refusal = None
        self.document = None
        self.set_document(document if document is not None else Document())

    def set_document(self, document: Document) -> None:
        if self.document is not None:
            self.document.remove_listener(self._on_change)
        self.document = document
        document.add_listener(self._on_change)
        self.undo_stack.clear()
        if document.modified:
            self.undo_stack.resetClean()
        self.documentReplaced.emit(document)

    @property
    def product(self):
        return self.document.product

    def push(self, command: Command, in_place: bool = False) -> bool:
        """Run an edit. False when it is not allowed (``refused`` emitted, or with
        ``in_place`` ``refusedInPlace``; the message is kept as ``last_refusal``) or when it
        changes nothing."""
        self.last_refusal = None
        try:
            done = self.document.push(command)
        except CommandRefused as exc:
            self.refuse(exc.message, in_place)
            return False
        if done:
            self.undo_stack.push(_Proxy(self, command))
        return done

    def refuse(self, message: str, in_place: bool = False) -> None:
        """Report input refused before any command could be made (bad cell text...)."""
        self.last_refusal = message
        (self.refusedInPlace if in_place else self.refused).emit(message)

    def tell(self, message: str) -> None:
        """Say what an accepted edit did (the status line)."""
        self.notice.emit(message)

    def mark_saved(self) -> None:
        self.undo_stack.setClean()

    def _on_change(self, change: Change) -> None:
        self.changed.emit(change)
