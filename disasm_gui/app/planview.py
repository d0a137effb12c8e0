"""The plan view: pick a target, plan in the background, compare the paper's plan with the optimum.

- A target (a component or subassembly, from the list or the tree selection) and the
  planners to run. Planning runs in the background (plancontroller.py: first the servo
  costs of every pair the target can need, then ``plan_optimal`` and ``plan_paper``). A
  progress bar and Cancel; the window never waits. Cancelling the optimal search keeps its
  best plan so far.
- Two step tables side by side (plansteps.py), each with its totals and their breakdown,
  and the difference.
- The removal order of the active plan (the table last clicked) is highlighted in the
  product tree (planpanels.OrderDelegate) and in the product graph. Selecting a step
  selects its item everywhere and loads its trajectory in the servo panel.
- Replanning: a step marked failed ("the tool broke": exclude the tool; "the part is seized":
  exclude the item) is replanned from the state before it (SPEC §2); the table shows the
  steps kept, the failed step and the old rest struck through, then the new rest.
- Live: edits replan after a short pause (the controller decides).
- Export plan… writes the SPEC §5 JSON, checked against the schema first.

This module holds the widgets only: what runs and what the results are is the
controller's (plancontroller.PlanController); the data functions are in planjobs.py.
"""

from __future__ import annotations

from typing import Optional

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QAction, QColor, QKeySequence
from PySide6.QtWidgets import (
    QFileDialog, QHBoxLayout, QLabel, QMenu, QSizePolicy, QSplitter, QToolButton, QVBoxLayout, QWidget,
)

from ..core.planning.plan import UNFASTEN, Plan
from .exporting import ExportError, export_plan
from .graphview import ProductGraph, order_colour
from .planbar import PlanRequestBar
from .plancontroller import PlanController
from .planjobs import PLANNERS, TITLES, plan_difference, replan_summary
from .plansteps import PlanPane
from .servopanel import ServoPanel
from .windowstate import SPLITTER_HANDLE


