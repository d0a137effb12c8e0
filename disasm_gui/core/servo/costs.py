"""Servo costs for planning and the batch of every trajectory of a product (``disasm costs``).

``servo_cost_table(product)`` maps (item id, tool id) -> servo(X, t) (SPEC §3) for the pairs
planning can need; it is the one way servo costs enter planning. ``run_all(product)`` runs
every item with a pose × every tool. Both compute the missing trajectories together
(``servo.simulate``: vectorised across trajectories) and keep them in a ``TrajectoryCache``
keyed by a hash of exactly what a trajectory depends on: the item's pose and features, the
tool's standoff and yaw, the robot (its resolved URDF text, tip frame, home, hand-eye; or
the free camera's start), the camera intrinsics and the servo settings other than
``enabled`` and ``weight``. Editing a cost therefore recomputes nothing, and editing one
pose recomputes only that item's trajectories.

The SPEC §7 offenders of a trajectory (``compute_offenders``) are cached in the same
``TrajectoryCache`` per (trajectory key, obstacle key, T): the obstacle key hashes the
other item's shape and pose, so an edited pose recomputes the trajectories of that item
against every obstacle and every other trajectory against that item alone, nothing else.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Optional

from ..product.hierarchy import build_hierarchy
from ..product.model import Product
from ..product.moves import all_pairs, relevant_pairs
from . import offenders as geo
from .robot import RobotError
from . import servo as sv
from . import tasks

FORMAT = "disasm-costs/1"


class TrajectoryCache:
    """Trajectories (and loaded robots) by content hash. One per document; thread-safe."""

    def __init__(self):
        self._trajectories = {}
        self._robots = {}
        self._checks = {}  # (trajectory key, obstacle key, T) -> (Occlusion | None, Collision | None)
        self.checks_computed = 0  # (trajectory, obstacle) checks run, for tests and benchmarks
        self._lock = threading.Lock()

    def get(self, key: str):
        with self._lock:
            return self._trajectories.get(key)

    def put(self, key: str, traj) -> None:
        with self._lock:
            self._trajectories[key] = traj

    def __len__(self) -> int:
        with self._lock:
            return len(self._trajectories)

    def __contains__(self, key) -> bool:
        with self._lock:
            return key in self._trajectories

    def clear(self) -> None:
        with self._lock:
            self._trajectories.clear()
            self._robots.clear()
            self._checks.clear()

    def get_check(self, key):
        """The SPEC §7 result of one (trajectory, obstacle) pair, or None."""
        with self._lock:
            return self._checks.get(key)

    def put_checks(self, results: dict) -> None:
        with self._lock:
            self._checks.update(results)
            self.checks_computed += len(results)

    def robot(self, key: str, build):
        """The robot model stored under ``key``, built by ``build()`` the first time."""
        with self._lock:
            model = self._robots.get(key)
        if model is None:
            model = build()
            with self._lock:
                self._robots.setdefault(key, model)
                model = self._robots[key]
        return model


# --------------------------------------------------------------------------------------
# pairs and trajectories


def compute_trajectories(product: Product, pairs, state=None, cache: Optional[TrajectoryCache] = None,
                         deadline: Optional[float] = None) -> dict:
    """(item, tool) -> Trajectory for the given pairs (items with a pose), batched and cached.

    Raises tasks.ServoInputError for an unknown item or tool, an item without a pose, or a
    robot or camera that cannot be used. When ``state`` is cancelled, the pairs not computed
    are missing from the result. Past ``deadline`` (``time.monotonic()``) the trajectories
    still running stop with failure ``time_limit``; those are not cached (they depend on time).
    """
    pairs = list(dict.fromkeys(pairs))
    if not pairs:
        return {}
    setting = tasks.resolve_setting(product, robots=cache)
    items = tasks.items_by_id(product)
    tools = tasks.tools_by_id(product)
    out = {}
    todo = {}  # key -> (task, [pairs])
    for item_id, tool_id in pairs:
        item, tool = tasks.lookup(product, items, item_id, tool_id, tools)
        key = tasks.trajectory_key(setting, item, tool)
        hit = cache.get(key) if cache is not None else None
        if hit is not None:
            out[(item_id, tool_id)] = sv.relabel(hit, item_id, tool_id)
        elif key in todo:
            todo[key][1].append((item_id, tool_id))
        else:
            todo[key] = (tasks.make_task_for(setting, item, tool), [(item_id, tool_id)])
    if todo:
        keys = list(todo)
        results = sv.simulate([todo[k][0] for k in keys], state, deadline)
        for key, traj in zip(keys, results):
            if traj is None:
                continue  # cancelled
            if cache is not None and traj.failure != "time_limit":
                cache.put(key, traj)
            for item_id, tool_id in todo[key][1]:
                same = traj.item == item_id and traj.tool == tool_id
                out[(item_id, tool_id)] = traj if same else sv.relabel(traj, item_id, tool_id)
    return out


def servo_cost_table(product: Product, pairs=None, state=None, cache: Optional[TrajectoryCache] = None,
                     deadline: Optional[float] = None, cut_short: Optional[list] = None) -> dict:
    """(item id, tool id) -> servo(X, t) for planning (SPEC §3).

    0.0 when the servo is disabled or X has no pose, weight / C_r for a converged trajectory,
    math.inf when it fails (t cannot move X). ``pairs=None`` means every pair planning can
    need (``relevant_pairs``); pairs missing from the result mean 0.0. When ``state`` is
    cancelled the table holds only the pairs computed so far: check ``state.cancelled``.
    A trajectory stopped by ``deadline`` (``time.monotonic()``) has no C_r: its cost is
    math.inf, and its pair is appended to the list ``cut_short`` when one is given.
    """
    if pairs is None:
        pairs = relevant_pairs(product)
    pairs = list(dict.fromkeys(pairs))
    settings = product.servo
    if not settings.enabled:
        return {p: 0.0 for p in pairs}
    items = tasks.items_by_id(product)
    table = {}
    posed = []
    for item_id, tool_id in pairs:
        item = items.get(item_id)
        if item is None:
            raise tasks.ServoInputError(f"unknown item '{item_id}' (not a component, fastener or subassembly)")
        if item.pose is None:
            table[(item_id, tool_id)] = 0.0
        else:
            posed.append((item_id, tool_id))
    trajectories = compute_trajectories(product, posed, state, cache, deadline)
    for pair in posed:
        if pair in trajectories:
            table[pair] = sv.servo_cost(trajectories[pair], settings)
            if cut_short is not None and trajectories[pair].failure == "time_limit":
                cut_short.append(pair)
    return table


# --------------------------------------------------------------------------------------
# offenders (SPEC §7)


def compute_offenders(product: Product, trajectories: dict, cache: Optional[TrajectoryCache] = None,
                      state=None) -> dict:
    """(item, tool) -> [Offence] (obstacle file order) for computed trajectories.

    {} when the checks do not apply (``servo.geometry`` false or no shapes). Only the
    (trajectory, obstacle) pairs missing from ``cache`` are checked. When ``state`` is
    cancelled the trajectories not reached are missing from the result.
    """
    if not trajectories or not geo.geometry_applies(product):
        return {}
    setting = tasks.resolve_setting(product, robots=cache)
    robot = setting.robot
    try:
        if robot is not None and cache is not None:
            links = cache.robot("links:" + tasks._digest(setting.key["robot"]), lambda: geo.robot_link_shapes(robot))
        else:
            links = geo.robot_link_shapes(robot)
    except RobotError as exc:
        raise tasks.ServoInputError(str(exc)) from None
    try:
        obstacles = geo.product_obstacles(product, tasks.product_dir(product))
    except geo.ObstacleError as exc:
        raise tasks.ServoInputError(str(exc)) from None
    T = float(product.geometry.tolerance)
    items = tasks.items_by_id(product)
    hierarchy = build_hierarchy(product)
    tools = tasks.tools_by_id(product)
    out = {}
    todo = []  # (pair, trajectory key, traj, points, obstacles to check)
    per_item = {}  # item id -> (obstacles, their ids, world feature points)
    for (item_id, tool_id), traj in trajectories.items():
        item, tool = tasks.lookup(product, items, item_id, tool_id, tools)
        if item_id not in per_item:
            moving = geo.moving_ids(product, item_id, hierarchy)
            mine = [o for o in obstacles if o.id not in moving]
            per_item[item_id] = (mine, [o.id for o in mine], tasks.world_points(item))
        mine, ids, points = per_item[item_id]
        if cache is None:
            out[(item_id, tool_id)] = ({}, ids)
            todo.append(((item_id, tool_id), None, traj, points, mine))
            continue
        tkey = tasks.trajectory_key(setting, item, tool)
        checks = {}
        missing = []
        for o in mine:
            hit = cache.get_check((tkey, o.key, T))
            if hit is None:
                missing.append(o)
            else:
                checks[o.id] = hit
        out[(item_id, tool_id)] = (checks, ids)
        if missing:
            todo.append(((item_id, tool_id), tkey, traj, points, missing))
    samples = sum(len(b[2].camera_poses) for b in todo)
    compiled = None if geo.compiled_pays(samples, sum(len(o.parts) for o in obstacles)) else False
    for start in range(0, len(todo), 64):  # blocks: bounded memory, a cancel point between them
        if state is not None and state.cancelled:
            for pair, *_ in todo[start:]:
                out.pop(pair, None)
            break
        block = todo[start: start + 64]
        sweep = geo.sweep_of([b[2] for b in block], [b[3] for b in block], links, robot, compiled)
        results = geo.check_sweep(sweep, links, [b[4] for b in block], T)
        for (pair, tkey, _, _, missing), fresh in zip(block, results):
            out[pair][0].update(fresh)
            if cache is not None:
                cache.put_checks({(tkey, o.key, T): fresh[o.id] for o in missing})
    return {pair: geo.offences_from(checks, order) for pair, (checks, order) in out.items()}


def planning_tables(product: Product, pairs=None, state=None, cache: Optional[TrajectoryCache] = None,
                    deadline: Optional[float] = None, cut_short: Optional[list] = None) -> tuple:
    """(servo cost table, offenders table) for planning, from one batch of trajectories.

    The servo table is ``servo_cost_table``'s (``deadline``, ``cut_short`` as there); the
    offenders table maps (item, tool) -> {offender id: reason text} for the pairs that have
    offenders (SPEC §7), {} when the servo is off or the checks do not apply.
    """
    if cache is None:  # one batch of trajectories serves both tables
        cache = TrajectoryCache()
    table = servo_cost_table(product, pairs, state, cache, deadline, cut_short)
    if not product.servo.enabled or not geo.geometry_applies(product):
        return table, {}
    items = tasks.items_by_id(product)
    posed = [p for p in table if items[p[0]].pose is not None]
    trajectories = compute_trajectories(product, posed, state, cache, deadline)
    offences = compute_offenders(product, trajectories, cache, state)
    return table, {pair: geo.reasons(offs) for pair, offs in offences.items() if offs}


def run_one(product: Product, item_id: str, tool_id: str, cache: Optional[TrajectoryCache] = None,
            deadline: Optional[float] = None, state=None) -> tuple:
    """(Trajectory, servo cost, [Offence]) of one pair, for ``disasm servo``.

    Raises tasks.ServoInputError for an unknown item or tool or an item without a pose.
    """
    traj = compute_trajectories(product, [(item_id, tool_id)], state, cache, deadline).get((item_id, tool_id))
    if traj is None:  # cancelled
        return None, math.inf, []
    offences = compute_offenders(product, {(item_id, tool_id): traj}, cache).get((item_id, tool_id), [])
    return traj, sv.servo_cost(traj, product.servo), offences


def one_to_json(traj, cost, offences) -> dict:
    """The ``disasm-servo/1`` document with its SPEC §7 ``offenders``."""
    doc = sv.trajectory_to_json(traj, cost)
    doc["offenders"] = geo.offences_to_json(offences)
    return doc


def one_text(traj, cost, offences) -> str:
    return "\n".join([sv.summary_text(traj, cost)] + geo.offences_text(offences))


def planning_tables_for(product: Product, pairs_for, state=None, cache: Optional[TrajectoryCache] = None,
                        deadline: Optional[float] = None, cut_short: Optional[list] = None) -> tuple:
    """(servo table, offenders table) for the pairs ``pairs_for(offenders)`` names, grown
    until it names no new pair: offenders make more items relevant to a plan (planning's
    ``relevant_pairs(..., offenders=...)`` is the usual ``pairs_for``; it stays in planning,
    which this package does not import)."""
    if cache is None:
        cache = TrajectoryCache()
    pairs = list(dict.fromkeys(pairs_for(None)))
    while True:
        table, offenders = planning_tables(product, pairs, state, cache, deadline, cut_short)
        if state is not None and state.cancelled:
            return table, offenders
        known = set(pairs)
        more = [p for p in pairs_for(offenders or None) if p not in known]
        if not more:
            return table, offenders
        pairs.extend(dict.fromkeys(more))


# --------------------------------------------------------------------------------------
# the batch of every trajectory


@dataclass
class CostsRun:
    trajectories: list  # Trajectory, in all_pairs order (only those computed when cancelled)
    total_steps: int
    elapsed_s: float
    cancelled: bool = False
    costs: dict = field(default_factory=dict)  # (item, tool) -> servo cost
    offenders: dict = field(default_factory=dict)  # (item, tool) -> [Offence] (SPEC §7)
    geometry_s: float = 0.0  # wall time of the SPEC §7 checks (included in elapsed_s)


def run_all(product: Product, state=None, cache: Optional[TrajectoryCache] = None,
            deadline: Optional[float] = None) -> CostsRun:
    """Every item with a pose × every tool, vectorised; for ``disasm costs``. Past ``deadline``
    (``time.monotonic()``) the trajectories still running stop with failure ``time_limit``."""
    start = time.perf_counter()
    pairs = all_pairs(product)
    trajectories = compute_trajectories(product, pairs, state, cache, deadline)
    checks_start = time.perf_counter()
    offenders = compute_offenders(product, trajectories, cache, state)
    end = time.perf_counter()
    ordered = [trajectories[p] for p in pairs if p in trajectories]
    costs = {(t.item, t.tool): sv.servo_cost(t, product.servo) for t in ordered}
    return CostsRun(
        trajectories=ordered,
        total_steps=sum(t.iterations for t in ordered),
        elapsed_s=end - start,
        cancelled=len(ordered) < len(pairs) or bool(state is not None and state.cancelled),
        costs=costs,
        offenders=offenders,
        geometry_s=end - checks_start,
    )


def costs_to_json(run: CostsRun) -> dict:
    """The ``disasm-costs/1`` document of SPEC §5."""
    return {
        "format": FORMAT,
        "trajectories": [
            {
                "item": t.item,
                "tool": t.tool,
                "converged": bool(t.converged),
                "failure": t.failure,
                "iterations": int(t.iterations),
                "c_r": sv._num(t.c_r),
                "servo_cost": sv._num(run.costs.get((t.item, t.tool))),
                "offenders": geo.offences_to_json(run.offenders.get((t.item, t.tool), [])),
            }
            for t in run.trajectories
        ],
        "total_steps": int(run.total_steps),
        "elapsed_s": float(run.elapsed_s),
        "geometry_s": float(run.geometry_s),
    }


def costs_text(run: CostsRun) -> str:
    """A human table of a costs run."""
    lines = [f"{'item':<20} {'tool':<14} {'result':<16} {'steps':>6} {'C_r':>10} {'servo cost':>11}"
             + ("  offenders" if run.offenders else "")]
    for t in run.trajectories:
        offs = run.offenders.get((t.item, t.tool), [])
        cost = run.costs.get((t.item, t.tool), math.inf)
        result = "converged" if t.converged else t.failure
        c_r = f"{t.c_r:.5g}" if t.c_r is not None else "-"
        lines.append(
            f"{t.item:<20} {t.tool:<14} {result:<16} {t.iterations:>6} {c_r:>10} "
            + (f"{cost:>11.5g}" if math.isfinite(cost) else f"{'inf':>11}")
            + (("  " + ", ".join(o.item for o in offs)) if offs else "")
        )
    n_ok = sum(1 for t in run.trajectories if t.converged)
    short = sv.cut_short(run.trajectories)
    if short:
        lines.append(f"{len(short)} trajectories cut short by the time limit (cost inf): "
                     + ", ".join(f"{t.item}/{t.tool}" for t in short))
    servo_s = run.elapsed_s - run.geometry_s
    rate = run.total_steps / servo_s if servo_s > 0 else float("nan")
    lines.append(
        f"{len(run.trajectories)} trajectories, {n_ok} converged, {run.total_steps} control steps "
        f"in {servo_s:.3f} s ({rate:,.0f} steps/s)" + (" — cancelled" if run.cancelled else "")
    )
    if run.offenders:
        n_off = sum(1 for offs in run.offenders.values() if offs)
        lines.append(f"occlusion and collision checks (SPEC §7): {run.geometry_s:.3f} s, "
                     f"{n_off} trajectories with offenders")
    return "\n".join(lines)
