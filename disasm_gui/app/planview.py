"""The plan view: pick a target, plan in the background, compare the paper's plan with the optimum.

- A target (a component or subassembly, from the list or the tree selection) and the
  planners to run. Planning runs through the worker: first the servo costs of every pair
  the target can need (``core.servo.costs.servo_cost_table`` with the document's
  ``TrajectoryCache``), then ``plan_optimal`` and ``plan_paper``. A progress bar and Cancel;
  the window never waits. Cancelling the optimal search keeps its best plan so far.
- Two step tables side by side (index, action, item, union, tool, cost, servo, tool change,
  running total), each with its totals and their breakdown, and the difference.
- The removal order of the active plan (the table last clicked) is highlighted in the
  product tree (a delegate paints the order number and colour) and in the product graph.
  Selecting a step selects its item everywhere and loads its trajectory in the servo panel.
- Replanning: a step marked failed ("the tool broke": exclude the tool; "the part is seized":
  exclude the item) is replanned from the state before it (SPEC §2); the table shows the
  steps kept, the failed step and the old rest struck through, then the new rest.
- Live: edits replan after a short pause. Servo costs come from the cache, keyed by what a
  trajectory depends on: editing a cost recomputes no trajectory, editing a pose recomputes
  only that item's, and both happen in the background.
- Export plan… writes the SPEC §5 JSON, checked against the schema first.

The functions above the Qt classes (``failure_prefix``, ``replan_after_failure``,
``compute_plans``…) take data and return data; the widgets only show their results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Optional

from PySide6.QtCore import QAbstractTableModel, QModelIndex, QRect, Qt, QTimer, Signal
from PySide6.QtGui import QBrush, QColor, QFont, QPen
from PySide6.QtWidgets import (
    QAbstractItemView, QCheckBox, QComboBox, QDoubleSpinBox, QFileDialog, QHBoxLayout, QHeaderView, QLabel,
    QMenu, QProgressBar, QPushButton, QSizePolicy, QSplitter, QStyledItemDelegate, QTableView, QToolButton,
    QVBoxLayout, QWidget,
)

from ..core.servo import costs as core_costs
from ..core.planning.paper_planner import plan_paper
from ..core.planning.plan import SEPARATE, UNFASTEN, Plan, PlanState, state_after
from ..core.planning.planner import plan_optimal, relevant_pairs
from ..core.progress import Cancelled
from ..core.planning.rules import PlanningError, UnreachableTarget
from ..core.servo.servo import servo_cost
from ..core.servo.tasks import ServoInputError
from .exporting import ExportError, export_plan
from .graphview import ProductGraph, order_colour
from .servopanel import ServoPanel
from .worker import Worker

PLANNERS = ("optimal", "paper")
TITLES = {"optimal": "Optimal plan", "paper": "The paper's plan"}
DEBOUNCE_MS = 400
DEFAULT_TIME_LIMIT = 30.0
FAILURES = {
    "tool": "the tool broke (exclude the tool)",
    "item": "the part is seized (exclude the item)",
}


# =============================================================================================
# Data: planning jobs and replanning (no Qt)
# =============================================================================================
class _Phase:
    """The TaskState one phase of a job sees: its progress mapped into [lo, hi] of the job's."""

    def __init__(self, state, lo: float, hi: float, prefix: str = "", partial=None):
        self._state, self._lo, self._hi, self._prefix = state, lo, hi, prefix
        self._partial = partial

    @property
    def cancelled(self) -> bool:
        return self._state.cancelled

    def cancel(self) -> None:
        self._state.cancel()

    def check(self) -> None:
        self._state.check()

    def progress(self, fraction: float, message: str = "") -> None:
        f = self._lo + (self._hi - self._lo) * max(0.0, min(1.0, float(fraction)))
        self._state.progress(f, self._prefix + message)

    def set_partial(self, value) -> None:
        self._state.set_partial(self._partial(value) if self._partial else value)


@dataclass
class PlanResults:
    """What one planning job found (the plans, or why there is none)."""

    target: str
    plans: dict = field(default_factory=dict)  # planner -> Plan
    errors: dict = field(default_factory=dict)  # planner -> message
    servo_table: dict = field(default_factory=dict)
    servo_error: str = ""
    servo_used: bool = False
    rest: dict = field(default_factory=dict)  # planner -> the replanned rest (a Plan), if any


@dataclass
class Replan:
    """A failed step and what replaced the rest of the plan (SPEC §2 replanning)."""

    failed_index: int  # index (0-based) of the failed step in the plan it failed in
    failed: object  # the Step
    kind: str  # "tool" | "item"
    excluded: str  # the tool or item excluded
    kept: list  # the steps kept (done before the failure)
    old_plan: Plan  # the plan the step failed in
    start: PlanState  # where the rest starts
    exclude_tools: tuple
    exclude_items: tuple

    @property
    def old_steps(self) -> list:
        return list(self.old_plan.steps)


