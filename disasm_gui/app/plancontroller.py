"""The plan panel's controller: planning runs, replans, stale results, trajectories to play.

It owns the background work of the plan panel (one ``Worker``): a planning job
(``planjobs.compute_plans``) per request, a replanning job when a step is marked failed, and
the trajectory of a chosen step. It keeps the latest results and the replans made on them,
and decides what an edit does to them: a target that is gone drops the plans; any other
edit makes them stale and, when live, replans after a short pause. A job superseded by a
newer one, or started on another document, reports nothing.

It holds no widgets: the plan view (planview.py) asks it to run and draws what its signals
say. Planning, replanning and trajectories need a valid product: while the document has
problems (a file opened to be fixed) they do not start, and the status line says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from PySide6.QtCore import QObject, QTimer, Signal

from ..core.planning.plan import Plan
from ..core.planning.rules import UnreachableTarget
from ..core.servo import costs as core_costs
from .planjobs import PLANNERS, DEFAULT_TIME_LIMIT, PlanResults, combine, compute_plans, make_replan, plan_rest
from .worker import Worker

DEBOUNCE_MS = 400


@dataclass(frozen=True)
class PlanRequest:
    """What to plan: the target, the planners, with servo costs or not, the search's time limit."""

    target: str
    planners: tuple = PLANNERS
    use_servo: bool = True
    time_limit: float = DEFAULT_TIME_LIMIT


def planned_text(res: PlanResults, elapsed: str = "") -> str:
    """The status line after a planning job: planned, planned in part, or failed (with why)."""
    if not any(not k.endswith(":base") for k in res.plans):
        first = next(iter(res.errors.values()), "no planner ran")
        return f"Planning {res.target} failed: {first}"
    text = f"Planned {res.target}{elapsed}."
    for name, why in res.errors.items():
        text += f" The {'optimal' if name == 'optimal' else 'paper'} planner failed: {why}"
    return text


