"""Planning jobs as data (no Qt): what the plan panel runs in the background and shows.

``compute_plans`` (servo costs, then each planner's plan for a target), replanning after a
failed step (``failure_prefix``, ``make_replan``, ``plan_rest``, ``combine``, SPEC §2) and the
one-line texts the panel shows (``plan_difference``, ``totals_text``). The plan panel's
controller (plancontroller.py) runs these in the worker; its widgets only show the results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Optional

from ..core.servo import costs as core_costs
from ..core.planning.paper_planner import plan_paper
from ..core.planning.plan import SEPARATE, UNFASTEN, Plan, PlanState, state_after
from ..core.planning.planner import DEFAULT_TIME_LIMIT, plan_optimal, relevant_pairs
from ..core.progress import Cancelled
from ..core.planning.rules import PlanningError, UnreachableTarget
from ..core.servo.tasks import ServoInputError

PLANNERS = ("optimal", "paper")
TITLES = {"optimal": "Optimal plan", "paper": "The paper's plan"}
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
    offenders: dict = field(default_factory=dict)  # (item, tool) -> {offender: reason} (SPEC §7)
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
              state=None, offenders=None) -> Plan:
    """The rest of the plan after a failure, by the same planner (the optimal one proves it)."""
    if planner == "paper":
        return plan_paper(product, target, servo=servo, start=r.start,
                          exclude_tools=r.exclude_tools, exclude_items=r.exclude_items, offenders=offenders)
    return plan_optimal(product, target, servo=servo, start=r.start, exclude_tools=r.exclude_tools,
                        exclude_items=r.exclude_items, time_limit=time_limit, state=state, offenders=offenders)


def replan_after_failure(product, plan: Plan, index: int, kind: str, servo=None, previous=None,
                         time_limit=DEFAULT_TIME_LIMIT, state=None, offenders=None):
    """(Replan, the combined plan) when step ``index`` of ``plan`` fails (raises UnreachableTarget)."""
    r = make_replan(plan, index, kind, previous)
    rest = plan_rest(product, plan.planner, plan.target, r, servo, time_limit, state, offenders)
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
            part = _Phase(state, 0.0, servo_phase, "servo trajectories: ") if state is not None else None
            table, out.offenders = core_costs.planning_tables_for(
                product, lambda found: relevant_pairs(product, target, offenders=found), state=part, cache=cache)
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
                base = plan_optimal(product, target, servo=table, time_limit=time_limit, state=part,
                                    offenders=out.offenders)
            else:
                base = plan_paper(product, target, servo=table, offenders=out.offenders)
            out.plans[name + ":base"] = base
            r = replans.get(name)
            if r is None:
                out.plans[name] = base
            else:
                rest = plan_rest(product, name, target, r, table, time_limit, None, out.offenders)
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




def replan_summary(replans: list, plan: Optional[Plan], error: str = "") -> str:
    """One line on the failures marked so far and what the latest replan changed ("" without any)."""
    if not replans:
        return ""
    parts = []
    for r in replans:
        what = "broke" if r.kind == "tool" else "is seized"
        parts.append(f"step {r.failed_index + 1} ({r.failed.action} {r.failed.item}) failed: {r.excluded} {what}")
    r = replans[-1]
    old_rest = math.fsum(s.cost + s.tool_change_cost for s in r.old_steps[len(r.kept):])
    text = "Replanned — " + "; ".join(parts)
    if plan is not None:
        new_rest = math.fsum(s.cost + s.tool_change_cost for s in plan.steps[len(r.kept):])
        text += (f". Rest from step {len(r.kept) + 1}: {len(r.old_steps) - len(r.kept)} steps costing "
                 f"{old_rest:.3f} → {len(plan.steps) - len(r.kept)} steps costing {new_rest:.3f} "
                 f"({new_rest - old_rest:+.3f}).")
    elif error:
        text += f". {error}"
    return text