def failure_prefix(plan: Plan, index: int) -> int:
    """How many steps are kept when step ``index`` fails: the state "before it" (SPEC §2).

    An unfasten step is an operation of its own: the steps before it are kept. A separate or
    extract step is part of one removal remove(X) (its separations, then the extraction);
    the state has no "half separated", so the whole removal is redone: the steps before the
    removal's first step are kept.
    """
    steps = plan.steps
    if not 0 <= index < len(steps):
        raise IndexError(f"step {index + 1}: the plan has {len(steps)} steps")
    step = steps[index]
    if step.action == UNFASTEN:
        return index
    j = index
    while j > 0 and steps[j - 1].action == SEPARATE and steps[j - 1].item == step.item:
        j -= 1
    return j


def failure_exclusion(step, kind: str):
    """(tools to exclude, items to exclude) when ``step`` fails for ``kind``."""
    if kind == "tool":
        if step.tool is None:
            raise ValueError(f"step {step.action} {step.item} uses no tool: only the part can be seized")
        return (step.tool,), ()
    if kind == "item":
        return (), (step.item,)
    raise ValueError(f"unknown failure {kind!r}: 'tool' or 'item'")


def make_replan(plan: Plan, index: int, kind: str, previous: Optional[Replan] = None) -> Replan:
    """The replanning problem when step ``index`` of ``plan`` fails for ``kind``."""
    step = plan.steps[index]
    tools, items = failure_exclusion(step, kind)
    keep = failure_prefix(plan, index)
    if previous is not None and keep < len(previous.kept):
        raise ValueError(f"step {index + 1} was already done before the last failure")
    ex_tools = tuple(dict.fromkeys((previous.exclude_tools if previous else tuple(plan.excluded_tools)) + tools))
    ex_items = tuple(dict.fromkeys((previous.exclude_items if previous else tuple(plan.excluded_items)) + items))
    kept = list(plan.steps[:keep])
    return Replan(index, step, kind, (tools or items)[0], kept, plan,
                  state_after(plan.start, kept), ex_tools, ex_items)


def combine(plan: Plan, r: Replan, rest: Plan) -> Plan:
    """The plan as it now stands: the kept steps, then the replanned rest."""
    return replace(
        rest,
        steps=list(r.kept) + list(rest.steps),
        start=plan.start,
        lower_bound=(None if rest.lower_bound is None
                     else math.fsum([s.cost + s.tool_change_cost for s in r.kept]) + rest.lower_bound),
    )


def plan_rest(product, planner: str, target: str, r: Replan, servo=None, time_limit=DEFAULT_TIME_LIMIT,
              state=None) -> Plan:
    """The rest of the plan after a failure, by the same planner (the optimal one proves it)."""
    if planner == "paper":
        return plan_paper(product, target, servo=servo, start=r.start,
                          exclude_tools=r.exclude_tools, exclude_items=r.exclude_items)
    return plan_optimal(product, target, servo=servo, start=r.start, exclude_tools=r.exclude_tools,
                        exclude_items=r.exclude_items, time_limit=time_limit, state=state)


def replan_after_failure(product, plan: Plan, index: int, kind: str, servo=None, previous=None,
                         time_limit=DEFAULT_TIME_LIMIT, state=None):
    """(Replan, the combined plan) when step ``index`` of ``plan`` fails (raises UnreachableTarget)."""
    r = make_replan(plan, index, kind, previous)
    rest = plan_rest(product, plan.planner, plan.target, r, servo, time_limit, state)
    return r, combine(plan, r, rest)


def compute_plans(product, target: str, planners=PLANNERS, use_servo: bool = True, cache=None,
                  time_limit: float = DEFAULT_TIME_LIMIT, replans=None, state=None) -> PlanResults:
    """Servo costs (cached trajectories), then each planner's plan for ``target``.

    ``replans``: planner -> its latest Replan; that planner's result is then the kept steps
    plus a fresh rest from the Replan's state. Each planner's plan from the start is in
    ``plans`` under ``planner + ':base'`` too. A planner that cannot plan gets a message in
    ``errors`` instead.
    """
    replans = replans or {}
    out = PlanResults(target=target)
    table = None
    servo_phase = 0.0
    if use_servo and product.servo.enabled:
        servo_phase = 0.45
        try:
            pairs = relevant_pairs(product, target)
            part = _Phase(state, 0.0, servo_phase, "servo trajectories: ") if state is not None else None
            table = core_costs.servo_cost_table(product, pairs, state=part, cache=cache)
            out.servo_used = True
        except (ServoInputError, PlanningError) as exc:
            out.servo_error = str(exc)
            table = None
        if state is not None and state.cancelled:
            raise Cancelled()
    out.servo_table = dict(table or {})
    for name in planners:
        lo = servo_phase + (1.0 - servo_phase) * PLANNERS.index(name) / len(PLANNERS)
        hi = servo_phase + (1.0 - servo_phase) * (PLANNERS.index(name) + 1) / len(PLANNERS)
        try:
            if name == "optimal":
                part = _Phase(state, lo, hi, "optimal search: ") if state is not None else None
                base = plan_optimal(product, target, servo=table, time_limit=time_limit, state=part)
            else:
                base = plan_paper(product, target, servo=table)
            out.plans[name + ":base"] = base
            r = replans.get(name)
            if r is None:
                out.plans[name] = base
            else:
                rest = plan_rest(product, name, target, r, table, time_limit, None)
                out.rest[name] = rest
                out.plans[name] = combine(base, r, rest)
        except UnreachableTarget as exc:
            out.errors[name] = f"{exc.target} cannot be extracted: " + "; ".join(exc.reasons)
        except PlanningError as exc:
            out.errors[name] = str(exc)
        if state is not None and state.cancelled and name == "optimal" and name not in out.plans:
            raise Cancelled()
    return out


