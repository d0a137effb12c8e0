"""The main window: product tree (left), the matrices (centre), the inspector (right).

Every edit is a core command pushed through the ``Editor`` (undo.py); every view is a model
over the core document. Other panels (the plan view, servo playback...) come in through
``add_panel``. Questions and messages to the user go through a ``Prompter`` so tests can
answer them without dialogs.
"""

from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtCore import QItemSelectionModel, QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QGuiApplication
from PySide6.QtWidgets import QAbstractItemView, QDockWidget, QHeaderView, QLabel, QMainWindow, QTreeView

from ..core.document import Document
from ..core.product.commands import DeleteItems, DuplicateItem
from ..core.product.model import Product
from ..core.product.problems import ProductError
from .actions import install_actions, install_menus, tree_menu
from .icons import icon
from .inspector import Inspector
from .itemediting import add_command, added_id, deletion_effects, target_parent
from .matrixtabs import MatrixTabs
from .problemspanel import install_problems_panel, show_problems_dock
from .prompter import PRODUCT_SUFFIXES, Prompter
from .treemodel import ProductTreeModel
from .undo import Editor
from .windowstate import (
    SPLITTER_HANDLE, add_recent, dock_size, first_geometry, layout_problems, recent_files, restore_layout, save_layout,
)
from .worker import Worker

APP_NAME = "disasm-gui"


def _servo_table(product, cache, state=None):
    """costs.servo_cost_table in the worker thread (imported there: it loads Pinocchio)."""
    from ..core.servo.costs import servo_cost_table

    return servo_cost_table(product, state=state, cache=cache)


