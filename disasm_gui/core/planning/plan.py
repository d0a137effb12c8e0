"""Plans as data: steps, totals, the plan JSON of SPEC §5, and planning start states.

A ``Plan`` is what either planner returns: a list of ``Step`` (unfasten / separate /
extract) plus what the search found out (optimal or not, states expanded, a lower bound).
The totals are computed from the steps, never stored separately:

- ``operations_cost`` = Σ step costs (a step's cost = base cost + servo cost),
- ``tool_change_cost`` = Σ tool changes paid before the steps,
- ``total_cost`` = both, ``servo_cost`` = Σ step servo costs (a part of operations_cost).

A ``PlanState`` (extracted items, removed fasteners, mounted tool) is where a plan starts;
``load_state``/``save_state`` read and write it as JSON (``format: disasm-plan-state/1``)
for ``disasm plan --from STATE.json``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Optional

from ..product import files
from ..product.problems import printable

PLAN_FORMAT = "disasm-plan/1"
STATE_FORMAT = "disasm-plan-state/1"

UNFASTEN = "unfasten"
SEPARATE = "separate"
EXTRACT = "extract"
ACTIONS = (UNFASTEN, SEPARATE, EXTRACT)


@dataclass(frozen=True)
class PlanState:
    """Where a plan starts: extracted items, removed fasteners, the mounted tool (or None)."""

    extracted: frozenset = frozenset()
    removed: frozenset = frozenset()
    tool: Optional[str] = None

    def is_initial(self) -> bool:
        return not self.extracted and not self.removed


@dataclass
class Step:
    """One plan step. ``item`` is the fastener (unfasten) or the item X being removed."""

    action: str
    item: str
    tool: Optional[str] = None
    base_cost: float = 0.0
    servo_cost: float = 0.0
    tool_change_cost: float = 0.0  # paid before this step
    union: Optional[tuple] = None  # separate: the union's two components as in the file
    kind: Optional[str] = None  # separate: "contact" | "closure"
    route: Optional[object] = None  # separate: the closure's route (a label or a list), if any

    @property
    def cost(self) -> float:
        """The step's cost, servo included (tool change not included)."""
        return self.base_cost + self.servo_cost


@dataclass
class Plan:
    product: str
    target: str
    planner: str  # "optimal" | "paper"
    steps: list = field(default_factory=list)
    optimal: bool = False
    feasible: bool = True
    reasons: list = field(default_factory=list)  # why not feasible (paper planner)
    states_expanded: int = 0
    lower_bound: Optional[float] = None  # when not proven optimal
    start: PlanState = field(default_factory=PlanState)
    excluded_tools: tuple = ()
    excluded_items: tuple = ()
    servo: bool = True  # whether servo costs were used
    elapsed_s: float = 0.0
    stopped_by: Optional[str] = None  # what cut the search short: time, memory, max_states, cancelled
    timing_dependent: list = field(default_factory=lambda: ["elapsed_s"])  # fields a rerun may change

    @property
    def operations_cost(self) -> float:
        return exact_sum(s.cost for s in self.steps)

    @property
    def tool_change_cost(self) -> float:
        return exact_sum(s.tool_change_cost for s in self.steps)

    @property
    def servo_cost(self) -> float:
        return exact_sum(s.servo_cost for s in self.steps)

    @property
    def total_cost(self) -> float:
        return exact_sum([s.cost for s in self.steps] + [s.tool_change_cost for s in self.steps])

    @property
    def overflows(self) -> bool:
        """Whether the cost sum is too large for a float (reported as infeasible)."""
        return not math.isfinite(self.total_cost)

    @property
    def removal_order(self) -> list:
        return [s.item for s in self.steps if s.action == EXTRACT]

    def end_state(self) -> PlanState:
        """The state after the whole plan."""
        return state_after(self.start, self.steps)


def exact_sum(values) -> float:
    """math.fsum, but inf (not OverflowError) when the sum is beyond the largest float."""
    values = list(values)
    try:
        return math.fsum(values)
    except OverflowError:
        return math.inf


def _number(x):
    """A JSON number, or None for inf / nan (JSON has neither)."""
    x = float(x)
    return x if math.isfinite(x) else None


def state_after(start: PlanState, steps) -> PlanState:
    """The state reached from ``start`` by executing ``steps`` (no rule checking)."""
    extracted = set(start.extracted)
    removed = set(start.removed)
    tool = start.tool
    for s in steps:
        if s.tool is not None:
            tool = s.tool
        if s.action == UNFASTEN:
            removed.add(s.item)
        elif s.action == EXTRACT:
            extracted.add(s.item)
    return PlanState(frozenset(extracted), frozenset(removed), tool)


