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
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Optional

from . import servo as sv
from .hierarchy import build_hierarchy
from .model import FREE_CAMERA, Product
from .robot import RobotError, RobotModel, build_robot, resolve_urdf

FORMAT = "disasm-costs/1"


class TrajectoryCache:
    """Trajectories (and loaded robots) by content hash. One per document; thread-safe."""

    def __init__(self):
        self._trajectories = {}
        self._robots = {}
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
# what a trajectory depends on


@dataclass
class _Setting:
    """The product-wide inputs of every trajectory, resolved once per call."""

    robot: Optional[RobotModel]
    camera: object
    key: dict  # the product-wide part of the cache key


def _pose_key(pose):
    return None if pose is None else [[float(a) for a in pose.xyz], [float(a) for a in pose.rpy]]


def _setting(product: Product, cache: Optional[TrajectoryCache]) -> _Setting:
    r = product.robot
    s = product.servo
    c = sv.resolve_camera(product)
    key = {
        "camera": [float(c.fx), float(c.fy), float(c.cx), float(c.cy), int(c.width), int(c.height)],
        "servo": [float(s.gain), float(s.dt), int(s.max_iterations), float(s.tolerance),
                  str(s.interaction), float(s.k_r), float(s.k_v)],
    }
    sv.check_settings(s)
    if r.type == FREE_CAMERA:
        key["robot"] = ["free_camera", _pose_key(r.start)]
        return _Setting(robot=None, camera=c, key=key)
    try:
        path = resolve_urdf(r.urdf, sv.product_dir(product))
        text = path.read_text(encoding="utf-8")
    except RobotError as exc:
        raise sv.ServoInputError(str(exc))
    except (OSError, UnicodeDecodeError) as exc:
        raise sv.ServoInputError(f"robot.urdf: cannot read {r.urdf}: {exc}")
    robot_key = [
        "arm",
        hashlib.sha256(text.encode("utf-8")).hexdigest(),
        str(r.tip_frame),
        [float(a) for a in r.home],
        _pose_key(r.hand_eye),
    ]
    key["robot"] = robot_key

    def build():
        try:
            return build_robot(text, r, name=r.urdf, urdf_path=str(path))
        except RobotError as exc:
            raise sv.ServoInputError(str(exc))

    model = cache.robot(_digest(robot_key), build) if cache is not None else build()
    return _Setting(robot=model, camera=c, key=key)


def trajectory_key(setting: _Setting, item, tool) -> str:
    """The cache key of moving ``item`` with ``tool`` (ids excluded: they change no number)."""
    key = dict(setting.key)
    key["item"] = [_pose_key(item.pose), item.feature_points().tolist()]
    key["tool"] = [float(tool.standoff), float(tool.yaw)]
    return _digest(key)


def _digest(obj) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------------------
# pairs and trajectories


def relevant_pairs(product: Product) -> list:
    """Every (item, tool) planning can need a servo cost for (file order).

    (f, t) for each fastener f with a pose and t in costs(f); (X, t) for each component or
    subassembly X with a pose and each tool t in the costs of a union with exactly one end in
    inside(X). Items without a pose are left out (their servo cost is 0).
    """
    h = build_hierarchy(product)
    tools = product.tool_ids()
    pairs = []
    for group in (product.components, product.fasteners, product.subassemblies):
        for x in group:
            if x.pose is None:
                continue
            if group is product.fasteners:
                usable = set(x.costs)
            else:
                inside = set(h.inside(x.id))
                usable = set()
                for u in product.unions:
                    if (u.a in inside) != (u.b in inside):
                        usable.update(u.costs)
            pairs.extend((x.id, t) for t in tools if t in usable)
    return pairs


def all_pairs(product: Product) -> list:
    """Every item with a pose (components, fasteners, subassemblies, file order) × every tool."""
    pairs = []
    for group in (product.components, product.fasteners, product.subassemblies):
        for x in group:
            if x.pose is not None:
                pairs.extend((x.id, t.id) for t in product.tools)
    return pairs


