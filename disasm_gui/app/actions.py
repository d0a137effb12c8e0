"""The main window's commands: one QAction each (``window.act_*``), shared by the menus, the
toolbar and the tree's context menu, so a command's shortcut and enablement are the same
wherever it is offered.

``install_actions(window)`` makes the actions, ``install_menus(window)`` the menu bar and
the toolbar; the window's slots do the work. Panels add their own menus (the plan view's
Plan menu: planpanels.py) before Help.
"""

from __future__ import annotations

import PySide6
from PySide6.QtCore import Qt, qVersion
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QDialog, QDialogButtonBox, QMenu, QMessageBox, QStyle, QTreeWidget, QTreeWidgetItem, QVBoxLayout,
)

from .. import __version__
from .icons import icon


def make_action(parent, text, slot, shortcut=None, tip=None, icon_kind=None, context=None) -> QAction:
    """A QAction calling ``slot()`` (no arguments) when triggered."""
    act = QAction(text, parent)
    if isinstance(shortcut, QKeySequence.StandardKey):
        act.setShortcuts(shortcut)  # every binding the platform has for it
    elif shortcut is not None:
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


def install_actions(w) -> None:
    """The window's actions, as ``w.act_*``."""
    st = w.style()
    w.act_new = make_action(w, "&New", w.new_document, QKeySequence.New, "Start an empty product")
    w.act_new.setIcon(st.standardIcon(QStyle.SP_FileIcon))
    w.act_open = make_action(w, "&Open…", w.open_dialog, QKeySequence.Open, "Open a product file")
    w.act_open.setIcon(st.standardIcon(QStyle.SP_DialogOpenButton))
    w.act_save = make_action(w, "&Save", w.save, QKeySequence.Save, "Save the product")
    w.act_save.setIcon(st.standardIcon(QStyle.SP_DialogSaveButton))
    w.act_save_as = make_action(w, "Save &As…", w.save_as, QKeySequence.SaveAs, "Save under another name")
    w.act_quit = make_action(w, "&Quit", w.close, QKeySequence.Quit, "Close the window")
    w.act_undo = w.editor.undo_stack.createUndoAction(w, "&Undo")
    w.act_undo.setShortcut(QKeySequence.Undo)
    w.act_undo.setIcon(st.standardIcon(QStyle.SP_ArrowBack))
    w.act_redo = w.editor.undo_stack.createRedoAction(w, "&Redo")
    w.act_redo.setShortcut(QKeySequence.Redo)
    w.act_redo.setIcon(st.standardIcon(QStyle.SP_ArrowForward))
    tree_ctx = Qt.WidgetWithChildrenShortcut
    w.act_add_component = make_action(w, "Add &component", lambda: w.add_item("component"), "Ctrl+Shift+C",
                                      "Add a component to the selected subassembly", "component")
    w.act_add_fastener = make_action(w, "Add &fastener", lambda: w.add_item("fastener"), "Ctrl+Shift+F",
                                     "Add a fastener to the selected subassembly", "fastener")
    # Ctrl+G ("group"): Ctrl+Shift+S is the platform's Save As
    w.act_add_subassembly = make_action(w, "Add &subassembly", lambda: w.add_item("subassembly"), "Ctrl+G",
                                        "Group the selected items into a new subassembly (or start one "
                                        "with a new component)", "subassembly")
    w.act_add_tool = make_action(w, "Add &tool", lambda: w.add_item("tool"), "Ctrl+Shift+T", "Add a tool", "tool")
    w.act_add_union = make_action(w, "Add &union…", w.add_union_dialog, "Ctrl+Shift+U",
                                  "Add a contact or a closure between two components (or double-click a cell "
                                  "of a U matrix)", "union")
    # Ctrl+Shift+D: Ctrl+D is one of the platform's Delete keys on X11 (QKeySequence.Delete)
    w.act_duplicate = make_action(w, "D&uplicate", w.duplicate_selected, "Ctrl+Shift+D",
                                  "Duplicate the selected item", context=tree_ctx)
    w.act_rename = make_action(w, "&Rename", w.rename_selected, "F2", "Edit the selected item's id", context=tree_ctx)
    w.act_delete = make_action(w, "&Delete", w.delete_selected, QKeySequence.Delete,
                               "Delete the selected items", context=tree_ctx)
    w.act_delete.setIcon(st.standardIcon(QStyle.SP_TrashIcon))
    w.act_reset_layout = make_action(w, "&Reset layout", w.reset_layout,
                                     tip="Put every panel back where it starts, at its starting size")
    w.act_shortcuts = make_action(w, "&Keyboard shortcuts", lambda: ShortcutsDialog(w).exec(), QKeySequence.HelpContents,
                                  "Every command with its keys")
    w.act_about = make_action(w, "&About", lambda: about(w))
    from .geometryactions import install_geometry_actions

    install_geometry_actions(w)
    for act in (w.act_duplicate, w.act_rename, w.act_delete):
        w.tree.addAction(act)