# --- JSON -----------------------------------------------------------------------------------


def step_to_json(step: Step, index: int) -> dict:
    return {
        "index": index,
        "action": step.action,
        "item": step.item,
        "union": list(step.union) if step.union is not None else None,
        "kind": step.kind,
        "route": list(step.route) if isinstance(step.route, (list, tuple)) else step.route,
        "tool": step.tool,
        "cost": _number(step.cost),
        "base_cost": _number(step.base_cost),
        "servo_cost": _number(step.servo_cost),
        "tool_change_cost": _number(step.tool_change_cost),
    }


def state_to_json(state: PlanState, order=None) -> dict:
    """A state as JSON. ``order`` (a list of ids) makes the lists follow file order."""

    def ordered(ids):
        if order is None:
            return sorted(ids)
        pos = {x: i for i, x in enumerate(order)}
        return sorted(ids, key=lambda x: (pos.get(x, len(pos)), x))

    return {
        "format": STATE_FORMAT,
        "extracted": ordered(state.extracted),
        "removed": ordered(state.removed),
        "tool": state.tool,
    }


def plan_to_json(plan: Plan) -> dict:
    """The plan JSON of SPEC §5 (``format: disasm-plan/1``) plus the explanation fields."""
    out = {
        "format": PLAN_FORMAT,
        "product": plan.product,
        "target": plan.target,
        "planner": plan.planner,
        "total_cost": _number(plan.total_cost),
        "operations_cost": _number(plan.operations_cost),
        "tool_change_cost": _number(plan.tool_change_cost),
        "servo_cost": _number(plan.servo_cost),
        "optimal": bool(plan.optimal),
        "feasible": bool(plan.feasible),
        "removal_order": plan.removal_order,
        "steps": [step_to_json(s, i + 1) for i, s in enumerate(plan.steps)],
        "states_expanded": int(plan.states_expanded),
        "initial_tool": plan.start.tool,
        "start": state_to_json(plan.start),
        "excluded_tools": list(plan.excluded_tools),
        "excluded_items": list(plan.excluded_items),
        "servo": bool(plan.servo),
        "elapsed_s": float(plan.elapsed_s),
        "stopped_by": plan.stopped_by,
        "timing_dependent": list(plan.timing_dependent),
    }
    if not plan.optimal and plan.lower_bound is not None:
        out["lower_bound"] = float(plan.lower_bound)
    if not plan.feasible:
        out["reason"] = "; ".join(plan.reasons)
        out["reasons"] = list(plan.reasons)
    return out


def plan_from_json(data: dict) -> Plan:
    """A Plan from its JSON (as written by ``plan_to_json``)."""
    steps = []
    for s in data.get("steps", []):
        steps.append(
            Step(
                action=s["action"],
                item=s["item"],
                tool=s.get("tool"),
                base_cost=float(s.get("base_cost", float(s["cost"]) - float(s.get("servo_cost", 0.0)))),
                servo_cost=float(s.get("servo_cost", 0.0)),
                tool_change_cost=float(s.get("tool_change_cost", 0.0)),
                union=tuple(s["union"]) if s.get("union") is not None else None,
                kind=s.get("kind"),
                route=s.get("route"),
            )
        )
    start = data.get("start")
    start_state = state_from_json(start) if start else PlanState(tool=data.get("initial_tool"))
    return Plan(
        product=data.get("product", ""),
        target=data["target"],
        planner=data.get("planner", "optimal"),
        steps=steps,
        optimal=bool(data.get("optimal", False)),
        feasible=bool(data.get("feasible", True)),
        reasons=list(data.get("reasons", [data["reason"]] if data.get("reason") else [])),
        states_expanded=int(data.get("states_expanded", 0)),
        lower_bound=data.get("lower_bound"),
        start=start_state,
        excluded_tools=tuple(data.get("excluded_tools", ())),
        excluded_items=tuple(data.get("excluded_items", ())),
        servo=bool(data.get("servo", True)),
        elapsed_s=float(data.get("elapsed_s", 0.0)),
        stopped_by=data.get("stopped_by"),
        timing_dependent=list(data.get("timing_dependent", ["elapsed_s"])),
    )


def route_text(route) -> str:
    """A step's route as text: the label, or the labels of a list joined by commas."""
    if isinstance(route, (list, tuple)):
        return ", ".join(str(x) for x in route)
    return "" if route is None else str(route)