def plan_difference(optimal: Optional[Plan], paper: Optional[Plan]) -> str:
    """One line comparing the two plans."""
    if optimal is None or paper is None:
        return ""
    d = paper.total_cost - optimal.total_cost
    base = optimal.total_cost
    text = f"paper − optimal = {d:+.3f}"
    if base > 0:
        text += f" ({100 * d / base:+.1f} %)"
    text += (f"; operations {paper.operations_cost - optimal.operations_cost:+.3f}, "
             f"tool changes {paper.tool_change_cost - optimal.tool_change_cost:+.3f}, "
             f"servo {paper.servo_cost - optimal.servo_cost:+.3f}")
    text += f"; removal order: paper {' → '.join(paper.removal_order)}, optimal {' → '.join(optimal.removal_order)}"
    if not paper.feasible:
        text += ". The paper's plan cannot be executed: it breaks a closure"
        if d < 0:
            text += " (that is why it looks cheaper)"
    return text


def totals_text(plan: Plan) -> str:
    """The totals and their breakdown, for the table header."""
    text = (f"<b>total {plan.total_cost:.3f}</b> = operations {plan.operations_cost:.3f} "
            f"(servo {plan.servo_cost:.3f}) + tool changes {plan.tool_change_cost:.3f}"
            f" · {len(plan.steps)} steps")
    if plan.planner == "optimal":
        if plan.optimal:
            text += f" · <span style='color:#080'>proven optimal</span> ({plan.states_expanded} states, {plan.elapsed_s:.2f} s)"
        else:
            lb = f", lower bound {plan.lower_bound:.3f}" if plan.lower_bound is not None else ""
            text += f" · <span style='color:#a60'>not proven optimal</span>{lb}"
    if not plan.feasible:
        text += "<br><span style='color:#c00'><b>NOT FEASIBLE:</b> " + "; ".join(plan.reasons) + "</span>"
    if not plan.servo:
        text += " · <i>without servo costs</i>"
    return text


# =============================================================================================
# Qt: the step table
# =============================================================================================
COLUMNS = ("#", "action", "item", "union", "tool", "cost", "servo", "tool change", "running total")
HEADERS = ("#", "action", "item", "union", "tool", "cost", "servo", "change", "total")  # short, on screen
STATUS_TEXT = {"done": "done before the failure", "failed": "failed", "dropped": "replaced by the new rest",
               "new": "replanned", "normal": ""}


def union_text(step) -> str:
    if step.union is None:
        return ""
    sign = "→" if step.kind == "closure" else "—"
    return f"{step.union[0]} {sign} {step.union[1]}" + (f" [{step.route}]" if step.route else "")


