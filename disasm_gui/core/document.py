"""A document: the product being edited, its file, its undo history and who listens.

Views subscribe with ``add_listener(fn)``; ``fn(change)`` gets a ``Change`` after every
edit, undo and redo (``kind == "edit"``), when the servo costs are replaced (``"servo"``),
when the saved/modified state flips (``"clean"``) and after a save (``"saved"``).
``matrices()`` is computed on demand; an edit of unions, fastenings, costs or memberships
updates it in place (``Change.cells`` then says which cells changed), any other edit that
moves a row or column has it computed again.

A document may hold a product with problems (a file opened to be fixed): ``problems()``
lists them as they are now (revalidated after every edit, undo and redo, with the file's
line where the problem was already in the file), ``valid`` says whether the product has
none (``file_problems``, what the file holds but the product cannot, do not count).
Edits are still refused when they would add a problem.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from .product.commands import Command, CommandStack, StackEvent, default_validator, touches
from .product.matrices import Matrices, compute_matrices, update_matrices, update_servo
from .product.model import Product
from .product.problems import Problem
from .loading import CHECKS, load_product, read_product
from .product import files, paths, productfile
from .product.productfile import save_product


@dataclass
class Change:
    kind: str  # "edit", "servo", "clean", "saved"
    command: Optional[Command] = None
    reason: str = ""  # for edits: "do", "undo" or "redo"
    ids: frozenset = frozenset()  # items whose data changed
    structural: bool = False  # items added, removed, moved or renamed
    renamed: dict = field(default_factory=dict)  # old id -> new id, as the product is now
    # matrix cells the edit changed, {"U_contact": [(row0, col0, row1, col1), ...], "C": ...};
    # None when unknown (any cell may have changed)
    cells: Optional[dict] = None


class Document:
    def __init__(self, product: Optional[Product] = None, path=None, validate=default_validator, file_problems=()):
        """``file_problems``: the problems found reading the product's file (located); those
        the product's own checks find again are followed as it changes, the others (what
        the file holds but the product cannot: a misspelt key, an entry that could not be
        read) are the file's: listed, but not blocking what needs a valid product."""
        self.product = product if product is not None else Product()
        self.path = str(path) if path is not None else None
        if self.path is not None and self.product.source is None:
            self.product.source = self.path
        self.stack = CommandStack(self.product, validate)
        self.stack.add_listener(self._on_stack)
        self.servo_table = {}
        self.relocated = []  # (where, old, new) file names the last save rewrote (paths.relocate)
        self._trajectories = None
        self._matrices = None
        self._listeners = []
        self._checked = (None, [])  # (what loading.CHECKS looked at, their problems)
        self.stack.problems()  # checked once here, then followed edit by edit
        self._set_file_problems(file_problems)

    def _set_file_problems(self, file_problems) -> None:
        self._as_read = {}  # (path, message) -> the located problem as read from the file
        self._file_only = []
        if not file_problems:
            return
        own = {(p.path, p.message) for p in self.product_problems()}
        for p in file_problems:
            key = (p.path, p.message)
            self._as_read.setdefault(key, p)
            if key not in own:
                self._file_only.append(p)

    # --- files -------------------------------------------------------------------------------
    @classmethod
    def open(cls, path) -> "Document":
        """Load a product file (raises productfile.ProductError listing its problems)."""
        return cls(load_product(path), path)

    @classmethod
    def read(cls, path):
        """(document or None, problems) for a product file; never raises. A file with problems
        still gives a document when a product could be made of it (to be fixed in the app);
        None only when it cannot be read at all (not there, not YAML, not a mapping)."""
        try:
            raw = files.read_bytes(path, productfile.MAX_FILE_BYTES, "product file")
        except files.InputFileError as exc:
            return None, [Problem(str(exc), "", str(path))]
        product, problems = read_product(raw, str(path), str(Path(path).parent))
        if product is None:
            return None, problems or [Problem("no product in the document", "", str(path))]
        return cls(product, path, file_problems=problems), problems

    def save(self, path=None) -> None:
        """Save to path (or the document's own); raises ProductError when it cannot."""
        target = str(path) if path is not None else self.path
        if target is None:
            raise ValueError("the document has no file yet: give a path")
        # saved into another folder, the relative file names (URDF, calibration, meshes)
        # are rewritten to name the same files from there; undone if the save fails
        old_dir = Path(self.path).parent if self.path else Path.cwd()
        moved = paths.relocate(self.product, old_dir, Path(target).parent)
        try:
            save_product(self.product, target)
        except BaseException:
            paths.unrelocate(self.product, moved)
            raise
        self.relocated = moved
        self.path = target
        self.product.source = target
        self.stack.revalidate()  # a URDF given by file name is looked for next to the product
        self._set_file_problems(self._read_back(target))  # a save keeps what it cannot change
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

    def _read_back(self, path) -> list:
        """The problems of the file as saved (a save edits the file: what the product
        cannot hold, a misspelt key say, stays in it)."""
        try:
            raw = files.read_bytes(path, productfile.MAX_FILE_BYTES, "product file")
        except (files.InputFileError, OSError):
            return []
        return read_product(raw, str(path), str(Path(path).parent))[1]

    # --- problems ----------------------------------------------------------------------------
    def problems(self) -> list:
        """Every problem, located (file, and line where the problem is one the file
        already had): the product's own, then the file's (``file_problems``); [] when none."""
        return self.product_problems() + self._file_only

    def product_problems(self) -> list:
        """The problems of the product as it is now (SPEC §1 rules, and loading's checks
        of the arm and meshes once those pass): what planning and the servo wait for."""
        live = self.stack.problems()
        out = [self._as_read.get((p.path, p.message)) or Problem(p.message, p.path, self.path) for p in live]
        return out or self._checked_problems()

    @property
    def valid(self) -> bool:
        """No product problem (the file's own problems do not count: see file_problems)."""
        return not self.product_problems()

    @property
    def file_problems(self) -> list:
        """Problems of the file as read (or last saved) that the product cannot hold: a
        misspelt key, an entry that could not be read. No edit in the app changes them
        (a save keeps the file's text where the product has nothing to say); they do not
        stop planning, which works on the product as read."""
        return list(self._file_only)

    def _checked_problems(self) -> list:
        """loading.CHECKS on a product otherwise valid (an arm the URDF cannot give, a mesh
        that cannot be read), run again only when what they look at changed."""
        r = self.product.robot
        base_dir = os.path.dirname(self.product.source) if self.product.source else None
        shapes = tuple((it.id, repr(getattr(it, "shape", None))) for it in self.product.components + self.product.fasteners
                       if getattr(it, "shape", None) is not None)
        key = (r.type, r.urdf, r.tip_frame, tuple(r.home), base_dir, shapes)
        if self._checked[0] != key:
            problems = []
            for check in CHECKS:
                problems += [p if p.file else Problem(p.message, p.path, self.path, p.line)
                             for p in check(self.product, base_dir)]
            self._checked = (key, problems)
        return list(self._checked[1])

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
        """Replace the servo costs (item, tool) -> cost that the C matrices include (the
        matrices follow in place where few costs changed: ``Change.cells`` says which)."""
        old, self.servo_table = self.servo_table, dict(table or {})
        cells = None
        if self._matrices is not None:
            cells = update_servo(self._matrices, self.product, old, self.servo_table)
            if cells is None:
                self._matrices = None
        self._emit(Change("servo", cells=cells))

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
            c = event.command
            cells = None
            if self._matrices is not None:
                cells = update_matrices(self._matrices, self.product, self.servo_table, touches(c))
                if cells is None:
                    self._matrices = None
            renamed = dict(c.renamed)
            if event.kind == "undo":
                renamed = {new: old for old, new in renamed.items()}
            self._emit(Change("edit", c, event.kind, frozenset(c.ids), c.structural, renamed, cells))
        elif event.kind == "clean":
            self._emit(Change("clean"))
