"""The plan panels in the main window: the plan view (a tab beside the matrices), the servo
playback (a dock), the 3D scene (a tab: view3d.View3D, following the playback, the plan's
steps and the selection), the removal order painted over the product tree, and the Plan menu.

``install_plan_panels(window)`` is the one place these are created and wired to the
window's selection.
"""

from __future__ import annotations

from dataclasses import dataclass

from PySide6.QtCore import QRect, Qt
from PySide6.QtGui import QBrush, QColor, QPen
from PySide6.QtWidgets import QMenu, QStyledItemDelegate

from .graphview import ProductGraph
from .planview import PlanView
from .servopanel import ServoPanel
from .view3d import View3D, follow_playback

class OrderDelegate(QStyledItemDelegate):
    """Paints the active plan's highlight on the tree's first column: a tinted background and,
    at the right, the item's place in the removal order."""

    def __init__(self, id_role, parent=None):
        super().__init__(parent)
        self.id_role = id_role
        self.marks = {}
        self.target = None
        self.offenders = set()  # SPEC §7 offenders of the trajectory in the servo panel

    def set_marks(self, marks: dict, target=None) -> None:
        self.marks = dict(marks or {})
        self.target = target

    def set_offenders(self, ids) -> None:
        self.offenders = set(ids or ())

    def paint(self, painter, option, index):
        item_id = index.data(self.id_role)
        mark = self.marks.get(item_id)
        if mark is not None:
            place, colour = mark
            tint = QColor(colour)
            tint.setAlpha(70)
            painter.fillRect(option.rect, tint)
        super().paint(painter, option, index)
        if item_id in self.offenders:  # a red frame: this item hides the servoed one or is hit
            painter.save()
            painter.setPen(QPen(QColor(210, 60, 0), 2))
            painter.setBrush(Qt.NoBrush)
            painter.drawRect(option.rect.adjusted(1, 1, -1, -1))
            painter.restore()
        if mark is None:
            return
        place, colour = mark
        painter.save()
        r = option.rect
        if place is not None:
            text = str(place)
            w = max(18, painter.fontMetrics().horizontalAdvance(text) + 8)
            badge = QRect(r.right() - w - 2, r.top() + 2, w, r.height() - 4)
            painter.setRenderHint(painter.RenderHint.Antialiasing)
            painter.setBrush(QBrush(colour))
            painter.setPen(QPen(QColor(60, 60, 60)) if item_id != self.target else QPen(QColor(210, 20, 20), 2))
            painter.drawRoundedRect(badge, 5, 5)
            painter.setPen(QColor(255, 255, 255))
            painter.drawText(badge, Qt.AlignCenter, text)
        else:  # a fastener the plan undoes
            painter.setPen(QColor(90, 90, 90))
            painter.drawText(QRect(r.right() - 22, r.top(), 18, r.height()), Qt.AlignCenter, "✓")
        painter.restore()


@dataclass
class PlanPanels:
    view: PlanView
    servo: ServoPanel
    graph: ProductGraph
    delegate: OrderDelegate
    scene3d: View3D = None


def install_plan_panels(window) -> PlanPanels:
    """Put the plan view (a tab next to the matrices) and the servo panel (a dock at the
    bottom) into a MainWindow, and wire them to its selection and its product tree."""
    from .treemodel import ItemIdRole

    servo = ServoPanel()
    graph = ProductGraph()
    view = PlanView(window.editor, servo, graph)
    window.add_panel(view, "Plan", area=None, name="plan")
    window.add_panel(servo, "Servo playback", Qt.BottomDockWidgetArea, name="servo", share=0.36, minimum=330)
    delegate = OrderDelegate(ItemIdRole, window.tree)
    window.tree.setItemDelegateForColumn(0, delegate)

    def on_highlight(marks):
        plan = view.active_plan()
        delegate.set_marks(marks, plan.target if plan is not None else None)
        window.tree.viewport().update()

    view.highlightChanged.connect(on_highlight)

    def on_offenders(ids):  # SPEC §7: what hides the item or is in the arm's way, red in the tree
        delegate.set_offenders(ids)
        window.tree.viewport().update()

    servo.offendersShown.connect(on_offenders)
    view.itemSelected.connect(lambda item_id: window.select(item_id))
    window.itemSelected.connect(servo.follow_selection)

    def on_current(current, _previous):
        view.set_selection(window.tree_model.id_at(current))

    window.tree.selectionModel().currentChanged.connect(on_current)
    scene3d = _install_scene3d(window, view, servo)
    _add_plan_menu(window, view, servo)
    return PlanPanels(view, servo, graph, delegate, scene3d)


def _install_scene3d(window, view, servo) -> View3D:
    """The 3D scene tab: the document's product, the playback's trajectory and sample, the
    active plan (its plan slider; choosing a step shows the product before that step), the
    window's selection both ways."""
    import os

    scene3d = View3D()
    window.add_panel(scene3d, "3D scene", area=None, name="scene3d")
    servo.side_view = scene3d  # the playback's video puts the 3D view beside the camera image
    follow_playback(scene3d, servo)

    def base_dir():
        path = window.document.path
        return os.path.dirname(os.path.abspath(path)) if path else None

    def on_replaced(_doc):
        scene3d.clear_trajectory()
        scene3d.set_plan(None)
        scene3d.set_product(window.editor.product, base_dir())

    def on_change(change):
        if change.kind == "edit":
            scene3d.set_product(window.editor.product, base_dir(), keep_view=True)

    window.editor.documentReplaced.connect(on_replaced)
    window.editor.changed.connect(on_change)
    on_replaced(window.document)
    view.planned.connect(lambda: scene3d.set_plan(view.active_plan()))

    def on_step(planner, row):
        entry = view.panes[planner].model.step_at(row)
        plan = view.plan(planner)
        if entry is None or plan is None or entry[2] is None:
            return
        if scene3d.plan is not plan:
            scene3d.set_plan(plan)
        scene3d.show_plan_step(plan, entry[2])  # the product as the step finds it

    for pane in view.panes.values():
        pane.stepChosen.connect(on_step)
    window.itemSelected.connect(scene3d.set_selected)
    scene3d.itemPicked.connect(lambda item_id: window.select(item_id))
    return scene3d


def _add_plan_menu(window, view, servo) -> None:
    """A Plan menu (before Help) with the plan view's own actions (the same QActions as its
    buttons: one enablement) and the servo playback's play / pause."""
    from PySide6.QtGui import QKeySequence

    def show_plan_tab():
        window.tabs.setCurrentWidget(view)

    menu = QMenu("&Plan", window)
    view.act_plan.triggered.connect(show_plan_tab)  # from the menu or F5: show what runs
    menu.addActions([view.act_plan, view.act_cancel])
    menu.addSeparator()
    menu.addActions([view.act_fail_tool, view.act_fail_item, view.act_undo_replan])
    menu.addSeparator()
    menu.addActions([view.act_export, view.act_export_graph])
    menu.addSeparator()
    act_play = menu.addAction("Play / pause the &trajectory", servo.toggle)
    act_play.setShortcut(QKeySequence("Ctrl+Space"))
    menu.addAction("Show the plan &view", show_plan_tab)
    help_action = next((a for a in window.menuBar().actions() if a.text() == "&Help"), None)
    if help_action is not None:
        window.menuBar().insertMenu(help_action, menu)
    else:
        window.menuBar().addMenu(menu)
    window.plan_menu = menu
