"""What the main window keeps between runs in its QSettings: the recent files and the layout
(geometry and dock state)."""

from __future__ import annotations

import os

from PySide6.QtCore import QByteArray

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


def has_layout(settings) -> bool:
    return settings is not None and settings.contains("windowState")


def save_layout(window, settings) -> None:
    if settings is None:
        return
    settings.setValue("geometry", window.saveGeometry())
    settings.setValue("windowState", window.saveState())


def restore_layout(window, settings) -> None:
    if settings is None:
        return
    geometry = settings.value("geometry")
    state = settings.value("windowState")
    if isinstance(geometry, QByteArray):
        window.restoreGeometry(geometry)
    if isinstance(state, QByteArray):
        window.restoreState(state)
