"""The main window in a real X server with a window manager (see conftest.py): maximize →
quit → restart, the default layout's sizes, shortcuts pressed on the keyboard, add then
delete with the keys, and a screenshot of each panel checked for clipping.

Keys go through the X server (xdotool) to the focused window, as a person's would. Set
DISASM_SHOTS=DIR to keep the screenshots (default: the test's tmp folder).
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest
from PySide6.QtCore import QPoint, QRect, QSettings, Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QAbstractScrollArea, QApplication, QDockWidget, QSizePolicy, QWidget

from disasm_gui.app.mainwindow import MainWindow
from disasm_gui.app.servoplots import PLOT_MIN_HEIGHTS
from disasm_gui.app.windowstate import first_geometry, layout_problems
from disasm_gui.core.product.paths import products_dir

DESKTOP = products_dir() / "desktop_pc.yaml"
MINIMAL = products_dir() / "minimal.yaml"


class Answers:
    """The window's questions, answered without dialogs, and what it asked."""

    def __init__(self):
        self.asked = []

    def warn(self, title, text):
        self.asked.append(("warn", text))

    def problems(self, title, intro, problems):
        self.asked.append(("problems", intro))

    def ask_unsaved(self, name):
        return "discard"

    def ask_recover(self, recovery):
        return "discard"

    def confirm(self, title, text):
        self.asked.append(("confirm", text))
        return True

    def ask_union(self, product, a=None, b=None):
        self.asked.append(("union", a))
        return None

    def open_file(self, start):
        self.asked.append(("open", start))
        return None

    def save_file(self, start):
        self.asked.append(("save as", start))
        return None


@pytest.fixture
def settings_path(tmp_path):
    return str(tmp_path / "settings.ini")


@pytest.fixture
def shots(tmp_path):
    out = Path(os.environ.get("DISASM_SHOTS") or tmp_path / "shots")
    out.mkdir(parents=True, exist_ok=True)
    return out


@pytest.fixture
def open_window(qtbot, settings_path):
    made = []

    def make(path=DESKTOP, answers=None):
        w = MainWindow(settings=QSettings(settings_path, QSettings.IniFormat), prompter=answers or Answers(),
                       servo_costs=False)
        qtbot.addWidget(w)
        assert w.open_path(str(path), ask=False)
        w.show()
        qtbot.waitExposed(w)
        qtbot.wait(400)  # the window manager places and decorates it
        made.append(w)
        return w

    yield make
    for w in made:
        if w.isVisible():
            w.close()


def press(qtbot, window, keys):
    """Press keys through the X server into the window (xdotool), as a person does."""
    window.activateWindow()
    window.raise_()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is window, timeout=3000)
    assert shutil.which("xdotool"), "the real-window suite needs xdotool"
    subprocess.run(["xdotool", "key", "--clearmodifiers", keys], check=True)
    qtbot.wait(300)


def test_no_two_actions_share_a_key_with_this_platforms_bindings(open_window):
    """The offscreen platform has other standard keys than X11 (here Delete is Del and
    Ctrl+D): the walk over every action runs in the real window too."""
    w = open_window()
    owners = {}
    for act in w.findChildren(QAction):
        for key in act.shortcuts():
            if not key.isEmpty():
                owners.setdefault(key.toString(QKeySequence.PortableText), set()).add(act)
    assert {k: sorted(a.text() for a in acts) for k, acts in owners.items() if len(acts) > 1} == {}


def test_maximize_quit_restart_gives_a_sane_layout(open_window, qtbot, settings_path):
    w = open_window()
    normal = w.geometry().size()
    w.showMaximized()
    qtbot.waitUntil(w.isMaximized, timeout=3000)
    qtbot.wait(400)
    w.act_quit.trigger()
    qtbot.waitUntil(lambda: not w.isVisible(), timeout=3000)

    w2 = open_window()
    qtbot.wait(300)
    assert w2.isMaximized()
    assert layout_problems(w2) == []
    bars_bottom = w2.toolbar.geometry().bottom()
    for dock in w2.findChildren(QDockWidget):
        if dock.isVisible():
            assert not dock.isFloating() and dock.geometry().top() > bars_bottom, dock.windowTitle()
    w2.showNormal()
    qtbot.waitUntil(lambda: not w2.isMaximized(), timeout=3000)
    qtbot.wait(400)
    assert layout_problems(w2) == []
    assert abs(w2.width() - normal.width()) <= 40 and abs(w2.height() - normal.height()) <= 40