class PlanController(QObject):
    status = Signal(str)  # one line for the panel's status
    progress = Signal(float, str)  # fraction, message of the running job
    partial = Signal(object)  # the optimal search's best plan so far
    resultsChanged = Signal(bool)  # results (or replans) changed; True: keep the chosen step
    cleared = Signal(str)  # the plans are gone (the target was deleted...), with why
    planned = Signal()  # a planning or replanning job delivered
    busyChanged = Signal()  # a job started or ended
    replanDue = Signal()  # live replanning: the pause after an edit is over
    trajectoryReady = Signal(object, float, object, object)  # trajectory, servo cost, product, [Offence]
    trajectoryFailed = Signal(str)
    staleChanged = Signal()  # the results went stale (an edit, a failed replan) or fresh again

    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.editor = editor
        self.worker = Worker(self)
        self.cache = core_costs.TrajectoryCache()
        self.results: Optional[PlanResults] = None  # the last PlanResults
        self.replans = {}  # planner -> [Replan] (latest last)
        self.target = None  # what the results are for
        self.stale = ""  # why the results shown no longer hold ("" while they do)
        self.replan_failures = {}  # planner -> why the rest could not be replanned
        self.messages = []  # what went wrong, newest last
        self.debounce = QTimer(self)
        self.debounce.setSingleShot(True)
        self.debounce.setInterval(DEBOUNCE_MS)
        self.debounce.timeout.connect(self.replanDue.emit)

    @property
    def product(self):
        return self.editor.product

    def blocked(self) -> Optional[str]:
        """Why nothing can be planned now (the product has problems), or None."""
        doc = self.editor.document
        problems = doc.product_problems() if hasattr(doc, "product_problems") else []
        if not problems:
            return None
        n = len(problems)
        return (f"The product has {n} problem{'s' if n != 1 else ''} (see Problems): "
                f"planning and servo need a valid product.")

    # --- the document -----------------------------------------------------------------------------
    def reset(self, doc) -> None:
        """A new document: no plans, and its trajectory cache (shared with the window's servo-cost job)."""
        self.worker.cancel()
        self.debounce.stop()
        self.cache = doc.trajectory_cache() if hasattr(doc, "trajectory_cache") else core_costs.TrajectoryCache()
        self.results = None
        self.replans = {}
        self.target = None
        self._set_stale("")

    def _set_stale(self, why: str, planner_failure=None) -> None:
        if planner_failure is None:
            self.replan_failures = {}
        else:
            self.replan_failures[planner_failure[0]] = planner_failure[1]
        self.stale = why
        self.staleChanged.emit()

    def edited(self, live: bool) -> None:
        """The product was edited: the plans are dropped (target gone) or stale (replanned when live)."""
        if self.target is not None and self.product.kind_of(self.target) not in ("component", "subassembly"):
            self.drop(f"The target {self.target} is gone: pick another one.")
            return
        planning = self.results is not None or self.worker.is_busy("plan")  # a job on the old product is stale
        if self.results is not None:
            self._set_stale("Stale: the product changed after this plan was made"
                            + (" — replanning shortly…" if live else ". Press Plan to replan."))
        if planning and self.target is not None and live and self.blocked() is None:
            self.status.emit("Edited: replanning shortly…")
            self.debounce.start()

    def drop(self, message: str) -> None:
        self.worker.cancel("plan")
        self.results = None
        self.replans = {}
        self.target = None
        self._set_stale("")
        self.cleared.emit(message)
        self.busyChanged.emit()

    # --- planning ----------------------------------------------------------------------------------
    def plan(self, planner: str) -> Optional[Plan]:
        return self.results.plans.get(planner) if self.results is not None else None

    def run(self, request: PlanRequest, reason: str = "user"):
        """Plan in the background (replacing a running job); returns the Task, or None
        (with a status line) when the product has problems."""
        why = self.blocked()
        if why is not None:
            self.debounce.stop()
            self.status.emit(why)
            return None
        if reason == "user" or request.target != self.target:
            self.replans = {}  # a fresh plan: failures marked before are forgotten
        self.target = request.target
        self.debounce.stop()
        product = self.product.copy()  # the job reads a snapshot; edits go on meanwhile
        latest = {name: rs[-1] for name, rs in self.replans.items() if rs}
        task = self.worker.start("plan", compute_plans, product, request.target, request.planners,
                                 request.use_servo, self.cache, request.time_limit, latest)
        task.document = self.editor.document
        use_servo = request.use_servo
        task.progress.connect(lambda f, m, t=task: self._current(t) and self.progress.emit(f, m))
        task.partial.connect(lambda plan, t=task: self._current(t) and isinstance(plan, Plan)
                             and self.partial.emit(plan))
        task.finished.connect(lambda res, t=task: self._current(t) and self._on_planned(res, t, use_servo))
        task.failed.connect(lambda exc, t=task: self._current(t) and self._on_failed(exc))
        task.cancelled.connect(lambda res, t=task: self._current(t) and self._on_cancelled(res))
        task.ended.connect(self.busyChanged.emit)
        target = request.target
        self.status.emit(f"Planning {target}…" if reason == "user" else f"Replanning {target} after the edit…")
        self.busyChanged.emit()
        return task

    def _current(self, task, key: str = "plan") -> bool:
        """Whether task is the latest job under key for this document (else its news is stale)."""
        return task is self.worker.task(key) and getattr(task, "document", None) is self.editor.document

    def cancel(self) -> None:
        self.worker.cancel("plan")
        self.worker.cancel("replan")
        self.status.emit("Cancelling…")

    def busy(self) -> bool:
        return self.worker.is_busy("plan") or self.worker.is_busy("replan")

    def _on_planned(self, res: PlanResults, task, use_servo: bool):
        self.results = res
        self._set_stale("")
        elapsed = f" in {task.elapsed_s:.2f} s" if task.elapsed_s is not None else ""
        note = "" if res.servo_used or not use_servo else (
            " Servo costs not used: " + (res.servo_error or "the servo is disabled in the product") + ".")
        self.status.emit(planned_text(res, elapsed) + note)
        self.resultsChanged.emit(True)
        self.planned.emit()

    def _on_failed(self, exc):
        self.status.emit(f"Planning failed: {exc}")
        self.messages.append(f"planning failed: {exc}")

    def _on_cancelled(self, res):
        if isinstance(res, PlanResults):
            self.results = res
            self._set_stale("")
            self.resultsChanged.emit(True)
            self.status.emit("Cancelled: the best plan found so far is shown (not proven optimal).")
        else:
            self.status.emit("Cancelled.")
            if self.results is not None:
                self.resultsChanged.emit(True)
        self.messages.append("cancelled")

    # --- replanning ------------------------------------------------------------------------------
    def mark_failed(self, planner: str, index: int, kind: str, time_limit: float = DEFAULT_TIME_LIMIT):
        """Step ``index`` of a planner's current plan failed for ``kind``: replan the rest from
        the state before it (background); returns the Task, or None (with a status line)."""
        plan = self.plan(planner)
        if plan is None:
            return None
        why = self.blocked()
        if why is not None:
            self.status.emit(why)
            return None
        previous = (self.replans.get(planner) or [None])[-1]
        try:
            r = make_replan(plan, index, kind, previous)
        except (ValueError, IndexError) as exc:
            self.status.emit(str(exc))
            return None
        product = self.product.copy()
        table = self.results.servo_table if self.results.servo_used else None
        task = self.worker.start("replan", plan_rest, product, planner, plan.target, r, table, time_limit,
                                 offenders=self.results.offenders)
        task.document = self.editor.document
        task.finished.connect(lambda rest, p=plan, t=task: self._current(t, "replan")
                              and self._on_replanned(planner, p, r, rest))
        task.failed.connect(lambda exc, t=task: self._current(t, "replan")
                            and self._on_replan_failed(planner, r, exc))
        task.cancelled.connect(lambda _res, t=task: self._current(t, "replan")
                               and self.status.emit("Replanning cancelled."))
        task.ended.connect(self.busyChanged.emit)
        what = "the tool broke" if kind == "tool" else "the part is seized"
        self.status.emit(f"Step {index + 1} failed ({what}): replanning from the state before it…")
        self.busyChanged.emit()
        return task

    def _on_replanned(self, planner, plan, r, rest):
        if self.results is None or self.results.plans.get(planner) is not plan:
            self.status.emit("The plan changed while replanning: mark the step failed again.")
            return
        self.replans.setdefault(planner, []).append(r)
        self.results.plans[planner] = combine(plan, r, rest)
        self.results.rest[planner] = rest
        self.results.errors.pop(planner, None)
        self.replan_failures.pop(planner, None)
        self.status.emit(f"Replanned the rest from step {len(r.kept) + 1}.")
        self.resultsChanged.emit(False)
        self.planned.emit()

    def _on_replan_failed(self, planner, r, exc):
        if isinstance(exc, UnreachableTarget):
            msg = (f"After step {r.failed_index + 1} failed ({r.excluded} excluded), {exc.target} cannot be "
                   f"extracted any more: " + "; ".join(exc.reasons))
        else:
            msg = f"Replanning failed: {exc}"
        self.status.emit(msg)
        self.messages.append(msg)
        # the plan on screen is the one whose step failed: it no longer holds (the reasons are
        # in the status line; the banner over the table stays short)
        what = "broke" if r.kind == "tool" else "is seized"
        if isinstance(exc, UnreachableTarget):
            why = f"without {r.excluded}, {exc.target} cannot be extracted any more"
        else:
            why = "replanning failed"
        self._set_stale(self.stale, (planner, f"Step {r.failed_index + 1} failed ({r.excluded} {what}) and {why}: "
                                     f"this plan cannot be carried out as it stands (see the reasons above)."))

    def can_undo_replan(self, planner: str) -> bool:
        return bool(self.replans.get(planner)) and not self.busy()

    def undo_replan(self, planner: str) -> bool:
        rs = self.replans.get(planner)
        if not rs:
            return False
        r = rs.pop()
        if not rs:
            self.replans.pop(planner)
        self.results.plans[planner] = r.old_plan
        self.replan_failures.pop(planner, None)
        self.resultsChanged.emit(False)
        return True

    # --- trajectories ------------------------------------------------------------------------------
    def load_trajectory(self, item: str, tool: str):
        """Compute (or take from the cache) the trajectory of moving ``item`` with ``tool``
        in the background; ``trajectoryReady`` or ``trajectoryFailed`` tells. Returns the Task
        (None, with ``trajectoryFailed``, when the product has problems)."""
        why = self.blocked()
        if why is not None:
            self.trajectoryFailed.emit(why)
            return None
        product = self.product.copy()
        task = self.worker.start("trajectory", core_costs.run_one, product, item, tool, cache=self.cache)
        task.document = self.editor.document
        task.finished.connect(lambda one, p=product, t=task: self._current(t, "trajectory")
                              and self._on_trajectory(p, one))
        task.failed.connect(lambda exc, t=task: self._current(t, "trajectory")
                            and self.trajectoryFailed.emit(f"{item} with {tool}: {exc}"))
        return task

    def _on_trajectory(self, product, one):
        traj, cost, offences = one
        if traj is not None:
            self.trajectoryReady.emit(traj, cost, product, offences)

    def shutdown(self) -> None:
        self.debounce.stop()
        self.worker.shutdown()