class PlanView(QWidget):
    itemSelected = Signal(str)  # select this item everywhere (a step or a graph node was chosen)
    highlightChanged = Signal(object)  # {item id: (order number or None, QColor)} for the tree
    planned = Signal()  # a planning job delivered its plans (or errors)

    def __init__(self, editor, servo_panel: Optional[ServoPanel] = None, graph: Optional[ProductGraph] = None,
                 parent=None):
        super().__init__(parent)
        self.editor = editor
        self.servo_panel = servo_panel
        self.graph = graph if graph is not None else ProductGraph()
        self.controller = PlanController(editor, self)
        self.active = "optimal"
        self.selection = None  # the tree's current item
        self.ask_path = None  # tests set it: (title, suggested name, filter) -> path or None
        self._chosen = None  # (planner, row) of the step shown in the servo panel
        self._make_ui()
        c = self.controller
        c.status.connect(self.status.setText)
        c.progress.connect(self._on_progress)
        c.partial.connect(lambda plan: self.panes["optimal"].set_plan(plan, None, "searching… best plan so far"))
        c.resultsChanged.connect(self._on_results)
        c.cleared.connect(self._clear_plans)
        c.planned.connect(self.planned.emit)
        c.busyChanged.connect(self._update_buttons)
        c.staleChanged.connect(self._show_stale)
        c.replanDue.connect(lambda: self.run(reason="edit"))
        c.trajectoryReady.connect(self._on_trajectory)
        c.trajectoryFailed.connect(lambda msg: self.servo_panel is not None and self.servo_panel.clear(msg))
        editor.changed.connect(self._on_change)
        editor.documentReplaced.connect(self._on_replaced)
        self.graph.itemClicked.connect(self._on_graph_clicked)
        if servo_panel is not None:
            servo_panel.requestTrajectory.connect(self.show_trajectory)
        self._on_replaced(editor.document)

    # --- construction ---------------------------------------------------------------------------
    def _make_ui(self):
        self.bar = PlanRequestBar()
        self.bar.from_selection.clicked.connect(self.use_selection)
        self.bar.planner_combo.currentIndexChanged.connect(self._on_planners_changed)
        self._make_actions()
        self.bar.plan_button.setDefaultAction(self.act_plan)
        self.bar.cancel_button.setDefaultAction(self.act_cancel)
        self.status = QLabel()
        self.status.setWordWrap(True)  # a long message wraps instead of running off the panel
        self.status.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Preferred)
        self.status.setStyleSheet("color: #444")

        self.panes = {name: PlanPane(name) for name in PLANNERS}
        for pane in self.panes.values():
            pane.stepChosen.connect(self._on_step_chosen)
        tables = QSplitter(Qt.Horizontal)
        tables.setHandleWidth(SPLITTER_HANDLE)
        tables.setChildrenCollapsible(False)
        for name in PLANNERS:
            tables.addWidget(self.panes[name])
        self.difference = QLabel()
        self.difference.setWordWrap(True)

        actions = QHBoxLayout()
        self.fail_button = QToolButton()
        self.fail_button.setText("Mark step failed")
        self.fail_button.setToolTip("the selected step failed: replan the rest from the state before it")
        self.fail_button.setPopupMode(QToolButton.InstantPopup)
        fail_menu = QMenu(self.fail_button)
        fail_menu.addActions([self.act_fail_tool, self.act_fail_item])
        self.fail_button.setMenu(fail_menu)
        self.undo_replan_button = self._button(self.act_undo_replan)
        self.export_button = self._button(self.act_export)
        self.export_graph_button = self._button(self.act_export_graph)
        self.replan_label = QLabel()
        self.replan_label.setWordWrap(True)
        self.replan_label.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Preferred)
        for w in (self.fail_button, self.undo_replan_button, self.export_button, self.export_graph_button):
            actions.addWidget(w)
        actions.addWidget(self.replan_label, 1)

        upper = QWidget()
        ul = QVBoxLayout(upper)
        ul.setContentsMargins(0, 0, 0, 0)
        ul.addWidget(tables, 1)
        ul.addWidget(self.difference)
        ul.addLayout(actions)
        split = QSplitter(Qt.Horizontal)  # the plans, and the product graph on their right
        split.setHandleWidth(SPLITTER_HANDLE)
        split.addWidget(upper)
        split.addWidget(self.graph)
        split.setStretchFactor(0, 5)
        split.setStretchFactor(1, 2)
        self.splitter = split
        lay = QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        lay.addWidget(self.bar)
        lay.addWidget(self.status)
        lay.addWidget(split, 1)
        self._update_buttons()

    def _make_actions(self):
        """One QAction per command, shared by this panel's buttons and the window's Plan menu
        (planpanels.py), so both are enabled alike."""
        def action(text, slot, shortcut=None, tip=None):
            act = QAction(text, self)
            act.triggered.connect(lambda _c=False: slot())
            if shortcut is not None:
                act.setShortcut(QKeySequence(shortcut))
            if tip:
                act.setToolTip(tip)
                act.setStatusTip(tip)
            return act

        self.act_plan = action("&Plan the target", lambda: self.run(reason="user"), "F5",
                               "plan for the target in the background")
        self.act_plan.setIconText("Plan")
        self.act_plan.setObjectName("plan-run")
        self.act_cancel = action("&Cancel planning", self.cancel, "Shift+F5", "stop the planning that runs")
        self.act_cancel.setIconText("Cancel")
        self.act_fail_tool = action("The tool broke: exclude it and replan", lambda: self.mark_failed(kind="tool"))
        self.act_fail_item = action("The part is seized: exclude it and replan", lambda: self.mark_failed(kind="item"))
        self.act_undo_replan = action("&Undo replan", self.undo_replan, tip="back to the plan before the last failure")
        self.act_export = action("&Export plan…", self.export_dialog, "Ctrl+E", "write the plan as JSON (SPEC §5)")
        self.act_export_graph = action("Export product &graph as PNG…", self.export_graph_dialog)
        self.act_export_graph.setIconText("Graph as PNG…")

    @staticmethod
    def _button(action):
        b = QToolButton()
        b.setDefaultAction(action)
        b.setToolButtonStyle(Qt.ToolButtonTextOnly)
        return b

    # --- document -----------------------------------------------------------------------------
    @property
    def product(self):
        return self.editor.product

    def _on_replaced(self, doc):
        self.controller.reset(doc)
        self._chosen = None
        self.bar.fill_targets(self.product)
        self.graph.set_product(self.product)
        if self.servo_panel is not None:
            self.servo_panel.set_product(self.product)
            self.servo_panel.clear("No trajectory: select a plan step, or pick an item and a tool.")
        self._clear_plans("Pick a target and press Plan.")

    def _on_change(self, change):
        if change.kind != "edit":
            return
        if change.structural:
            self.bar.fill_targets(self.product)
        # every edit: a union or a fastener link added in a cell is an edge of the graph
        # (the layout is recomputed only when the structure changed, graphview.layout_key)
        self.graph.set_product(self.product)
        self.graph.set_plan(self.active_plan())
        if self.servo_panel is not None:
            self.servo_panel.set_product(self.product)
        self.controller.edited(self.bar.live())

    def _clear_plans(self, message):
        for pane in self.panes.values():
            pane.set_plan(None)
        self.graph.set_plan(None)
        self.difference.setText("")
        self.replan_label.setText("")
        self.status.setText(message)
        self.highlightChanged.emit({})
        self._update_buttons()

    def set_selection(self, item_id) -> None:
        """The item selected in the window (tree, tables, graph)."""
        self.selection = item_id
        self.graph.select(item_id)
        ok = item_id is not None and self.product.kind_of(item_id) in ("component", "subassembly")
        self.bar.from_selection.setEnabled(ok)
        if ok and self.controller.results is None and not self.busy():
            self.bar.set_target(item_id)  # nothing planned yet: the target is what is selected

    def use_selection(self) -> bool:
        if self.selection is None or self.product.kind_of(self.selection) not in ("component", "subassembly"):
            self.status.setText("Select a component or subassembly in the tree first.")
            return False
        self.set_target(self.selection)
        return True

    def set_target(self, item_id: str) -> None:
        self.bar.set_target(item_id)

    def set_planners(self, planners) -> None:
        self.bar.set_planners(planners)

    def planners(self) -> tuple:
        return self.bar.planners()

    def _on_planners_changed(self, _i):
        shown = self.planners()
        for name, pane in self.panes.items():
            pane.setVisible(name in shown)
        if self.active not in shown:
            self.set_active(shown[0])

    # --- planning (the controller runs it) --------------------------------------------------------
    def run(self, target: Optional[str] = None, reason: str = "user"):
        """Plan for the target in the background (replacing a running job); returns the Task."""
        if target is not None:
            self.set_target(target)
        request = self.bar.request()
        if request is None:
            self.status.setText("The product has no component to plan for.")
            return None
        self.bar.set_progress(0.0)
        return self.controller.run(request, reason)

    def cancel(self) -> None:
        self.controller.cancel()

    def busy(self) -> bool:
        return self.controller.busy()

    def _on_progress(self, fraction, message):
        self.bar.set_progress(fraction)
        self.status.setText(message)

    def _update_buttons(self):
        busy = self.busy()
        self.bar.set_busy(busy)
        self.act_cancel.setEnabled(busy)
        self.act_plan.setEnabled(self.bar.target() is not None)
        plan = self.active_plan()
        row = self._current_row()
        can_fail = plan is not None and row is not None and row[0] in ("normal", "new") and not busy
        self.fail_button.setEnabled(can_fail)
        self.act_fail_tool.setEnabled(can_fail and row[1].tool is not None)
        self.act_fail_item.setEnabled(can_fail)
        self.act_undo_replan.setEnabled(self.controller.can_undo_replan(self.active))
        self.act_export.setEnabled(plan is not None)
        self.act_export_graph.setEnabled(self.product is not None)

    # --- showing plans ------------------------------------------------------------------------
    def plan(self, planner: str) -> Optional[Plan]:
        return self.controller.plan(planner)

    def active_plan(self) -> Optional[Plan]:
        return self.plan(self.active)

    def set_active(self, planner: str) -> None:
        if planner == self.active:
            return
        self.active = planner
        self._highlight()

    def _on_results(self, keep_choice: bool):
        if not keep_choice:
            self._chosen = None
        self._show_results()

    def _show_results(self):
        res = self.controller.results
        replans = self.controller.replans
        for name, pane in self.panes.items():
            rs = replans.get(name)
            plan = res.plans.get(name)
            msg = res.errors.get(name, "")
            if name not in self.planners():
                msg = msg or "not run"
            pane.set_plan(plan, rs[-1] if rs and plan is not None else None, msg if plan is None else "")
            pane.set_stale(self.controller.replan_failures.get(name) or self.controller.stale)
        self.difference.setText(plan_difference(res.plans.get("optimal"), res.plans.get("paper")))
        self._replan_text()
        self._highlight()
        self._update_buttons()
        if self._chosen is not None:  # keep the chosen step (and refresh its trajectory)
            planner, row = self._chosen
            pane = self.panes[planner]
            if row < pane.model.rowCount():
                sel = pane.table.selectionModel()
                sel.blockSignals(True)
                pane.table.selectRow(row)
                sel.blockSignals(False)
                self._on_step_chosen(planner, row)

    def _show_stale(self):
        c = self.controller
        for name, pane in self.panes.items():
            pane.set_stale(c.replan_failures.get(name) or c.stale)
        self._highlight()

    def _replan_text(self):
        res = self.controller.results
        error = res.errors.get(self.active, "") if res is not None else ""
        self.replan_label.setText(replan_summary(self.controller.replans.get(self.active) or [],
                                                 self.active_plan(), error))

    def highlight(self) -> dict:
        """{item id: (place in the removal order or None, QColor)} of the active plan."""
        plan = self.active_plan()
        if plan is None:
            return {}
        order = plan.removal_order
        out = {}
        for s in plan.steps:
            if s.action == UNFASTEN:
                out[s.item] = (None, QColor(200, 200, 200))
        for i, x in enumerate(order):
            out[x] = (i + 1, QColor(*order_colour(i, len(order))))
        return out

    def _highlight(self):
        plan = self.active_plan()
        self.graph.set_plan(plan)
        for name, pane in self.panes.items():
            pane.title.setText(f"<b>{TITLES[name]}</b>" + (" — highlighted" if name == self.active and plan else "")
                               + (" — <span style='color:#a60'>stale</span>" if pane.stale else ""))
        self.highlightChanged.emit(self.highlight())
        self._replan_text()

    # --- steps ---------------------------------------------------------------------------------
    def _current_row(self):
        pane = self.panes[self.active]
        ix = pane.table.currentIndex()
        return pane.model.step_at(ix.row()) if ix.isValid() else None

    def select_step(self, planner: str, index: int) -> None:
        """Select step ``index`` (0-based, in the current plan) of a planner's table."""
        self.panes[planner].select_plan_index(index)

    def _on_step_chosen(self, planner, row):
        self.set_active(planner)
        other = self.panes["paper" if planner == "optimal" else "optimal"]
        sel = other.table.selectionModel()
        sel.blockSignals(True)
        sel.clear()
        sel.blockSignals(False)
        entry = self.panes[planner].model.step_at(row)
        self._update_buttons()
        if entry is None:
            return
        self._chosen = (planner, row)
        _status, step, _i = entry
        self.itemSelected.emit(step.item)
        self.graph.select(step.item)
        tool = step.tool
        if tool is None:  # extract: the tool the removal's separations left mounted
            plan_steps = [s for _st, s, _j in self.panes[planner].model.rows[:row]]
            tool = next((s.tool for s in reversed(plan_steps) if s.tool is not None), None)
        if tool is None:
            if self.servo_panel is not None:
                self.servo_panel.clear(f"{step.action} {step.item}: no tool, so no trajectory to play")
            return
        self.show_trajectory(step.item, tool)

    def show_trajectory(self, item: str, tool: str):
        """Load the trajectory of moving ``item`` with ``tool`` into the servo panel (background)."""
        panel = self.servo_panel
        if panel is None:
            return None
        it = self.product.item(item) if self.product.kind_of(item) else None
        if it is None or it.pose is None:
            panel.clear(f"{item} has no pose: it has no trajectory (servo cost 0)")
            return None
        panel.show_message(f"computing the trajectory of {item} with {tool}…")
        return self.controller.load_trajectory(item, tool)

    def _on_trajectory(self, traj, cost, product, offences=()):
        if self.servo_panel is not None:
            self.servo_panel.show_trajectory(traj, cost, product, offences)

    def _on_graph_clicked(self, item_id):
        self.itemSelected.emit(item_id)
        plan = self.active_plan()
        if plan is not None:
            for i, s in enumerate(plan.steps):
                if s.item == item_id:
                    self.select_step(self.active, i)
                    return

    # --- replanning -------------------------------------------------------------------------------
    def mark_failed(self, kind: str = "tool", planner: Optional[str] = None, index: Optional[int] = None):
        """Mark a step of the current plan failed and replan the rest (background); returns the Task.

        Default: the selected step of the active plan."""
        planner = planner or self.active
        if self.plan(planner) is None:
            return None
        if index is None:
            pane = self.panes[planner]
            ix = pane.table.currentIndex()
            entry = pane.model.step_at(ix.row()) if ix.isValid() else None
            if entry is None or entry[2] is None or entry[0] not in ("normal", "new"):
                self.status.setText("Select a step still to do first.")
                return None
            index = entry[2]
        task = self.controller.mark_failed(planner, index, kind, self.bar.time_limit.value())
        if task is not None:
            self.set_active(planner)
            self._update_buttons()
        return task

    def undo_replan(self) -> None:
        self.controller.undo_replan(self.active)

    # --- export -------------------------------------------------------------------------------------
    def _ask(self, title, name, filt):
        if self.ask_path is not None:
            return self.ask_path(title, name, filt)
        path, _ = QFileDialog.getSaveFileName(self, title, name, filt)
        return path or None

    def export(self, path, planner: Optional[str] = None) -> dict:
        """Write a plan (default: the active one) as SPEC §5 JSON; raises ExportError."""
        plan = self.plan(planner or self.active)
        if plan is None:
            raise ExportError("there is no plan to export: plan first")
        return export_plan(plan, path)

    def export_dialog(self):
        plan = self.active_plan()
        if plan is None:
            return None
        path = self._ask("Export plan", f"plan-{plan.target}-{plan.planner}.json", "Plan JSON (*.json)")
        if not path:
            return None
        try:
            self.export(path)
        except ExportError as exc:
            self.status.setText(f"Export failed: {exc}")
            self.controller.messages.append(f"export failed: {exc}")
            return None
        self.status.setText(f"Wrote {path}")
        self.controller.messages.append(f"wrote {path}")
        return path

    def export_graph_dialog(self):
        path = self._ask("Export the product graph", "product-graph.png", "PNG images (*.png)")
        if not path:
            return None
        try:
            self.graph.export_png(path)
        except ExportError as exc:
            self.status.setText(str(exc))
            return None
        self.status.setText(f"Wrote {path}")
        return path

    def shutdown(self) -> None:
        """Stop timers and background work (the window is closing)."""
        self.controller.shutdown()
        if self.servo_panel is not None:
            self.servo_panel.shutdown()