class PlanStepsModel(QAbstractTableModel):
    """The rows of one plan: (status, step, index in the current plan or None)."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.rows = []
        self.plan = None
        self._strike = QFont()
        self._strike.setStrikeOut(True)

    def set_plan(self, plan: Optional[Plan], replan: Optional[Replan] = None) -> None:
        self.beginResetModel()
        self.plan = plan
        self.rows = []
        if plan is not None:
            if replan is None:
                self.rows = [("normal", s, i) for i, s in enumerate(plan.steps)]
            else:
                keep = len(replan.kept)
                self.rows = [("done", s, i) for i, s in enumerate(replan.kept)]
                for j in range(keep, len(replan.old_steps)):
                    status = "failed" if j == replan.failed_index else "dropped"
                    self.rows.append((status, replan.old_steps[j], None))
                self.rows += [("new", s, i) for i, s in enumerate(plan.steps) if i >= keep]
        self._running = []
        total = 0.0
        for status, s, i in self.rows:
            if i is not None:
                total += s.cost + s.tool_change_cost
                self._running.append(total)
            else:
                self._running.append(None)
        self.endResetModel()

    def row_of_plan_index(self, index: int) -> int:
        for r, (_st, _s, i) in enumerate(self.rows):
            if i == index:
                return r
        return -1

    def rowCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(self.rows)

    def columnCount(self, parent=QModelIndex()):
        return 0 if parent.isValid() else len(COLUMNS)

    def headerData(self, section, orientation, role=Qt.DisplayRole):
        if orientation == Qt.Horizontal and role == Qt.DisplayRole:
            return HEADERS[section]
        if orientation == Qt.Horizontal and role == Qt.ToolTipRole:
            return {5: "the step's cost, servo included", 6: "the servo part of the cost",
                    7: "tool change paid before the step", 8: "running total (steps + tool changes)"}.get(
                section, COLUMNS[section])
        return None

    def data(self, index, role=Qt.DisplayRole):
        if not index.isValid():
            return None
        status, s, i = self.rows[index.row()]
        col = index.column()
        if role == Qt.DisplayRole:
            if col == 0:
                return str(i + 1) if i is not None else ("✗" if status == "failed" else "")
            if col == 1:
                return s.action
            if col == 2:
                return s.item
            if col == 3:
                return union_text(s)
            if col == 4:
                return s.tool or "–"
            if col == 5:
                return f"{s.cost:.2f}"
            if col == 6:
                return f"{s.servo_cost:.2f}" if s.servo_cost else "0"
            if col == 7:
                return f"{s.tool_change_cost:.2f}" if s.tool_change_cost else ""
            if col == 8:
                run = self._running[index.row()]
                return f"{run:.2f}" if run is not None else ""
        if role == Qt.TextAlignmentRole and col in (0, 5, 6, 7, 8):
            return int(Qt.AlignRight | Qt.AlignVCenter)
        if role == Qt.BackgroundRole:
            return {"failed": QBrush(QColor(255, 205, 205)), "new": QBrush(QColor(214, 245, 214)),
                    "dropped": QBrush(QColor(243, 243, 243))}.get(status)
        if role == Qt.ForegroundRole and status in ("done", "dropped"):
            return QBrush(QColor(130, 130, 130))
        if role == Qt.FontRole and status in ("failed", "dropped"):
            return self._strike
        if role == Qt.ToolTipRole:
            tip = f"{s.action} {s.item}" + (f" ({union_text(s)})" if s.union else "")
            if s.tool:
                tip += f" with {s.tool}: {s.base_cost:.3f} + servo {s.servo_cost:.3f}"
            if s.tool_change_cost:
                tip += f"; mounting {s.tool} first costs {s.tool_change_cost:.3f}"
            if STATUS_TEXT[status]:
                tip += f" — {STATUS_TEXT[status]}"
            return tip
        return None

    def step_at(self, row: int):
        return self.rows[row] if 0 <= row < len(self.rows) else None


class PlanPane(QWidget):
    """One plan: its title and totals, and the step table."""

    stepChosen = Signal(str, int)  # planner, row

    def __init__(self, planner: str, parent=None):
        super().__init__(parent)
        self.planner = planner
        self.title = QLabel(f"<b>{TITLES[planner]}</b>")
        self.totals = QLabel()
        self.totals.setWordWrap(True)
        self.totals.setTextFormat(Qt.RichText)
        self.model = PlanStepsModel(self)
        self.table = QTableView()
        self.table.setModel(self.model)
        self.table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SingleSelection)
        self.table.setEditTriggers(QAbstractItemView.NoEditTriggers)
        self.table.verticalHeader().hide()
        self.table.verticalHeader().setDefaultSectionSize(22)
        self.table.setAlternatingRowColors(False)
        hh = self.table.horizontalHeader()
        hh.setSectionResizeMode(QHeaderView.ResizeToContents)
        hh.setSectionResizeMode(3, QHeaderView.Stretch)  # the union takes what is left (elided)
        hh.setStretchLastSection(False)
        self.table.setTextElideMode(Qt.ElideRight)
        self.table.selectionModel().currentRowChanged.connect(
            lambda cur, _prev: self.stepChosen.emit(self.planner, cur.row()) if cur.isValid() else None)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.title)
        lay.addWidget(self.totals)
        lay.addWidget(self.table, 1)

    def set_plan(self, plan, replan=None, message=""):
        self.model.set_plan(plan, replan)
        if plan is None:
            self.totals.setText(f"<span style='color:#a00'>{message}</span>" if message else "")
        else:
            extra = f"<br><i>{message}</i>" if message else ""
            self.totals.setText(totals_text(plan) + extra)

    def select_plan_index(self, index: int) -> None:
        row = self.model.row_of_plan_index(index)
        if row >= 0:
            self.table.selectRow(row)


# =============================================================================================
# Qt: the plan view
# =============================================================================================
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
        self.worker = Worker(self)
        self.cache = core_costs.TrajectoryCache()
        self.results = None  # the last PlanResults
        self.replans = {}  # planner -> [Replan] (latest last)
        self.active = "optimal"
        self.target = None
        self.selection = None  # the tree's current item
        self.messages = []
        self.ask_path = None  # tests set it: (title, suggested name, filter) -> path or None
        self._chosen = None  # (planner, row) of the step shown in the servo panel
        self.debounce = QTimer(self)
        self.debounce.setSingleShot(True)
        self.debounce.setInterval(DEBOUNCE_MS)
        self.debounce.timeout.connect(lambda: self.run(reason="edit"))
        self._make_ui()
        editor.changed.connect(self._on_change)
        editor.documentReplaced.connect(self._on_replaced)
        self.graph.itemClicked.connect(self._on_graph_clicked)
        if servo_panel is not None:
            servo_panel.requestTrajectory.connect(self.show_trajectory)
        self._on_replaced(editor.document)

    # --- construction ---------------------------------------------------------------------------
    def _make_ui(self):
        top = QHBoxLayout()
        self.target_combo = QComboBox()
        self.target_combo.setToolTip("the component or subassembly to get out")
        self.target_combo.setMinimumContentsLength(16)
        self.target_combo.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
        self.from_selection = QToolButton()
        self.from_selection.setText("◂ Selection")
        self.from_selection.setToolTip("use the item selected in the product tree as the target")
        self.from_selection.clicked.connect(self.use_selection)
        self.planner_combo = QComboBox()
        for text, data in (("both", PLANNERS), ("optimal", ("optimal",)), ("paper", ("paper",))):
            self.planner_combo.addItem(text, data)
        self.planner_combo.setToolTip("which planners to run: both side by side, or one")
        self.planner_combo.currentIndexChanged.connect(self._on_planners_changed)
        self.servo_check = QCheckBox("servo costs")
        self.servo_check.setChecked(True)
        self.servo_check.setToolTip("include the visual-servoing cost weight / C_r of each move (SPEC §3)")
        self.live_check = QCheckBox("live")
        self.live_check.setChecked(True)
        self.live_check.setToolTip("replan after every edit (trajectories are recomputed only where they changed)")
        self.time_limit = QDoubleSpinBox()
        self.time_limit.setRange(0.5, 3600.0)
        self.time_limit.setValue(DEFAULT_TIME_LIMIT)
        self.time_limit.setSuffix(" s")
        self.time_limit.setToolTip("time limit of the optimal search; past it, its best plan comes back "
                                   "with a lower bound")
        self.plan_button = QPushButton("Plan")
        self.plan_button.setDefault(True)
        self.plan_button.clicked.connect(lambda: self.run(reason="user"))
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel)
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setTextVisible(False)
        self.progress.setMaximumWidth(160)
        keep = self.progress.sizePolicy()
        keep.setRetainSizeWhenHidden(True)  # shown while a job runs; the bar does not jump
        self.progress.setSizePolicy(keep)
        self.progress.setVisible(False)
        for w in (QLabel("Target:"), self.target_combo, self.from_selection, QLabel("Planners:"), self.planner_combo,
                  self.servo_check, self.live_check, QLabel("limit:"), self.time_limit, self.plan_button,
                  self.cancel_button, self.progress):
            top.addWidget(w)
        top.addStretch(1)
        self.status = QLabel()
        self.status.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Preferred)
        self.status.setStyleSheet("color: #444")

        self.panes = {name: PlanPane(name) for name in PLANNERS}
        for pane in self.panes.values():
            pane.stepChosen.connect(self._on_step_chosen)
        tables = QSplitter(Qt.Horizontal)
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
        self.act_fail_tool = fail_menu.addAction("The tool broke: exclude it and replan",
                                                 lambda: self.mark_failed(kind="tool"))
        self.act_fail_item = fail_menu.addAction("The part is seized: exclude it and replan",
                                                 lambda: self.mark_failed(kind="item"))
        self.fail_button.setMenu(fail_menu)
        self.undo_replan_button = QPushButton("Undo replan")
        self.undo_replan_button.clicked.connect(self.undo_replan)
        self.export_button = QPushButton("Export plan…")
        self.export_button.clicked.connect(self.export_dialog)
        self.export_graph_button = QPushButton("Graph as PNG…")
        self.export_graph_button.clicked.connect(self.export_graph_dialog)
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
        split.addWidget(upper)
        split.addWidget(self.graph)
        split.setStretchFactor(0, 5)
        split.setStretchFactor(1, 2)
        self.splitter = split
        lay = QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        lay.addLayout(top)
        lay.addWidget(self.status)
        lay.addWidget(split, 1)
        self._update_buttons()

    # --- document -----------------------------------------------------------------------------
    @property
    def product(self):
        return self.editor.product

    def _fill_targets(self):
        p = self.product
        keep = self.target_combo.currentData()
        self.target_combo.blockSignals(True)
        self.target_combo.clear()
        for kind, group in (("component", p.components), ("subassembly", p.subassemblies)):
            for it in group:
                self.target_combo.addItem(f"{it.id} — {it.name}" if it.name != it.id else it.id, it.id)
                self.target_combo.setItemData(self.target_combo.count() - 1, kind, Qt.ToolTipRole)
        i = self.target_combo.findData(keep)
        if i >= 0:
            self.target_combo.setCurrentIndex(i)
        self.target_combo.blockSignals(False)

    def _on_replaced(self, doc):
        self.worker.cancel()
        self.debounce.stop()
        # the document's trajectories (shared with the window's servo-cost job), else our own
        self.cache = doc.trajectory_cache() if hasattr(doc, "trajectory_cache") else core_costs.TrajectoryCache()
        self.results = None
        self.replans = {}
        self.target = None
        self._chosen = None
        self._fill_targets()
        self.graph.set_product(self.product)
        self.graph.set_plan(None)
        for pane in self.panes.values():
            pane.set_plan(None)
        self.difference.setText("")
        self.replan_label.setText("")
        self.status.setText("Pick a target and press Plan.")
        if self.servo_panel is not None:
            self.servo_panel.set_product(self.product)
            self.servo_panel.clear("No trajectory: select a plan step, or pick an item and a tool.")
        self.highlightChanged.emit({})
        self._update_buttons()

    def _on_change(self, change):
        if change.kind == "servo":
            return
        if change.kind != "edit":
            return
        if change.structural:
            self._fill_targets()
            self.graph.set_product(self.product)
            self.graph.set_plan(self.active_plan())
        if self.servo_panel is not None:
            self.servo_panel.set_product(self.product)
        if self.target is not None and self.product.kind_of(self.target) not in ("component", "subassembly"):
            self._drop_plans(f"The target {self.target} is gone: pick another one.")
            return
        planning = self.results is not None or self.worker.is_busy("plan")  # a job on the old product is stale
        if planning and self.target is not None and self.live_check.isChecked():
            self.status.setText("Edited: replanning shortly…")
            self.debounce.start()

    def _drop_plans(self, message):
        self.worker.cancel("plan")
        self.results = None
        self.replans = {}
        self.target = None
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
        self.from_selection.setEnabled(ok)

    def use_selection(self) -> bool:
        if self.selection is None or self.product.kind_of(self.selection) not in ("component", "subassembly"):
            self.status.setText("Select a component or subassembly in the tree first.")
            return False
        self.set_target(self.selection)
        return True

    def set_target(self, item_id: str) -> None:
        i = self.target_combo.findData(item_id)
        if i >= 0:
            self.target_combo.setCurrentIndex(i)

    def set_planners(self, planners) -> None:
        for i in range(self.planner_combo.count()):
            if tuple(self.planner_combo.itemData(i)) == tuple(planners):
                self.planner_combo.setCurrentIndex(i)

    def planners(self) -> tuple:
        return tuple(self.planner_combo.currentData())

    def _on_planners_changed(self, _i):
        shown = self.planners()
        for name, pane in self.panes.items():
            pane.setVisible(name in shown)
        if self.active not in shown:
            self.set_active(shown[0])

    # --- planning -------------------------------------------------------------------------------
    def run(self, target: Optional[str] = None, reason: str = "user"):
        """Plan for the target in the background (replacing a running job); returns the Task."""
        if target is not None:
            self.set_target(target)
        target = self.target_combo.currentData()
        if target is None:
            self.status.setText("The product has no component to plan for.")
            return None
        if reason == "user" or target != self.target:
            self.replans = {}  # a fresh plan: failures marked before are forgotten
        self.target = target
        self.debounce.stop()
        product = self.product.copy()  # the job reads a snapshot; edits go on meanwhile
        latest = {name: rs[-1] for name, rs in self.replans.items() if rs}
        task = self.worker.start("plan", compute_plans, product, target, self.planners(),
                                 self.servo_check.isChecked(), self.cache, self.time_limit.value(), latest)
        task.document = self.editor.document
        # a task superseded by a newer one (or by another document) reports nothing
        task.progress.connect(lambda f, m, t=task: self._current(t) and self._on_progress(f, m))
        task.partial.connect(lambda plan, t=task: self._current(t) and self._on_partial(plan))
        task.finished.connect(lambda res, t=task: self._current(t) and self._on_planned(res, t))
        task.failed.connect(lambda exc, t=task: self._current(t) and self._on_failed(exc))
        task.cancelled.connect(lambda res, t=task: self._current(t) and self._on_cancelled(res))
        task.ended.connect(self._update_buttons)
        self.status.setText(f"Planning {target}…" if reason == "user" else f"Replanning {target} after the edit…")
        self.progress.setValue(0)
        self._update_buttons()
        return task

    def _current(self, task, key: str = "plan") -> bool:
        """Whether task is the latest job under key for this document (else its news is stale)."""
        return task is self.worker.task(key) and getattr(task, "document", None) is self.editor.document

    def cancel(self) -> None:
        self.worker.cancel("plan")
        self.worker.cancel("replan")
        self.status.setText("Cancelling…")

    def busy(self) -> bool:
        return self.worker.is_busy("plan") or self.worker.is_busy("replan")

    def _on_progress(self, fraction, message):
        self.progress.setValue(int(round(1000 * fraction)))
        self.status.setText(message)

    def _on_partial(self, plan):
        if isinstance(plan, Plan):
            self.panes["optimal"].set_plan(plan, None, "searching… best plan so far")

    def _on_planned(self, res: PlanResults, task=None):
        self.results = res
        self.progress.setValue(1000)
        elapsed = f" in {task.elapsed_s:.2f} s" if task is not None and task.elapsed_s is not None else ""
        note = "" if res.servo_used or not self.servo_check.isChecked() else (
            " Servo costs not used: " + (res.servo_error or "the servo is disabled in the product") + ".")
        self.status.setText(f"Planned {res.target}{elapsed}.{note}")
        self._show_results()
        self.planned.emit()

    def _on_failed(self, exc):
        self.progress.setValue(0)
        self.status.setText(f"Planning failed: {exc}")
        self.messages.append(f"planning failed: {exc}")

    def _on_cancelled(self, res):
        self.progress.setValue(0)
        if isinstance(res, PlanResults):
            self.results = res
            self._show_results()
            self.status.setText("Cancelled: the best plan found so far is shown (not proven optimal).")
        else:
            self.status.setText("Cancelled.")
            if self.results is not None:
                self._show_results()
        self.messages.append("cancelled")

    def _update_buttons(self):
        busy = self.busy()
        self.cancel_button.setEnabled(busy)
        self.progress.setVisible(busy)
        plan = self.active_plan()
        row = self._current_row()
        can_fail = plan is not None and row is not None and row[0] in ("normal", "new") and not busy
        self.fail_button.setEnabled(can_fail)
        self.act_fail_tool.setEnabled(can_fail and row[1].tool is not None)
        self.act_fail_item.setEnabled(can_fail)
        self.undo_replan_button.setEnabled(bool(self.replans.get(self.active)) and not busy)
        self.export_button.setEnabled(plan is not None)
        self.export_graph_button.setEnabled(self.product is not None)

    # --- showing plans ------------------------------------------------------------------------
    def plan(self, planner: str) -> Optional[Plan]:
        return self.results.plans.get(planner) if self.results is not None else None

    def active_plan(self) -> Optional[Plan]:
        return self.plan(self.active)

    def set_active(self, planner: str) -> None:
        if planner == self.active:
            return
        self.active = planner
        self._highlight()

    def _show_results(self):
        res = self.results
        for name, pane in self.panes.items():
            rs = self.replans.get(name)
            plan = res.plans.get(name)
            msg = res.errors.get(name, "")
            if name not in self.planners():
                msg = msg or "not run"
            pane.set_plan(plan, rs[-1] if rs and plan is not None else None, msg if plan is None else "")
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

    def _replan_text(self):
        rs = self.replans.get(self.active) or []
        if not rs:
            self.replan_label.setText("")
            return
        parts = []
        for r in rs:
            what = "broke" if r.kind == "tool" else "is seized"
            parts.append(f"step {r.failed_index + 1} ({r.failed.action} {r.failed.item}) failed: "
                         f"{r.excluded} {what}")
        r = rs[-1]
        plan = self.active_plan()
        old_rest = math.fsum(s.cost + s.tool_change_cost for s in r.old_steps[len(r.kept):])
        text = "Replanned — " + "; ".join(parts)
        if plan is not None:
            new_rest = math.fsum(s.cost + s.tool_change_cost for s in plan.steps[len(r.kept):])
            text += (f". Rest from step {len(r.kept) + 1}: {len(r.old_steps) - len(r.kept)} steps costing "
                     f"{old_rest:.3f} → {len(plan.steps) - len(r.kept)} steps costing {new_rest:.3f} "
                     f"({new_rest - old_rest:+.3f}).")
        elif self.results is not None and self.active in self.results.errors:
            text += f". {self.results.errors[self.active]}"
        self.replan_label.setText(text)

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
            pane.title.setText(f"<b>{TITLES[name]}</b>" + (" — highlighted" if name == self.active and plan else ""))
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
        product = self.product.copy()
        task = self.worker.start("trajectory", core_costs.compute_trajectories, product, [(item, tool)],
                                 cache=self.cache)
        task.document = self.editor.document
        task.finished.connect(lambda trajs, p=product, t=task: self._current(t, "trajectory")
                              and self._on_trajectory(p, item, tool, trajs))
        task.failed.connect(lambda exc, t=task: self._current(t, "trajectory")
                            and panel.clear(f"{item} with {tool}: {exc}"))
        return task

    def _on_trajectory(self, product, item, tool, trajs):
        traj = trajs.get((item, tool))
        if traj is None or self.servo_panel is None:
            return
        self.servo_panel.show_trajectory(traj, servo_cost(traj, product.servo), product)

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
        plan = self.plan(planner)
        if plan is None:
            return None
        if index is None:
            pane = self.panes[planner]
            ix = pane.table.currentIndex()
            entry = pane.model.step_at(ix.row()) if ix.isValid() else None
            if entry is None or entry[2] is None or entry[0] not in ("normal", "new"):
                self.status.setText("Select a step still to do first.")
                return None
            index = entry[2]
        previous = (self.replans.get(planner) or [None])[-1]
        try:
            r = make_replan(plan, index, kind, previous)
        except (ValueError, IndexError) as exc:
            self.status.setText(str(exc))
            return None
        self.set_active(planner)
        product = self.product.copy()
        table = self.results.servo_table if self.results is not None and self.results.servo_used else None
        task = self.worker.start("replan", plan_rest, product, planner, plan.target, r, table,
                                 self.time_limit.value())
        task.document = self.editor.document
        task.finished.connect(lambda rest, p=plan, t=task: self._current(t, "replan")
                              and self._on_replanned(planner, p, r, rest))
        task.failed.connect(lambda exc, t=task: self._current(t, "replan") and self._on_replan_failed(planner, r, exc))
        task.cancelled.connect(lambda _res, t=task: self._current(t, "replan")
                               and self.status.setText("Replanning cancelled."))
        task.ended.connect(self._update_buttons)
        what = "the tool broke" if kind == "tool" else "the part is seized"
        self.status.setText(f"Step {index + 1} failed ({what}): replanning from the state before it…")
        self._update_buttons()
        return task

    def _on_replanned(self, planner, plan, r, rest):
        if self.results is None or self.results.plans.get(planner) is not plan:
            self.status.setText("The plan changed while replanning: mark the step failed again.")
            return
        self.replans.setdefault(planner, []).append(r)
        self.results.plans[planner] = combine(plan, r, rest)
        self.results.rest[planner] = rest
        self.results.errors.pop(planner, None)
        self._chosen = None
        self.status.setText(f"Replanned the rest from step {len(r.kept) + 1}.")
        self._show_results()
        self.planned.emit()

    def _on_replan_failed(self, planner, r, exc):
        if isinstance(exc, UnreachableTarget):
            msg = (f"After step {r.failed_index + 1} failed ({r.excluded} excluded), {exc.target} cannot be "
                   f"extracted any more: " + "; ".join(exc.reasons))
        else:
            msg = f"Replanning failed: {exc}"
        self.status.setText(msg)
        self.messages.append(msg)

    def undo_replan(self) -> None:
        rs = self.replans.get(self.active)
        if not rs:
            return
        r = rs.pop()
        if not rs:
            self.replans.pop(self.active)
        self.results.plans[self.active] = r.old_plan
        self._chosen = None
        self._show_results()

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
            self.messages.append(f"export failed: {exc}")
            return None
        self.status.setText(f"Wrote {path}")
        self.messages.append(f"wrote {path}")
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
        self.debounce.stop()
        self.worker.shutdown()
        if self.servo_panel is not None:
            self.servo_panel.shutdown()


# =============================================================================================
# The tree: the removal order painted over the product tree
# =============================================================================================
class OrderDelegate(QStyledItemDelegate):
    """Paints the active plan's highlight on the tree's first column: a tinted background and,
    at the right, the item's place in the removal order."""

    def __init__(self, id_role, parent=None):
        super().__init__(parent)
        self.id_role = id_role
        self.marks = {}
        self.target = None

    def set_marks(self, marks: dict, target=None) -> None:
        self.marks = dict(marks or {})
        self.target = target

    def paint(self, painter, option, index):
        item_id = index.data(self.id_role)
        mark = self.marks.get(item_id)
        if mark is not None:
            place, colour = mark
            tint = QColor(colour)
            tint.setAlpha(70)
            painter.fillRect(option.rect, tint)
        super().paint(painter, option, index)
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