def compute_trajectories(product: Product, pairs, state=None, cache: Optional[TrajectoryCache] = None) -> dict:
    """(item, tool) -> Trajectory for the given pairs (items with a pose), batched and cached.

    Raises servo.ServoInputError for an unknown item or tool, an item without a pose, or a
    robot or camera that cannot be used. When ``state`` is cancelled, the pairs not computed
    are missing from the result.
    """
    pairs = list(dict.fromkeys(pairs))
    if not pairs:
        return {}
    setting = _setting(product, cache)
    out = {}
    todo = {}  # key -> (task, [pairs])
    for item_id, tool_id in pairs:
        item = _item(product, item_id)
        tool = product.tool(tool_id) if tool_id in product.tool_ids() else None
        if tool is None:
            raise sv.ServoInputError(f"unknown tool '{tool_id}'")
        if item.pose is None:
            raise sv.ServoInputError(f"item '{item_id}' has no pose; a servo trajectory needs one")
        key = trajectory_key(setting, item, tool)
        hit = cache.get(key) if cache is not None else None
        if hit is not None:
            out[(item_id, tool_id)] = sv.relabel(hit, item_id, tool_id)
        elif key in todo:
            todo[key][1].append((item_id, tool_id))
        else:
            task = sv.make_task(product, item_id, tool_id, robot=setting.robot, camera=setting.camera)
            todo[key] = (task, [(item_id, tool_id)])
    if todo:
        keys = list(todo)
        results = sv.simulate([todo[k][0] for k in keys], state)
        for key, traj in zip(keys, results):
            if traj is None:
                continue  # cancelled
            if cache is not None:
                cache.put(key, traj)
            for item_id, tool_id in todo[key][1]:
                out[(item_id, tool_id)] = sv.relabel(traj, item_id, tool_id)
    return out


def _item(product: Product, item_id: str):
    for group in (product.components, product.fasteners, product.subassemblies):
        for x in group:
            if x.id == item_id:
                return x
    raise sv.ServoInputError(f"unknown item '{item_id}' (not a component, fastener or subassembly)")


def servo_cost_table(product: Product, pairs=None, state=None, cache: Optional[TrajectoryCache] = None) -> dict:
    """(item id, tool id) -> servo(X, t) for planning (SPEC §3).

    0.0 when the servo is disabled or X has no pose, weight / C_r for a converged trajectory,
    math.inf when it fails (t cannot move X). ``pairs=None`` means every pair planning can
    need (``relevant_pairs``); pairs missing from the result mean 0.0. When ``state`` is
    cancelled the table holds only the pairs computed so far: check ``state.cancelled``.
    """
    if pairs is None:
        pairs = relevant_pairs(product)
    pairs = list(dict.fromkeys(pairs))
    settings = product.servo
    if not settings.enabled:
        return {p: 0.0 for p in pairs}
    table = {}
    posed = []
    for item_id, tool_id in pairs:
        if _item(product, item_id).pose is None:
            table[(item_id, tool_id)] = 0.0
        else:
            posed.append((item_id, tool_id))
    trajectories = compute_trajectories(product, posed, state, cache)
    for pair in posed:
        if pair in trajectories:
            table[pair] = sv.servo_cost(trajectories[pair], settings)
    return table


# --------------------------------------------------------------------------------------
# the batch of every trajectory


@dataclass
class CostsRun:
    trajectories: list  # Trajectory, in all_pairs order (only those computed when cancelled)
    total_steps: int
    elapsed_s: float
    cancelled: bool = False
    costs: dict = field(default_factory=dict)  # (item, tool) -> servo cost


def run_all(product: Product, state=None, cache: Optional[TrajectoryCache] = None) -> CostsRun:
    """Every item with a pose × every tool, vectorised; for ``disasm costs``."""
    start = time.perf_counter()
    pairs = all_pairs(product)
    trajectories = compute_trajectories(product, pairs, state, cache)
    elapsed = time.perf_counter() - start
    ordered = [trajectories[p] for p in pairs if p in trajectories]
    costs = {(t.item, t.tool): sv.servo_cost(t, product.servo) for t in ordered}
    return CostsRun(
        trajectories=ordered,
        total_steps=sum(t.iterations for t in ordered),
        elapsed_s=elapsed,
        cancelled=len(ordered) < len(pairs),
        costs=costs,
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
            }
            for t in run.trajectories
        ],
        "total_steps": int(run.total_steps),
        "elapsed_s": float(run.elapsed_s),
    }


def costs_text(run: CostsRun) -> str:
    """A human table of a costs run."""
    lines = [f"{'item':<20} {'tool':<14} {'result':<16} {'steps':>6} {'C_r':>10} {'servo cost':>11}"]
    for t in run.trajectories:
        cost = run.costs.get((t.item, t.tool), math.inf)
        result = "converged" if t.converged else t.failure
        c_r = f"{t.c_r:.5g}" if t.c_r is not None else "-"
        lines.append(
            f"{t.item:<20} {t.tool:<14} {result:<16} {t.iterations:>6} {c_r:>10} "
            + (f"{cost:>11.5g}" if math.isfinite(cost) else f"{'inf':>11}")
        )
    n_ok = sum(1 for t in run.trajectories if t.converged)
    rate = run.total_steps / run.elapsed_s if run.elapsed_s > 0 else float("nan")
    lines.append(
        f"{len(run.trajectories)} trajectories, {n_ok} converged, {run.total_steps} control steps "
        f"in {run.elapsed_s:.3f} s ({rate:,.0f} steps/s)" + (" — cancelled" if run.cancelled else "")
    )
    return "\n".join(lines)