def test_the_default_layout_gives_each_panel_room(open_window, qtbot):
    w = open_window()
    avail = w.screen().availableGeometry()
    assert avail.contains(w.frameGeometry().adjusted(1, 1, -1, -1)) or w.isMaximized()
    expected = first_geometry(avail).size()
    assert abs(w.width() - expected.width()) <= 40 and abs(w.height() - expected.height()) <= 60
    assert layout_problems(w) == []
    # the tree shows its Name column; the inspector is not clipped; the plots are readable
    assert w.tree.header().sectionViewportPosition(1) + 40 < w.tree.viewport().width()
    body = w.inspector.widget()
    assert body.width() >= body.minimumSizeHint().width()
    servo = w.plan_panels.servo
    for plot, height in zip(servo.plots.plots(), PLOT_MIN_HEIGHTS):
        assert plot.geometry().height() >= height - 1, plot.getAxis("left").labelText


def test_shortcuts_fire_from_the_keyboard(open_window, qtbot):
    answers = Answers()
    w = open_window(MINIMAL, answers)
    w.select(w.document.product.components[0].id)
    press(qtbot, w, "ctrl+shift+s")  # File › Save As (no longer also Add subassembly)
    assert ("save as", w.document.path) in answers.asked
    n = len(w.document.product.subassemblies)
    press(qtbot, w, "ctrl+g")  # Edit › Add subassembly: groups the selected component
    assert len(w.document.product.subassemblies) == n + 1
    press(qtbot, w, "ctrl+shift+u")  # Edit › Add union…
    assert ("union", w.document.product.components[0].id) in answers.asked or \
        any(a[0] == "union" for a in answers.asked)


def test_add_then_delete_with_the_keys_deletes_only_the_new_item(open_window, qtbot):
    answers = Answers()
    w = open_window(MINIMAL, answers)
    ix = w.tree_model.index_for_id("cover")
    w.tree.scrollTo(ix)
    from PySide6.QtTest import QTest

    QTest.mouseClick(w.tree.viewport(), Qt.LeftButton, Qt.NoModifier, w.tree.visualRect(ix).center())
    qtbot.wait(100)
    assert w.selected_ids() == ["cover"]
    press(qtbot, w, "ctrl+shift+t")  # Add tool
    new = w.document.product.tools[-1].id
    assert w.selected_ids() == [new]
    w.tree.setFocus()
    press(qtbot, w, "Delete")
    p = w.document.product
    assert p.kind_of(new) is None and p.kind_of("cover") == "component"
    assert not any(a[0] == "confirm" for a in answers.asked)  # a lone tool without costs: no question


def shown_rect(widget):
    """The part of ``widget`` its ancestors (up to its window) leave on screen, in its window's
    coordinates: what a person sees of it, children included."""
    top = widget.window()
    rect = QRect(widget.mapTo(top, QPoint(0, 0)), widget.size())
    parent = widget.parentWidget()
    while parent is not None and parent is not top:
        rect = rect.intersected(QRect(parent.mapTo(top, QPoint(0, 0)), parent.size()))
        parent = parent.parentWidget()
    return rect.intersected(top.rect())


def _clipped(widget):
    """Why ``widget`` is shown smaller than its minimum size hint, or ""."""
    if not widget.isVisible() or isinstance(widget.parentWidget(), QAbstractScrollArea):
        return ""
    hint = widget.minimumSizeHint()
    seen = shown_rect(widget)
    policy = widget.sizePolicy()
    short_w = policy.horizontalPolicy() != QSizePolicy.Ignored and seen.width() < hint.width() - 1
    short_h = policy.verticalPolicy() != QSizePolicy.Ignored and seen.height() < hint.height() - 1
    if short_w or short_h:
        return f"{type(widget).__name__} {widget.objectName()!r}: shown {seen.width()}×{seen.height()}, " \
               f"needs {hint.width()}×{hint.height()}"
    return ""


def test_a_screenshot_of_each_panel_shows_nothing_clipped(open_window, qtbot, shots):
    w = open_window()
    w.select("side_cover")
    qtbot.wait(300)
    w.grab().save(str(shots / "window.png"))
    clipped = []
    for dock in w.findChildren(QDockWidget):
        if not dock.isVisible():
            continue
        name = dock.objectName()
        assert dock.grab().save(str(shots / f"{name}.png"))
        panel = dock.widget()
        for widget in [panel] + [c for c in panel.findChildren(QWidget) if c.parentWidget() is panel]:
            why = _clipped(widget)
            if why:
                clipped.append(f"{name}: {why}")
    for i in range(w.tabs.count()):
        w.tabs.setCurrentIndex(i)
        qtbot.wait(150)
        page = w.tabs.currentWidget()
        assert page.grab().save(str(shots / f"tab-{i}-{w.tabs.tabText(i).replace(' ', '_').replace('^', '')}.png"))
        why = _clipped(page)
        if why:
            clipped.append(f"tab {w.tabs.tabText(i)}: {why}")
    assert clipped == []
