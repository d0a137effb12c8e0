"""Pictures of the main window laid out (offscreen works): ``window_screenshot`` (the editor,
``disasm-gui --screenshot``) and ``plan_screenshot`` (the plan view and the servo playback,
the README's picture)."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication


def window_screenshot(window, out, size=(1440, 900), select=None) -> bool:
    """Lay the window out and write it as a PNG. ``select``: an item to show in the
    inspector (default: the first component with a pose)."""
    window.resize(*size)
    window.show()
    QApplication.processEvents()
    window._default_dock_sizes()
    window.tree.expandAll()
    if select is None:
        select = next((c.id for c in window.document.product.components if c.pose is not None), None)
    if select is not None:
        window.select(select)
    window.worker.wait(60)  # the servo costs, so the picture does not depend on timing
    for _ in range(3):
        QApplication.processEvents()
    return window.grab().save(str(out), "PNG")


def plan_screenshot(window, out, target: str = "ram1", step: int | None = None, sample: float = 0.4,
                    size=(1920, 1200)) -> bool:
    """Lay a MainWindow out with the plan view and the servo playback and write it as a PNG
    (the README's picture): plan ``target``, select ``step`` (default: the first step that
    moves the target), show the trajectory at ``sample`` (a fraction of its samples)."""
    panels = window.plan_panels
    view, servo = panels.view, panels.servo
    window.resize(*size)
    window.show()
    window.inspector_dock.hide()
    window.tabs.setCurrentWidget(view)
    window.tree.expandAll()
    window.resizeDocks([servo.parentWidget()], [int(size[1] * 0.43)], Qt.Vertical)
    QApplication.processEvents()
    view.splitter.setSizes([int(view.width() * 0.7), int(view.width() * 0.3)])
    view.run(target)
    if not view.controller.worker.wait(120):
        return False
    plan = view.plan("optimal")
    if plan is None:
        return False
    if step is None:
        step = next((i for i, s in enumerate(plan.steps) if s.item == target and s.tool), 0)
    view.select_step("optimal", step)
    view.controller.worker.wait(60)
    QApplication.processEvents()
    if servo.traj is not None:
        servo.seek(int(sample * servo.last()))
    if hasattr(window, "worker"):
        window.worker.wait(60)
    for _ in range(3):
        QApplication.processEvents()
    return window.grab().save(str(out), "PNG")