STOP_TEXT = {"time": "the time limit", "memory": "the memory limit",
             "max_states": "the --max-states budget", "cancelled": "cancellation"}


def plan_to_text(plan: Plan) -> str:
    """A readable step table with the totals."""
    esc = printable  # ids, names and route labels come from the file: one line each, no escapes
    lines = [f"{plan.planner} plan for {esc(plan.target)} ({esc(plan.product)})"]
    header = f"{'#':>3}  {'action':<9} {'item':<18} {'union':<28} {'tool':<14} {'base':>8} {'servo':>8} {'change':>8}"
    lines.append(header)
    lines.append("-" * len(header))
    for i, s in enumerate(plan.steps, 1):
        union = ""
        if s.union is not None:
            sign = "->" if s.kind == "closure" else "--"
            union = f"{esc(s.union[0])} {sign} {esc(s.union[1])}" + (f" [{esc(route_text(s.route))}]" if s.route else "")
        lines.append(
            f"{i:>3}  {s.action:<9} {esc(s.item):<18} {union:<28} {esc(s.tool or '-'):<14} "
            f"{s.base_cost:>8.3f} {s.servo_cost:>8.3f} {s.tool_change_cost:>8.3f}"
        )
    lines.append("-" * len(header))
    lines.append(f"operations cost   {plan.operations_cost:.4f}  (servo {plan.servo_cost:.4f})")
    lines.append(f"tool change cost  {plan.tool_change_cost:.4f}")
    lines.append(f"total cost        {plan.total_cost:.4f}")
    lines.append(f"removal order     {' '.join(esc(x) for x in plan.removal_order)}")
    if plan.planner == "optimal":
        if plan.optimal:
            proof = "proven optimal"
        elif plan.lower_bound is not None:
            proof = f"not proven optimal, lower bound {plan.lower_bound:.4f}"
        else:
            proof = "not proven optimal"
        if plan.stopped_by is not None:
            proof += f" (stopped by {STOP_TEXT.get(plan.stopped_by, plan.stopped_by)})"
        lines.append(f"search            {proof}, {plan.states_expanded} states expanded, {plan.elapsed_s:.3f} s")
    if not plan.feasible:
        lines.append("NOT FEASIBLE:")
        lines.extend(f"  {esc(r)}" for r in plan.reasons)
    return "\n".join(lines)


# --- start states ---------------------------------------------------------------------------


class PlanStateError(ValueError):
    """A start state file that cannot be used; the message says where and what."""


def state_from_json(data, where: str = "state") -> PlanState:
    if not isinstance(data, dict):
        raise PlanStateError(f"{where}: expected a JSON object with extracted, removed, tool")
    fmt = data.get("format", STATE_FORMAT)
    if fmt != STATE_FORMAT:
        raise PlanStateError(f"{where}: format is {fmt!r}, expected {STATE_FORMAT!r}")
    unknown = set(data) - {"format", "extracted", "removed", "tool"}
    if unknown:
        raise PlanStateError(f"{where}: unknown keys {', '.join(printable(k) for k in sorted(unknown))}")
    lists = {}
    for key in ("extracted", "removed"):
        value = data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise PlanStateError(f"{where}: {key} must be a list of ids")
        lists[key] = frozenset(value)
    tool = data.get("tool")
    if tool is not None and not isinstance(tool, str):
        raise PlanStateError(f"{where}: tool must be a tool id or null")
    return PlanState(lists["extracted"], lists["removed"], tool)


MAX_STATE_BYTES = 16 * 1024 * 1024


def load_state(path) -> PlanState:
    """Read a state file; PlanStateError (never anything else) when it cannot be used:
    not a regular file, too large, not UTF-8, not JSON, nested or numbered absurdly."""
    try:
        raw = files.read_bytes(path, MAX_STATE_BYTES, "state file")
    except files.InputFileError as exc:
        raise PlanStateError(f"{path}: {exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PlanStateError(f"{path}: not a UTF-8 text file (byte {exc.start} cannot be read)") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanStateError(f"{path}:{exc.lineno}: not valid JSON: {exc.msg}") from None
    except RecursionError:
        raise PlanStateError(f"{path}: not a state file (the JSON is nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise PlanStateError(f"{path}: not a state file ({' '.join(str(exc).split())})") from None
    return state_from_json(data, where=str(path))


def save_state(state: PlanState, path, order=None) -> None:
    """Write a state file safely (``files.write_text``: atomic for a regular file)."""
    files.write_text(path, json.dumps(state_to_json(state, order), indent=2) + "\n")