class MainWindow(QMainWindow):
    itemSelected = Signal(object)  # the selected item id (None: the product), for added panels

    def __init__(self, settings: QSettings = None, prompter=None, recovery=None, autosave_ms=30_000,
                 servo_costs=True, plan_panels=True, parent=None):
        """``servo_costs``: keep the document's servo cost table (the servo part of C)
        computed in the background after every edit. ``plan_panels``: install the plan view
        and the servo playback (planview.install_plan_panels); off for tests of the editor
        alone."""
        super().__init__(parent)
        self.settings = settings
        self.prompter = prompter if prompter is not None else Prompter(self)
        self.recovery = recovery
        self.messages = []  # every message shown to the user, newest last
        self._syncing = False
        self._shown_once = False
        self._autosaved_path = None  # the original path of the autosave this window wrote
        self._dock_defaults = {}  # dock -> (area, share, minimum): where reset_layout puts it
        self._layout_restored = False
        self._starts_hidden = set()
        self.setWindowIcon(icon("app"))
        self.setObjectName("MainWindow")
        self.setDockNestingEnabled(True)
        # dock separators wide enough to grab (the style's are 1-4 px)
        self.setStyleSheet(f"QMainWindow::separator {{ width: {SPLITTER_HANDLE}px; height: {SPLITTER_HANDLE}px; }}")
        # the tree and the inspector run the full height; bottom panels sit under the centre
        self.setCorner(Qt.BottomLeftCorner, Qt.LeftDockWidgetArea)
        self.setCorner(Qt.BottomRightCorner, Qt.RightDockWidgetArea)

        self.editor = Editor(Document(), self)
        self.editor.refused.connect(self._on_refused)
        self.editor.refusedInPlace.connect(self._on_refused_in_place)
        self.editor.notice.connect(self._on_notice)
        self.editor.changed.connect(self._on_change)
        self.editor.documentReplaced.connect(self._on_replaced)
        self.editor.undo_stack.cleanChanged.connect(self._on_clean_changed)

        self._make_tree()
        self._make_matrices()
        self.inspector = Inspector(self.editor, self)
        self.inspector.selectRequested.connect(lambda i: self.select(i))
        self.inspector_dock = self._dock(self.inspector, "Inspector", "inspector", Qt.RightDockWidgetArea,
                                         share=0.23, minimum=self.inspector.comfortable_width())
        install_actions(self)
        install_menus(self)
        self.problems_panel = install_problems_panel(self)
        self.status_label = QLabel()
        self.statusBar().addPermanentWidget(self.status_label)

        self.autosave_timer = QTimer(self)
        self.autosave_timer.setInterval(autosave_ms)
        self.autosave_timer.timeout.connect(self.autosave)
        self.worker = Worker(self)
        self.servo_costs = servo_costs
        self.servo_state = "off"  # "off", "computing", "ready", "failed"

        self.setAcceptDrops(True)
        self.resize(first_geometry(self._available()).size())
        self._on_replaced(self.editor.document)
        self.plan_panels = None
        if plan_panels:
            from .planpanels import install_plan_panels  # the plan view (a tab) and the servo playback (a dock)

            self.plan_panels = install_plan_panels(self)
        # every dock exists now: restore the saved layout once (a dock restored on its own
        # after the rest lands outside the dock areas), else start from the screen's size
        self._starts_hidden = {d for d in self._dock_defaults if d.isHidden()}  # e.g. Problems, until there are some
        self._layout_restored = restore_layout(self, self.settings)
        if not self._layout_restored:
            self.setGeometry(first_geometry(self._available()))

    # --- construction --------------------------------------------------------------------------
    def _dock(self, widget, title, name, area, share=0.2, minimum=0):
        """The one place docks are made. ``share``: its default width (left, right) or
        height (top, bottom) as a fraction of the window's, at least ``minimum`` pixels."""
        dock = QDockWidget(title, self)
        dock.setObjectName(f"dock-{name}")
        dock.setWidget(widget)
        self.addDockWidget(area, dock)
        self._dock_defaults[dock] = (area, share, minimum)
        return dock

    def _make_tree(self):
        self.tree_model = ProductTreeModel(self.editor, self)
        tree = QTreeView()
        tree.setModel(self.tree_model)
        tree.setUniformRowHeights(True)  # rows of one height: an edit never measures the whole tree
        # a new document resets the model after this window heard of it: expand on the reset
        self.tree_model.modelReset.connect(tree.expandAll)
        tree.setSelectionMode(QAbstractItemView.ExtendedSelection)
        tree.setDragDropMode(QAbstractItemView.DragDrop)
        tree.setDefaultDropAction(Qt.MoveAction)
        tree.setDragEnabled(True)
        tree.setAcceptDrops(True)
        tree.setDropIndicatorShown(True)
        tree.setEditTriggers(QAbstractItemView.EditKeyPressed | QAbstractItemView.SelectedClicked)
        tree.setContextMenuPolicy(Qt.CustomContextMenu)
        tree.customContextMenuRequested.connect(self._tree_menu)
        tree.header().setSectionResizeMode(0, QHeaderView.Interactive)
        tree.header().resizeSection(0, 190)
        tree.selectionModel().currentChanged.connect(self._on_tree_current)
        self.tree = tree
        tree.setMinimumWidth(200)
        self.tree_dock = self._dock(tree, "Product", "tree", Qt.LeftDockWidgetArea, share=0.19, minimum=300)

    def _make_matrices(self):
        self.tabs = MatrixTabs(self.editor, self)
        self.tabs.rowChosen.connect(self._on_matrix_row)
        self.matrix_models = self.tabs.models
        self.matrix_views = self.tabs.views
        self.tool_combo = self.tabs.tool_combo
        self.setCentralWidget(self.tabs)

    def add_panel(self, widget, title: str, area=Qt.RightDockWidgetArea, name: str = None, share=0.25,
                  minimum=0):
        """Add a panel: a dock widget in ``area``, or with ``area=None`` a tab next to the
        matrices. Returns the dock (or the tab index). The View menu gets a toggle. Panels
        added while the window is constructed (before the saved layout is restored) come
        back where the user left them; ``share`` and ``minimum``: see ``_dock``."""
        name = name or title.lower().replace(" ", "-")
        if area is None:
            return self.tabs.addTab(widget, title)
        dock = self._dock(widget, title, name, area, share, minimum)
        self.view_menu.addAction(dock.toggleViewAction())
        return dock

    # --- document life ---------------------------------------------------------------------------
    @property
    def document(self) -> Document:
        return self.editor.document

    def new_document(self) -> bool:
        if not self.maybe_save():
            return False
        self._drop_autosave()
        self.editor.set_document(Document(Product(name="Untitled product")))
        return True

    def open_dialog(self) -> bool:
        if not self.maybe_save():
            return False
        start = os.path.dirname(self.document.path) if self.document.path else str(Path.cwd())
        path = self.prompter.open_file(start)
        return self.open_path(path, ask=False) if path else False

    def open_path(self, path, ask=True) -> bool:
        """Open a product file. A file with problems opens too, its problems in the Problems
        panel (to be fixed here); one that is no product at all (not YAML, unreadable) is
        not opened: the panel says why and the window keeps what it shows."""
        if ask and not self.maybe_save():
            return False
        doc, problems = Document.read(path)
        if doc is None:
            self.problems_panel.show_unreadable(path, problems)
            self._show_problems_dock()
            first = problems[0].message if problems else "no product in it"
            self.statusBar().showMessage(f"Cannot open {path}: {first}", 15000)
            return False
        self._drop_autosave()
        self.editor.set_document(doc)
        add_recent(self.settings, doc.path)
        problems = doc.problems()
        if problems:
            self._show_problems_dock()
            n = len(problems)
            self.statusBar().showMessage(f"Opened {doc.path} with {n} problem{'s' if n != 1 else ''}: "
                                         "fix them here (see Problems)", 15000)
        else:
            self.statusBar().showMessage(f"Opened {doc.path}", 5000)
        return True

    def _show_problems_dock(self):
        show_problems_dock(self)

    def open_document(self, doc: Document) -> None:
        """Show a document made elsewhere (a recovered autosave)."""
        self._drop_autosave()
        self.editor.set_document(doc)
        if doc.problems():
            self._show_problems_dock()

    def save(self) -> bool:
        if self.document.path is None:
            return self.save_as()
        return self._save_to(self.document.path)

    def save_as(self) -> bool:
        start = self.document.path or str(Path.cwd() / "product.yaml")
        path = self.prompter.save_file(start)
        return self._save_to(path) if path else False

    def _save_to(self, path) -> bool:
        old_path = self.document.path
        try:
            self.document.save(path)
        except ProductError as exc:
            self.prompter.problems("Cannot save", f"Could not save {path}:", exc.problems)
            return False
        self.editor.mark_saved()
        if old_path != self.document.path:
            self._drop_autosave(old_path)
        self._drop_autosave()
        add_recent(self.settings, self.document.path)
        self._update_title()
        moved = self.document.relocated
        if moved:
            self.statusBar().showMessage(
                f"Saved {self.document.path}; {len(moved)} file name(s) rewritten to point from its folder "
                f"(" + ", ".join(f"{where}: {new}" for where, _old, new in moved[:3])
                + (", …" if len(moved) > 3 else "") + ")", 15000)
        else:
            self.statusBar().showMessage(f"Saved {self.document.path}", 5000)
        return True

    def maybe_save(self) -> bool:
        """True when it is fine to drop the document (saved, discarded or not modified)."""
        if not self.document.modified:
            return True
        answer = self.prompter.ask_unsaved(self.document.display_name())
        if answer == "save":
            return self.save()
        return answer == "discard"

    # --- layout ------------------------------------------------------------------------------
    def _available(self):
        screen = self.screen() or QGuiApplication.primaryScreen()
        return screen.availableGeometry()

    def _default_dock_sizes(self):
        """Each docked panel at its default share of the window (windowstate.dock_size)."""
        for horizontal in (True, False):
            extent = self.width() if horizontal else self.height()
            docks, sizes = [], []
            for dock, (area, share, minimum) in self._dock_defaults.items():
                if dock.isFloating() or (area in (Qt.LeftDockWidgetArea, Qt.RightDockWidgetArea)) != horizontal:
                    continue
                docks.append(dock)
                sizes.append(dock_size(share, minimum, extent))
            if docks:
                self.resizeDocks(docks, sizes, Qt.Horizontal if horizontal else Qt.Vertical)

    def reset_layout(self):
        """View › Reset layout: every panel docked where it starts, shown, at its default
        size; a window that is not maximized is sized from the screen again."""
        for dock, (area, _share, _minimum) in self._dock_defaults.items():
            shown = dock.isVisible() or dock not in self._starts_hidden
            dock.setFloating(False)
            self.addDockWidget(area, dock)
            dock.setVisible(shown)
        self.addToolBar(Qt.TopToolBarArea, self.toolbar)
        self.toolbar.show()
        if not (self.isMaximized() or self.isFullScreen()):
            self.setGeometry(first_geometry(self._available()))
        self._default_dock_sizes()

    def _check_layout(self):
        """After showing a restored layout: reset it when it does not fit (windowstate.layout_problems)."""
        problems = layout_problems(self)
        if problems:
            self.reset_layout()
            self.statusBar().showMessage("The saved layout did not fit this screen (" + problems[0]
                                         + "): the default layout is back.", 10000)
        return problems

    def showEvent(self, event):
        super().showEvent(event)
        if not self._shown_once:
            self._shown_once = True
            if self._layout_restored:
                QTimer.singleShot(0, self._check_layout)  # once the restored layout is laid out
            else:
                self._default_dock_sizes()

    def closeEvent(self, event):
        if not self.maybe_save():
            event.ignore()
            return
        self.autosave_timer.stop()
        if self.plan_panels is not None:
            self.plan_panels.view.shutdown()  # its planning, trajectory and video threads, its timers
        self.worker.shutdown()
        self.statusBar().clearMessage()  # stops the status bar's message timer
        self._drop_autosave()
        save_layout(self, self.settings)
        event.accept()

    # --- autosave ------------------------------------------------------------------------------
    def autosave(self):
        if self.recovery is None or not self.document.modified:
            return None
        path = self.recovery.write(self.document.product, self.document.path)
        if path is None:  # a read-only or full folder: said once, in the status bar
            failure = self.recovery.take_failure()
            if failure:
                self.statusBar().showMessage(failure)
            return None
        self._autosaved_path = self.document.path
        return path

    def _drop_autosave(self, original="unset"):
        if self.recovery is None:
            return
        original = self.document.path if original == "unset" else original
        self.recovery.remove(original)
        if self._autosaved_path != original:
            self.recovery.remove(self._autosaved_path)

    # --- settings ------------------------------------------------------------------------------
    def recent_files(self) -> list:
        return recent_files(self.settings)

    def _fill_recent_menu(self):
        self.recent_menu.clear()
        files = self.recent_files()
        for f in files:
            act = self.recent_menu.addAction(os.path.basename(f))
            act.setToolTip(f)
            act.setStatusTip(f)
            act.triggered.connect(lambda _c=False, f=f: self.open_path(f))
        if not files:
            self.recent_menu.addAction("(none)").setEnabled(False)

    # --- reactions -----------------------------------------------------------------------------
    def _on_replaced(self, doc):
        self.refresh_servo_costs()
        self._fill_tool_combo()
        self.inspector.show_item(None)
        self._update_title()
        self._update_status()
        if doc.modified:
            self.autosave_timer.start()
        else:
            self.autosave_timer.stop()

    def _on_change(self, change):
        if change.kind == "servo":
            self._update_status()
        if change.kind != "edit":
            return
        self.refresh_servo_costs()
        self._update_status()
        self._update_title()
        if change.structural:
            self._fill_tool_combo()
            for key in change.ids:
                ix = self.tree_model.index_for_id(key)
                if ix.isValid() and self.tree_model.kind_at(ix) == "subassembly":
                    self.tree.expand(ix)

    def _on_clean_changed(self, clean):
        self._update_title()
        if clean:
            self.autosave_timer.stop()
        elif self.recovery is not None:
            self.autosave_timer.start()

    def _on_refused(self, message):
        self.messages.append(message)
        self.statusBar().showMessage(f"Refused: {message}", 10000)
        self.prompter.warn("Edit refused", message)

    def _on_refused_in_place(self, message):
        """Refused, and already shown where the edit was made (a marked cell): no box."""
        self.messages.append(message)
        self.statusBar().showMessage(f"Refused: {message}", 15000)

    def _on_notice(self, message):
        self.messages.append(message)
        self.statusBar().showMessage(message, 10000)

    def _update_title(self):
        doc = self.document
        self.setWindowTitle(f"{doc.display_name()}[*] — {doc.product.name} — {APP_NAME}")
        self.setWindowModified(not self.editor.undo_stack.isClean())

    def _update_status(self):
        p = self.document.product
        servo = {"off": "servo costs off", "computing": "servo costs: computing…", "ready": "servo costs included",
                 "failed": "servo costs failed", "blocked": "servo costs off: the product has problems"}[self.servo_state]
        self.status_label.setText(
            f"{len(p.components)} components · {len(p.fasteners)} fasteners · {len(p.subassemblies)} subassemblies"
            f" · {len(p.unions)} unions · {len(p.tools)} tools · {servo}"
        )

    # --- servo costs (the servo part of C, SPEC §3) ------------------------------------------------
    def refresh_servo_costs(self):
        """Recompute the document's servo cost table in the background (a newer request
        supersedes a running one). The product is copied: edits may go on meanwhile."""
        if not self.servo_costs:
            return
        doc = self.document
        if not doc.valid:  # the servo needs a valid product: nothing starts until it is
            self.worker.cancel("servo-costs")
            self.servo_state = "blocked"
            self._update_status()
            return
        task = self.worker.start("servo-costs", _servo_table, doc.product.copy(), doc.trajectory_cache())
        task.finished.connect(lambda table, d=doc: self._servo_done(d, table))
        task.failed.connect(self._servo_failed)
        self.servo_state = "computing"
        self._update_status()

    def _servo_done(self, doc, table):
        if doc is not self.document:
            return
        self.servo_state = "ready"
        doc.set_servo_table(table)

    def _servo_failed(self, exc):
        self.servo_state = "failed"
        self._update_status()
        self.statusBar().showMessage(f"Servo costs could not be computed: {exc}", 10000)

    def _fill_tool_combo(self):
        self.tabs.fill_tool_combo(self.document.product.tool_ids())

    # --- selection shared by the tree, the tables and the inspector ------------------------------
    def current_id(self):
        return self.inspector.item_id

    def select(self, item_id, source=None):
        """Select an item (None: the product) everywhere but in source."""
        if self._syncing:
            return
        self._syncing = True
        try:
            section = None
            if item_id is not None and self.document.product.kind_of(item_id) is None:
                item_id = None
            if source is not self.tree:
                ix = self.tree_model.index_for_id(item_id)
                if ix.isValid():  # the item alone: a selection made before does not stay
                    flags = QItemSelectionModel.ClearAndSelect | QItemSelectionModel.Rows
                    self.tree.selectionModel().setCurrentIndex(ix, flags)
                    self.tree.scrollTo(ix)
            self.tabs.show_item(item_id, source)
            self.inspector.show_item(item_id, section)
        finally:
            self._syncing = False
        self.itemSelected.emit(item_id)

    def _on_tree_current(self, current, _previous):
        if self._syncing:
            return
        kind = self.tree_model.kind_at(current)
        if kind == "tools":
            self.inspector.show_item(None, "tools")
            return
        self.select(self.tree_model.id_at(current), source=self.tree)

    def _on_matrix_row(self, view, item_id):
        if not self._syncing:
            self.select(item_id, source=view)

    def selected_ids(self) -> list:
        rows = self.tree.selectionModel().selectedRows(0)
        ids = [self.tree_model.id_at(ix) for ix in rows]
        ids = [i for i in ids if i is not None]
        cur = self.tree_model.id_at(self.tree.currentIndex())
        if not ids and cur is not None:
            ids = [cur]
        return ids

    # --- tree actions ----------------------------------------------------------------------------
    def _tree_menu(self, pos):
        tree_menu(self).exec(self.tree.viewport().mapToGlobal(pos))

    def _target_parent(self):
        """The subassembly new items go into: the selected one, or the selected item's parent."""
        ix = self.tree.currentIndex()
        return target_parent(self.document.product, self.tree_model.kind_at(ix), self.tree_model.id_at(ix))

    def add_item(self, kind):
        """Add a new item (a fresh id) and select it; returns the new id or None."""
        command, why_not = add_command(self.document.product, kind, self.selected_ids(), self._target_parent())
        if command is None:
            self.editor.refuse(why_not)
            return None
        if not self.editor.push(command):
            return None
        new_id = added_id(command)
        self.select(new_id)
        return new_id

    def delete_selected(self) -> bool:
        """Delete the selected items; more than one, or one that takes unions, members,
        fastener links or costs with it, only after the user agreed to the list of what goes."""
        ids = self.selected_ids()
        if not ids:
            return False
        lines, ask = deletion_effects(self.document.product, ids)
        if ask:
            text = "This deletes:\n" + "\n".join(f"• {line}" for line in lines) + "\n\n(Undo brings it all back.)"
            if not self.prompter.confirm("Delete", text):
                return False
        return self.editor.push(DeleteItems(ids))

    def add_union_dialog(self, a=None, b=None) -> bool:
        """Edit › Add union…: ask for the union (the current component is the first end)."""
        p = self.document.product
        if len(p.components) < 2:
            self.editor.refuse("a union joins two components: add another component first")
            return False
        if a is None and p.kind_of(self.current_id()) == "component":
            a = self.current_id()
        command = self.prompter.ask_union(p, a, b)
        if command is None or not self.editor.push(command):
            return False
        self.select(command.a)
        return True

    def duplicate_selected(self):
        key = self.tree_model.id_at(self.tree.currentIndex())
        if key is None:
            return None
        command = DuplicateItem(key)
        if self.editor.push(command):
            self.select(command.new_id)
            return command.new_id
        return None

    def rename_selected(self):
        ix = self.tree.currentIndex()
        if ix.isValid():
            self.tree.edit(ix.siblingAtColumn(0))

    # --- files dropped on the window -----------------------------------------------------------
    @staticmethod
    def _dropped_product(mime):
        if mime is None or not mime.hasUrls():
            return None
        for url in mime.urls():
            if url.isLocalFile() and url.toLocalFile().lower().endswith(PRODUCT_SUFFIXES):
                return url.toLocalFile()
        return None

    def dragEnterEvent(self, event):
        if self._dropped_product(event.mimeData()):
            event.acceptProposedAction()
        else:
            event.ignore()

    def dropEvent(self, event):
        path = self._dropped_product(event.mimeData())
        if path:
            event.acceptProposedAction()
            self.open_path(path)

    # --- screenshots ---------------------------------------------------------------------------
    def screenshot(self, out, size=(1440, 900), select=None) -> bool:
        """Lay the window out (offscreen works) and write it as a PNG (screenshots.py)."""
        from .screenshots import window_screenshot

        return window_screenshot(self, out, size, select)
