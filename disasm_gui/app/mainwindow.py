"""The main window: product tree (left), the matrices (centre), the inspector (right).

Every edit is a core command pushed through the ``Editor`` (undo.py); every view is a model
over the core document. Other panels (the plan view, servo playback...) come in through
``add_panel``. Questions and messages to the user go through a ``Prompter`` so tests can
answer them without dialogs.
"""

from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtCore import QByteArray, QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QAbstractItemView, QComboBox, QDialog, QDialogButtonBox, QDockWidget, QFileDialog, QHBoxLayout,
    QHeaderView, QLabel, QMainWindow, QMenu, QMessageBox, QStyle, QTabWidget, QTreeWidget, QTreeWidgetItem,
    QTreeView, QVBoxLayout, QWidget,
)

from ..core.product.commands import AddItem, DeleteItems, DuplicateItem, Macro, group_items, new_item, parent_of, unique_id
from ..core.document import Document
from ..core.product.model import Component, Product, Subassembly
from ..core.product.problems import ProductError
from .icons import icon
from .inspector import Inspector
from .matrixmodels import MATRIX_NAMES, TITLES, MatrixModel
from .matrixview import MatrixView
from .treemodel import ProductTreeModel
from .undo import Editor
from .worker import Worker

APP_NAME = "disasm-gui"
MAX_RECENT = 8
PRODUCT_SUFFIXES = (".yaml", ".yml")


def _servo_table(product, cache, state=None):
    """costs.servo_cost_table in the worker thread (imported there: it loads Pinocchio)."""
    from ..core.servo.costs import servo_cost_table

    return servo_cost_table(product, state=state, cache=cache)


# --------------------------------------------------------------------------------------------
# Talking to the user
# --------------------------------------------------------------------------------------------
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

    def open_file(self, start) -> str:
        path, _ = QFileDialog.getOpenFileName(self.window, "Open product", start, "Products (*.yaml *.yml);;All files (*)")
        return path or None

    def save_file(self, start) -> str:
        path, _ = QFileDialog.getSaveFileName(self.window, "Save product", start, "Products (*.yaml *.yml)")
        if path and not path.lower().endswith(PRODUCT_SUFFIXES):
            path += ".yaml"
        return path or None