def install_plan_panels(window) -> PlanPanels:
    """Put the plan view (a tab next to the matrices) and the servo panel (a dock at the
    bottom) into a MainWindow, and wire them to its selection and its product tree."""
    from .treemodel import ItemIdRole

    servo = ServoPanel()
    graph = ProductGraph()
    view = PlanView(window.editor, servo, graph)
    window.add_panel(view, "Plan", area=None, name="plan")
    dock = window.add_panel(servo, "Servo playback", Qt.BottomDockWidgetArea, name="servo")
    window.resizeDocks([dock], [int(window.height() * 0.42)], Qt.Vertical)
    delegate = OrderDelegate(ItemIdRole, window.tree)
    window.tree.setItemDelegateForColumn(0, delegate)

    def on_highlight(marks):
        plan = view.active_plan()
        delegate.set_marks(marks, plan.target if plan is not None else None)
        window.tree.viewport().update()

    view.highlightChanged.connect(on_highlight)
    view.itemSelected.connect(lambda item_id: window.select(item_id))

    def on_current(current, _previous):
        view.set_selection(window.tree_model.id_at(current))

    window.tree.selectionModel().currentChanged.connect(on_current)
    _add_plan_menu(window, view, servo)
    return PlanPanels(view, servo, graph, delegate)


