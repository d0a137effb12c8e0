"""What the main window keeps between runs in its QSettings (the recent files, the layout:
geometry and dock state, versioned) and the layout it starts with or resets to (sized from
the screen's available area), with the check that a restored layout is usable."""

from __future__ import annotations

import os

from PySide6.QtCore import QByteArray, QRect, Qt
from PySide6.QtWidgets import QToolBar

MAX_RECENT = 8


def recent_files(settings) -> list:
    if settings is None:
        return []
    value = settings.value("recentFiles", [])
    if isinstance(value, str):
        value = [value]
    return [str(v) for v in (value or [])]


def add_recent(settings, path) -> None:
    if settings is None or not path:
        return
    path = os.path.abspath(path)
    files = [f for f in recent_files(settings) if f != path]
    settings.setValue("recentFiles", [path] + files[: MAX_RECENT - 1])


# The saved dock state carries this number: a state saved by a window with other docks (an
# older or newer layout) is dropped instead of restored into the wrong places. Bump it when
# docks are added, removed or renamed.
LAYOUT_VERSION = 3  # 3: the Problems dock
SPLITTER_HANDLE = 8  # px: splitter handles and dock separators wide enough to grab


def has_layout(settings) -> bool:
    return settings is not None and settings.contains("windowState") and \
        _int(settings.value("layoutVersion", 0)) == LAYOUT_VERSION


def _int(value) -> int:
    try:
        return int(value)
    except (TypeError, ValueError):
        return 0


def save_layout(window, settings) -> None:
    if settings is None:
        return
    settings.setValue("layoutVersion", LAYOUT_VERSION)
    settings.setValue("geometry", window.saveGeometry())
    settings.setValue("windowState", window.saveState(LAYOUT_VERSION))


def restore_layout(window, settings) -> bool:
    """Restore the saved geometry and dock state; False (and nothing restored) when there is
    none, or it was saved by another layout version, or Qt cannot read it."""
    if not has_layout(settings):
        return False
    geometry = settings.value("geometry")
    state = settings.value("windowState")
    if not isinstance(geometry, QByteArray) or not isinstance(state, QByteArray):
        return False
    if not window.restoreGeometry(geometry):
        return False
    return bool(window.restoreState(state, LAYOUT_VERSION))


def first_geometry(available: QRect) -> QRect:
    """The first window on a screen whose available area is ``available``: 90 % of it (at
    least 1100 × 720 where the screen has room, at most 2400 × 1500), centred."""
    w = min(available.width(), min(2400, max(1100, int(available.width() * 0.9))))
    h = min(available.height(), min(1500, max(720, int(available.height() * 0.9))))
    rect = QRect(0, 0, w, h)
    rect.moveCenter(available.center())
    return rect


def dock_size(share: float, minimum: int, extent: int) -> int:
    """A dock's default width (or height): ``share`` of the window's, at least ``minimum``
    pixels, and never more than half of the window."""
    return int(min(max(share * extent, minimum), extent / 2))


def layout_problems(window) -> list:
    """What is wrong with the window's layout as laid out now ([] when fine): a docked panel
    outside the dock areas (over the menu bar or the toolbar) or smaller than its minimum
    size, a floating panel off every screen, the window off every screen."""
    from PySide6.QtGui import QGuiApplication
    from PySide6.QtWidgets import QDockWidget

    problems = []
    screens = [s.availableGeometry() for s in QGuiApplication.screens()]
    if screens and not any(s.intersects(window.frameGeometry()) for s in screens):
        problems.append("the window is off every screen")
    top = 0
    if window.menuBar() is not None and window.menuBar().isVisible():
        top = window.menuBar().geometry().bottom()
    bars = [b.geometry() for b in window.findChildren(QToolBar) if b.isVisible() and b.parent() is window]
    for dock in window.findChildren(QDockWidget):
        if not dock.isVisible():
            continue
        name = dock.windowTitle()
        if dock.isFloating():
            g = dock.frameGeometry()
            if screens and not any(s.intersects(g) for s in screens):
                problems.append(f"{name} floats off every screen")
            continue
        g = dock.geometry()
        if g.top() <= top or any(g.intersects(b) for b in bars):
            problems.append(f"{name} lies over the menu bar or the toolbar")
        if window.dockWidgetArea(dock) not in (Qt.LeftDockWidgetArea, Qt.RightDockWidgetArea,
                                               Qt.TopDockWidgetArea, Qt.BottomDockWidgetArea):
            problems.append(f"{name} is in no dock area")
        hint = dock.minimumSizeHint()
        if g.width() < hint.width() or g.height() < hint.height():
            problems.append(f"{name} is {g.width()}×{g.height()}, smaller than its minimum "
                            f"{hint.width()}×{hint.height()}")
    return problems