# --------------------------------------------------------------------------------------------
# The window
# --------------------------------------------------------------------------------------------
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
        self.setWindowIcon(icon("app"))
        self.setObjectName("MainWindow")
        self.setDockNestingEnabled(True)
        # the tree and the inspector run the full height; bottom panels sit under the centre
        self.setCorner(Qt.BottomLeftCorner, Qt.LeftDockWidgetArea)
        self.setCorner(Qt.BottomRightCorner, Qt.RightDockWidgetArea)

        self.editor = Editor(Document(), self)
        self.editor.refused.connect(self._on_refused)
        self.editor.changed.connect(self._on_change)
        self.editor.documentReplaced.connect(self._on_replaced)
        self.editor.undo_stack.cleanChanged.connect(self._on_clean_changed)

        self._make_tree()
        self._make_matrices()
        self.inspector = Inspector(self.editor, self)
        self.inspector.selectRequested.connect(lambda i: self.select(i))
        self.inspector_dock = self._dock(self.inspector, "Inspector", "inspector", Qt.RightDockWidgetArea)
        self._make_actions()
        self._make_menus()
        self.status_label = QLabel()
        self.statusBar().addPermanentWidget(self.status_label)

        self.autosave_timer = QTimer(self)
        self.autosave_timer.setInterval(autosave_ms)
        self.autosave_timer.timeout.connect(self.autosave)
        self.worker = Worker(self)
        self.servo_costs = servo_costs
        self.servo_state = "off"  # "off", "computing", "ready", "failed"

        self.setAcceptDrops(True)
        self.resize(1400, 880)
        self.resizeDocks([self.tree_dock, self.inspector_dock], [330, 350], Qt.Horizontal)
        self._restore_layout()
        self._on_replaced(self.editor.document)
        self.plan_panels = None
        if plan_panels:
            from .planview import install_plan_panels  # the plan view (a tab) and the servo playback (a dock)

            self.plan_panels = install_plan_panels(self)
        self.resizeDocks([self.tree_dock, self.inspector_dock], [330, 350], Qt.Horizontal)

    # --- construction --------------------------------------------------------------------------
    def _dock(self, widget, title, name, area):
        dock = QDockWidget(title, self)
        dock.setObjectName(f"dock-{name}")
        dock.setWidget(widget)
        self.addDockWidget(area, dock)
        return dock

    def _make_tree(self):
        self.tree_model = ProductTreeModel(self.editor, self)
        tree = QTreeView()
        tree.setModel(self.tree_model)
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
        self.tree_dock = self._dock(tree, "Product", "tree", Qt.LeftDockWidgetArea)

    def _make_matrices(self):
        self.tabs = QTabWidget()
        self.tabs.setDocumentMode(True)
        self.matrix_models = {}
        self.matrix_views = {}
        for name in MATRIX_NAMES:
            model = MatrixModel(self.editor, name, parent=self)
            view = MatrixView(self.editor)
            view.setModel(model)
            view.selectionModel().currentChanged.connect(lambda cur, _prev, v=view: self._on_matrix_current(v, cur))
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
            top.addWidget(desc, 1)
            lay.addLayout(top)
            lay.addWidget(view, 1)
            self.tabs.addTab(page, TITLES[name])
            self.matrix_models[name] = model
            self.matrix_views[name] = view
        self.setCentralWidget(self.tabs)

    def _action(self, text, slot, shortcut=None, tip=None, icon_kind=None, context=None):
        act = QAction(text, self)
        if shortcut is not None:
            act.setShortcut(QKeySequence(shortcut))
        if tip:
            act.setStatusTip(tip)
            act.setToolTip(tip)
        if icon_kind:
            act.setIcon(icon(icon_kind))
        if context is not None:
            act.setShortcutContext(context)
        act.triggered.connect(lambda _checked=False: slot())
        return act

    def _make_actions(self):
        st = self.style()
        self.act_new = self._action("&New", self.new_document, QKeySequence.New, "Start an empty product")
        self.act_new.setIcon(st.standardIcon(QStyle.SP_FileIcon))
        self.act_open = self._action("&Open…", self.open_dialog, QKeySequence.Open, "Open a product file")
        self.act_open.setIcon(st.standardIcon(QStyle.SP_DialogOpenButton))
        self.act_save = self._action("&Save", self.save, QKeySequence.Save, "Save the product")
        self.act_save.setIcon(st.standardIcon(QStyle.SP_DialogSaveButton))
        self.act_save_as = self._action("Save &As…", self.save_as, QKeySequence.SaveAs, "Save under another name")
        self.act_quit = self._action("&Quit", self.close, QKeySequence.Quit, "Close the window")
        self.act_undo = self.editor.undo_stack.createUndoAction(self, "&Undo")
        self.act_undo.setShortcut(QKeySequence.Undo)
        self.act_undo.setIcon(st.standardIcon(QStyle.SP_ArrowBack))
        self.act_redo = self.editor.undo_stack.createRedoAction(self, "&Redo")
        self.act_redo.setShortcut(QKeySequence.Redo)
        self.act_redo.setIcon(st.standardIcon(QStyle.SP_ArrowForward))
        tree_ctx = Qt.WidgetWithChildrenShortcut
        self.act_add_component = self._action("Add &component", lambda: self.add_item("component"), "Ctrl+Shift+C",
                                              "Add a component to the selected subassembly", "component")
        self.act_add_fastener = self._action("Add &fastener", lambda: self.add_item("fastener"), "Ctrl+Shift+F",
                                             "Add a fastener to the selected subassembly", "fastener")
        self.act_add_subassembly = self._action("Add &subassembly", lambda: self.add_item("subassembly"), "Ctrl+Shift+S",
                                                "Group the selected items into a new subassembly (or start one "
                                                "with a new component)", "subassembly")
        self.act_add_tool = self._action("Add &tool", lambda: self.add_item("tool"), "Ctrl+Shift+T", "Add a tool", "tool")
        self.act_duplicate = self._action("D&uplicate", self.duplicate_selected, "Ctrl+D", "Duplicate the selected item",
                                          context=tree_ctx)
        self.act_rename = self._action("&Rename", self.rename_selected, "F2", "Edit the selected item's id", context=tree_ctx)
        self.act_delete = self._action("&Delete", self.delete_selected, QKeySequence.Delete,
                                       "Delete the selected items", context=tree_ctx)
        self.act_delete.setIcon(st.standardIcon(QStyle.SP_TrashIcon))
        for act in (self.act_duplicate, self.act_rename, self.act_delete):
            self.tree.addAction(act)

    def _make_menus(self):
        mb = self.menuBar()
        file_menu = mb.addMenu("&File")
        file_menu.addActions([self.act_new, self.act_open])
        self.recent_menu = file_menu.addMenu("Open &Recent")
        self.recent_menu.aboutToShow.connect(self._fill_recent_menu)
        file_menu.addSeparator()
        file_menu.addActions([self.act_save, self.act_save_as])
        file_menu.addSeparator()
        file_menu.addAction(self.act_quit)
        edit = mb.addMenu("&Edit")
        edit.addActions([self.act_undo, self.act_redo])
        edit.addSeparator()
        edit.addActions([self.act_add_component, self.act_add_fastener, self.act_add_subassembly, self.act_add_tool])
        edit.addSeparator()
        edit.addActions([self.act_duplicate, self.act_rename, self.act_delete])
        self.view_menu = mb.addMenu("&View")
        self.view_menu.addAction(self.tree_dock.toggleViewAction())
        self.view_menu.addAction(self.inspector_dock.toggleViewAction())
        help_menu = mb.addMenu("&Help")
        help_menu.addAction(self._action("&About", self._about))

        tb = self.addToolBar("Main")
        tb.setObjectName("toolbar-main")
        tb.addActions([self.act_new, self.act_open, self.act_save])
        tb.addSeparator()
        tb.addActions([self.act_undo, self.act_redo])
        tb.addSeparator()
        tb.addActions([self.act_add_component, self.act_add_fastener, self.act_add_subassembly, self.act_add_tool,
                       self.act_delete])
        self.toolbar = tb

    def add_panel(self, widget, title: str, area=Qt.RightDockWidgetArea, name: str = None):
        """Add a panel: a dock widget in ``area``, or with ``area=None`` a tab next to the
        matrices. Returns the dock (or the tab index). The View menu gets a toggle."""
        name = name or title.lower().replace(" ", "-")
        if area is None:
            return self.tabs.addTab(widget, title)
        dock = self._dock(widget, title, name, area)
        self.view_menu.addAction(dock.toggleViewAction())
        if self.settings is not None and self.settings.contains("windowState"):
            self.restoreDockWidget(dock)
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
        """Open a product file; a file with problems opens the problems dialog instead."""
        if ask and not self.maybe_save():
            return False
        try:
            doc = Document.open(path)
        except ProductError as exc:
            self.prompter.problems("Cannot open product", f"{path} has problems:", exc.problems)
            return False
        self._drop_autosave()
        self.editor.set_document(doc)
        self._add_recent(doc.path)
        self.statusBar().showMessage(f"Opened {doc.path}", 5000)
        return True

    def open_document(self, doc: Document) -> None:
        """Show a document made elsewhere (a recovered autosave)."""
        self._drop_autosave()
        self.editor.set_document(doc)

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
        self._add_recent(self.document.path)
        self._update_title()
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

    def _default_dock_sizes(self):
        self.resizeDocks([self.tree_dock, self.inspector_dock], [330, 360], Qt.Horizontal)

    def showEvent(self, event):
        super().showEvent(event)
        if not self._shown_once:
            self._shown_once = True
            if self.settings is None or not self.settings.contains("windowState"):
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
        self._save_layout()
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
        if self.settings is None:
            return []
        value = self.settings.value("recentFiles", [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in (value or [])]

    def _add_recent(self, path):
        if self.settings is None or not path:
            return
        path = os.path.abspath(path)
        files = [f for f in self.recent_files() if f != path]
        self.settings.setValue("recentFiles", [path] + files[: MAX_RECENT - 1])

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

    def _save_layout(self):
        if self.settings is None:
            return
        self.settings.setValue("geometry", self.saveGeometry())
        self.settings.setValue("windowState", self.saveState())

    def _restore_layout(self):
        if self.settings is None:
            return
        geometry = self.settings.value("geometry")
        state = self.settings.value("windowState")
        if isinstance(geometry, QByteArray):
            self.restoreGeometry(geometry)
        if isinstance(state, QByteArray):
            self.restoreState(state)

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

    def _update_title(self):
        doc = self.document
        self.setWindowTitle(f"{doc.display_name()}[*] — {doc.product.name} — {APP_NAME}")
        self.setWindowModified(not self.editor.undo_stack.isClean())

    def _update_status(self):
        p = self.document.product
        servo = {"off": "servo costs off", "computing": "servo costs: computing…", "ready": "servo costs included",
                 "failed": "servo costs failed"}[self.servo_state]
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
        tools = self.document.product.tool_ids()
        model = self.matrix_models["C"]
        current = [self.tool_combo.itemData(i) for i in range(self.tool_combo.count())]
        if current == tools and self.tool_combo.currentData() == model.tool:
            return
        self.tool_combo.blockSignals(True)
        self.tool_combo.clear()
        for t in tools:
            self.tool_combo.addItem(icon("tool"), t, t)
        if model.tool in tools:
            self.tool_combo.setCurrentIndex(tools.index(model.tool))
        self.tool_combo.blockSignals(False)

    def _on_tool_chosen(self, row):
        if row >= 0:
            self.matrix_models["C"].set_tool(self.tool_combo.itemData(row))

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
                if ix.isValid():
                    self.tree.setCurrentIndex(ix)
                    self.tree.scrollTo(ix)
            for view in self.matrix_views.values():
                if view is source:
                    continue
                self._show_in_table(view, item_id)
            self.inspector.show_item(item_id, section)
        finally:
            self._syncing = False
        self.itemSelected.emit(item_id)

    @staticmethod
    def _show_in_table(view, item_id):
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

    def _on_tree_current(self, current, _previous):
        if self._syncing:
            return
        kind = self.tree_model.kind_at(current)
        if kind == "tools":
            self.inspector.show_item(None, "tools")
            return
        self.select(self.tree_model.id_at(current), source=self.tree)

    def _on_matrix_current(self, view, current):
        if self._syncing or not current.isValid():
            return
        model = view.model()
        self.select(model.row_ids()[current.row()], source=view)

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
        menu = QMenu(self)
        menu.addActions([self.act_add_component, self.act_add_fastener, self.act_add_subassembly, self.act_add_tool])
        menu.addSeparator()
        menu.addActions([self.act_duplicate, self.act_rename, self.act_delete])
        menu.exec(self.tree.viewport().mapToGlobal(pos))

    def _target_parent(self):
        """The subassembly new items go into: the selected one, or the selected item's parent."""
        ix = self.tree.currentIndex()
        kind = self.tree_model.kind_at(ix)
        key = self.tree_model.id_at(ix)
        if kind == "subassembly":
            return key
        if kind in ("component", "fastener"):
            par = parent_of(self.document.product, key)
            return par.id if par is not None else None
        return None

    def add_item(self, kind):
        """Add a new item (a fresh id) and select it; returns the new id or None."""
        p = self.document.product
        if kind == "tool":
            command = new_item(p, "tool")
        elif kind == "subassembly":
            chosen = [i for i in self.selected_ids() if p.kind_of(i) in ("component", "fastener", "subassembly")]
            if chosen:
                command = group_items(p, chosen) if self._same_parent(chosen) else None
                if command is None:
                    self.editor.refuse("the items to group must all be in the same subassembly")
                    return None
            else:
                sub = Subassembly(unique_id(p, "subassembly1"))
                comp = Component(unique_id(p, "component1"))
                command = Macro(f"Add subassembly {sub.id}",
                                [AddItem(sub, self._target_parent()), AddItem(comp, sub.id)])
        else:
            command = new_item(p, kind, self._target_parent())
        if not self.editor.push(command):
            return None
        new_id = command.commands[0].item.id if isinstance(command, Macro) else command.item.id
        self.select(new_id)
        return new_id

    def _same_parent(self, ids):
        p = self.document.product
        return len({getattr(parent_of(p, i), "id", None) for i in ids}) == 1

    def delete_selected(self):
        ids = self.selected_ids()
        if ids:
            self.editor.push(DeleteItems(ids))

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

    def _about(self):
        QMessageBox.about(self, "About disasm-gui",
                          "disasm-gui: robotic disassembly planning with visual-servoing costs.")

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
        """Lay the window out (offscreen works) and write it as a PNG. ``select``: an item
        to show in the inspector (default: the first component with a pose)."""
        from PySide6.QtWidgets import QApplication

        self.resize(*size)
        self.show()
        QApplication.processEvents()
        self._default_dock_sizes()
        self.tree.expandAll()
        if select is None:
            select = next((c.id for c in self.document.product.components if c.pose is not None), None)
        if select is not None:
            self.select(select)
        self.worker.wait(60)  # the servo costs, so the picture does not depend on timing
        QApplication.processEvents()
        QApplication.processEvents()
        QApplication.processEvents()
        pixmap = self.grab()
        return pixmap.save(str(out), "PNG")

