"""A document: the product being edited, its file, its undo history and who listens.

Views subscribe with ``add_listener(fn)``; ``fn(change)`` gets a ``Change`` after every
edit, undo and redo (``kind == "edit"``), when the servo costs are replaced (``"servo"``),
when the saved/modified state flips (``"clean"``) and after a save (``"saved"``).
``matrices()`` is computed on demand and kept until the next change.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable, Optional

from .product.commands import Command, CommandStack, StackEvent, default_validator
from .product.matrices import Matrices, compute_matrices
from .product.model import Product
from .loading import load_product
from .product.productfile import save_product


@dataclass
class Change:
    kind: str  # "edit", "servo", "clean", "saved"
    command: Optional[Command] = None
    reason: str = ""  # for edits: "do", "undo" or "redo"
    ids: frozenset = frozenset()  # items whose data changed
    structural: bool = False  # items added, removed, moved or renamed
    renamed: dict = field(default_factory=dict)  # old id -> new id, as the product is now


class Document:
    def __init__(self, product: Optional[Product] = None, path=None, validate=default_validator):
        self.product = product if product is not None else Product()
        self.path = str(path) if path is not None else None
        if self.path is not None and self.product.source is None:
            self.product.source = self.path
        self.stack = CommandStack(self.product, validate)
        self.stack.add_listener(self._on_stack)
        self.servo_table = {}
        self._trajectories = None
        self._matrices = None
        self._listeners = []

    # --- files -------------------------------------------------------------------------------
    @classmethod
    def open(cls, path) -> "Document":
        """Load a product file (raises productfile.ProductError listing its problems)."""
        return cls(load_product(path), path)

    def save(self, path=None) -> None:
        """Save to path (or the document's own); raises ProductError when it cannot."""
        target = str(path) if path is not None else self.path
        if target is None:
            raise ValueError("the document has no file yet: give a path")
        save_product(self.product, target)
        self.path = target
        self.product.source = target
        self.stack.set_clean()
        self._emit(Change("saved"))

    def mark_modified(self) -> None:
        """Say the product differs from its file (a recovered autosave, say)."""
        self.stack.reset_clean()

    @property
    def modified(self) -> bool:
        return not self.stack.is_clean()

    def display_name(self) -> str:
        return os.path.basename(self.path) if self.path else "Untitled"

    # --- editing -----------------------------------------------------------------------------
    def push(self, command: Command) -> bool:
        """Run an edit (raises CommandRefused, the product untouched, when it is not allowed)."""
        return self.stack.push(command)

    def undo(self):
        return self.stack.undo()

    def redo(self):
        return self.stack.redo()

    # --- derived data ------------------------------------------------------------------------
    def matrices(self) -> Matrices:
        if self._matrices is None:
            self._matrices = compute_matrices(self.product, self.servo_table)
        return self._matrices

    def trajectory_cache(self):
        """The document's ``costs.TrajectoryCache`` (made on first use; thread-safe)."""
        if self._trajectories is None:
            from .servo.costs import TrajectoryCache

            self._trajectories = TrajectoryCache()
        return self._trajectories

    def set_servo_table(self, table: dict) -> None:
        """Replace the servo costs (item, tool) -> cost that the C matrices include."""
        self.servo_table = dict(table or {})
        self._matrices = None
        self._emit(Change("servo"))

    # --- listeners ---------------------------------------------------------------------------
    def add_listener(self, fn: Callable) -> None:
        self._listeners.append(fn)

    def remove_listener(self, fn: Callable) -> None:
        if fn in self._listeners:
            self._listeners.remove(fn)

    def _emit(self, change: Change) -> None:
        for fn in list(self._listeners):
            fn(change)

    def _on_stack(self, event: StackEvent) -> None:
        if event.kind in ("do", "undo", "redo"):
            self._matrices = None
            c = event.command
            renamed = dict(c.renamed)
            if event.kind == "undo":
                renamed = {new: old for old, new in renamed.items()}
            self._emit(Change("edit", c, event.kind, frozenset(c.ids), c.structural, renamed))
        elif event.kind == "clean":
            self._emit(Change("clean"))
