"""The window's frame: panels added by other parts of the app, shortcuts, the title, the
PySide6 emit work-around."""

import sys

from PySide6.QtCore import QObject, Qt, Signal
from PySide6.QtGui import QKeySequence
from PySide6.QtWidgets import QDockWidget, QLabel



def test_add_panel_as_dock_or_tab(window, settings):
    dock = window.add_panel(QLabel("plan"), "Plan", Qt.BottomDockWidgetArea)
    assert isinstance(dock, QDockWidget) and dock.objectName() == "dock-plan"
    assert window.dockWidgetArea(dock) == Qt.BottomDockWidgetArea
    assert dock.toggleViewAction() in window.view_menu.actions()
    n = window.tabs.count()
    index = window.add_panel(QLabel("servo"), "Servo", None)
    assert index == n and window.tabs.tabText(n) == "Servo"
    # the layout of added docks is saved with the window
    window.close()
    assert settings.value("windowState") is not None


def test_item_selected_signal(window, qtbot):
    seen = []
    window.itemSelected.connect(seen.append)
    window.select("gpu")
    window.tree.setCurrentIndex(window.tree_model.index_for_id("psu"))
    assert seen == ["gpu", "psu"]


def test_standard_shortcuts(window):
    acts = {
        window.act_new: QKeySequence.New, window.act_open: QKeySequence.Open, window.act_save: QKeySequence.Save,
        window.act_save_as: QKeySequence.SaveAs, window.act_undo: QKeySequence.Undo,
        window.act_redo: QKeySequence.Redo, window.act_quit: QKeySequence.Quit,
    }
    for act, key in acts.items():
        assert act.shortcut() == QKeySequence(key), act.text()


def test_title_shows_the_modified_mark(window):
    assert window.windowTitle() == "desktop_pc.yaml[*] — Desktop PC — disasm-gui"
    assert not window.isWindowModified()
    m = window.matrix_models["U_contact"]
    m.toggle(m.index(0, 5))
    assert window.isWindowModified()
    window.act_undo.trigger()
    assert not window.isWindowModified()


class _Probe(QObject):
    ping = Signal(str)


def test_emit_keeps_the_reference_count_of_true():
    """5000 emits and 200 disconnects leave sys.getrefcount(True) where it was: the installed
    PySide6 is not 6.12.0, whose emit() loses a reference to True each time and aborts the
    interpreter after a few thousand (the reason pyproject.toml pins PySide6 below 6.12)."""
    p = _Probe()
    got = []
    p.ping.connect(got.append)
    before = sys.getrefcount(True)
    for _ in range(5000):
        p.ping.emit("x")
    for _ in range(200):
        def slot(_v):
            pass
        p.ping.connect(slot)
        p.ping.disconnect(slot)
    assert len(got) == 5000
    assert abs(sys.getrefcount(True) - before) < 50


def test_display_problem_explains_instead_of_aborting():
    from disasm_gui.app.main import display_problem

    found = lambda name: "/usr/lib/libxcb-cursor.so.0"  # noqa: E731
    missing = lambda name: None  # noqa: E731
    assert "DISPLAY and WAYLAND_DISPLAY are unset" in display_problem({}, "linux", found)
    assert "libxcb-cursor0" in display_problem({"DISPLAY": ":0"}, "linux", missing)
    assert display_problem({"DISPLAY": ":0"}, "linux", found) is None
    assert display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux", missing) is None
    assert display_problem({"QT_QPA_PLATFORM": "offscreen"}, "linux", missing) is None
    assert display_problem({}, "darwin", missing) is None