def _add_plan_menu(window, view, servo) -> None:
    """A Plan menu (before Help) with the plan view's actions and their shortcuts."""
    from PySide6.QtGui import QKeySequence

    def show_plan_tab():
        window.tabs.setCurrentWidget(view)

    def plan_now():
        show_plan_tab()
        view.run(reason="user")

    menu = QMenu("&Plan", window)
    act_plan = menu.addAction("&Plan the target", plan_now)
    act_plan.setObjectName("plan-run")
    act_plan.setShortcut(QKeySequence("F5"))
    act_cancel = menu.addAction("&Cancel planning", lambda: view.cancel() if view.busy() else None)
    act_cancel.setShortcut(QKeySequence("Shift+F5"))
    menu.addSeparator()
    menu.addAction(view.act_fail_tool)
    menu.addAction(view.act_fail_item)
    menu.addAction("&Undo replan", view.undo_replan)
    menu.addSeparator()
    act_export = menu.addAction("&Export plan…", view.export_dialog)
    act_export.setShortcut(QKeySequence("Ctrl+E"))
    menu.addAction("Export product &graph as PNG…", view.export_graph_dialog)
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



def plan_screenshot(window, out, target: str = "ram1", step: int | None = None, sample: float = 0.4,
                    size=(1920, 1200)) -> bool:
    """Lay a MainWindow out with the plan view and the servo playback and write it as a PNG
    (the README's picture): plan ``target``, select ``step`` (default: the first step that
    moves the target), show the trajectory at ``sample`` (a fraction of its samples)."""
    from PySide6.QtWidgets import QApplication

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
    if not view.worker.wait(120):
        return False
    plan = view.plan("optimal")
    if plan is None:
        return False
    if step is None:
        step = next((i for i, s in enumerate(plan.steps) if s.item == target and s.tool), 0)
    view.select_step("optimal", step)
    view.worker.wait(60)
    QApplication.processEvents()
    if servo.traj is not None:
        servo.seek(int(sample * servo.last()))
    if hasattr(window, "worker"):
        window.worker.wait(60)
    for _ in range(3):
        QApplication.processEvents()
    return window.grab().save(str(out), "PNG")