def add_actions(w):
    """The add-an-item actions, in menu order."""
    return [w.act_add_component, w.act_add_fastener, w.act_add_subassembly, w.act_add_tool]


def item_actions(w):
    return [w.act_duplicate, w.act_rename, w.act_delete]


def install_menus(w) -> None:
    """File, Edit, View, Help and the main toolbar (``w.view_menu`` gets each dock's toggle)."""
    mb = w.menuBar()
    file_menu = mb.addMenu("&File")
    file_menu.addActions([w.act_new, w.act_open])
    w.recent_menu = file_menu.addMenu("Open &Recent")
    w.recent_menu.aboutToShow.connect(w._fill_recent_menu)
    file_menu.addSeparator()
    file_menu.addActions([w.act_import, w.act_import_folder])
    file_menu.addSeparator()
    file_menu.addActions([w.act_save, w.act_save_as])
    file_menu.addSeparator()
    file_menu.addAction(w.act_quit)
    edit = mb.addMenu("&Edit")
    edit.addActions([w.act_undo, w.act_redo])
    edit.addSeparator()
    edit.addActions(add_actions(w))
    edit.addAction(w.act_add_union)
    edit.addSeparator()
    edit.addActions(item_actions(w))
    edit.addSeparator()
    edit.addAction(w.act_infer)
    w.view_menu = mb.addMenu("&View")
    w.view_menu.addAction(w.tree_dock.toggleViewAction())
    w.view_menu.addAction(w.inspector_dock.toggleViewAction())
    w.view_menu.addSeparator()
    w.view_menu.addAction(w.act_reset_layout)
    w.view_menu.addSeparator()  # the toggles of the panels added later go below
    help_menu = mb.addMenu("&Help")
    help_menu.addActions([w.act_shortcuts, w.act_about])

    tb = w.addToolBar("Main")
    tb.setObjectName("toolbar-main")
    tb.addActions([w.act_new, w.act_open, w.act_save])
    tb.addSeparator()
    tb.addActions([w.act_undo, w.act_redo])
    tb.addSeparator()
    tb.addActions(add_actions(w) + [w.act_delete])
    w.toolbar = tb


def tree_menu(w) -> QMenu:
    """The product tree's context menu."""
    menu = QMenu(w)
    menu.addActions(add_actions(w))
    menu.addSeparator()
    menu.addActions(item_actions(w))
    return menu


def about_text() -> str:
    return (f"<b>disasm-gui {__version__}</b><br>Robotic disassembly planning with visual-servoing costs."
            f"<br>Qt {qVersion()}, PySide6 {PySide6.__version__}")


def about(w) -> None:
    QMessageBox.about(w, "About disasm-gui", about_text())


def shortcut_rows(w) -> list:
    """(menu, command, keys) of every action in the menu bar that has a shortcut, menu order."""
    rows = []

    def walk(menu, path):
        for act in menu.actions():
            if act.menu() is not None:
                walk(act.menu(), path + [act.menu().title().replace("&", "")])
            elif not act.isSeparator() and act.shortcuts():
                keys = ", ".join(k.toString(QKeySequence.NativeText) for k in act.shortcuts())
                rows.append((" › ".join(path), act.text().replace("&", ""), keys))

    for top in w.menuBar().actions():
        if top.menu() is not None:
            walk(top.menu(), [top.menu().title().replace("&", "")])
    return rows


class ShortcutsDialog(QDialog):
    """Help › Keyboard shortcuts: every menu command with its keys."""

    def __init__(self, w):
        super().__init__(w)
        self.setWindowTitle("Keyboard shortcuts")
        lay = QVBoxLayout(self)
        self.table = QTreeWidget()
        self.table.setHeaderLabels(["Menu", "Command", "Keys"])
        self.table.setRootIsDecorated(False)
        for row in shortcut_rows(w):
            QTreeWidgetItem(self.table, list(row))
        for c in range(3):
            self.table.resizeColumnToContents(c)
        lay.addWidget(self.table)
        buttons = QDialogButtonBox(QDialogButtonBox.Close)
        buttons.rejected.connect(self.reject)
        lay.addWidget(buttons)
        self.resize(640, 520)
