"""From a product to servo tasks: the one place that resolves what a trajectory depends on.

The walk is product → ``resolve_setting`` (camera, robot, servo settings, the product-wide
part of the cache key, once per call) → ``items_by_id`` → ``lookup`` (item and tool, checked)
→ ``make_task_for`` (goal pose, feature points in the world, start) and ``trajectory_key``.
``servo.simulate`` runs the tasks; ``costs`` batches, caches and tabulates them. Owns:
ServoTask, ServoInputError, goal_pose. Imports the product package and the robot and
camera models of this package, nothing else.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..product.model import FREE_CAMERA, INTERACTION_MODES, Camera, Product, ServoSettings
from . import camera as cam
from .robot import RobotError, RobotModel, build_robot, resolve_urdf


class ServoInputError(Exception):
    """Bad input for a servo run (unknown item or tool, no pose, unusable robot or camera)."""


def goal_pose(item_pose: np.ndarray, standoff: float, yaw: float) -> np.ndarray:
    """wMc* = wMx · Tz(standoff) · Rx(π) · Rz(yaw).

    Tz(standoff) · Rx(π) · Rz(yaw) is written out (its entries are c, ±s, ±1, 0 and standoff,
    exactly what the three products give), so one matrix product remains."""
    c, s = math.cos(yaw), math.sin(yaw)
    offset = np.array([[c, -s, 0.0, 0.0], [-s, -c, 0.0, 0.0], [0.0, 0.0, -1.0, standoff], [0.0, 0.0, 0.0, 1.0]])
    return np.asarray(item_pose, dtype=float) @ offset


@dataclass
class ServoTask:
    """Everything one trajectory depends on, resolved."""

    item: str
    tool: str
    points_w: np.ndarray  # (N, 3) feature points in the world frame
    goal: np.ndarray  # 4×4 wMc*
    camera: Camera
    settings: ServoSettings
    robot: Optional[RobotModel] = None  # None: free-flying camera
    start: Optional[np.ndarray] = None  # arm: q0 (n,); free camera: wMc0 4×4; None: no start


@dataclass
class Setting:
    """The product-wide inputs of every trajectory, resolved once per call."""

    robot: Optional[RobotModel]  # None: free camera
    camera: Camera
    settings: ServoSettings
    start: Optional[np.ndarray]  # arm: q0; free camera: wMc0; None: no start
    key: dict  # the product-wide part of the cache key
    key_text: str = ""  # ``key`` as canonical JSON, encoded once (trajectory_key adds to it)

    def __post_init__(self):
        self.key_text = json.dumps(self.key, sort_keys=True, separators=(",", ":"), allow_nan=True)


def product_dir(product: Product) -> Optional[Path]:
    """The folder relative paths of the product (URDF, calibration) are taken from."""
    return Path(product.source).resolve().parent if product.source else None


def resolve_camera(product: Product) -> Camera:
    """The product's camera, checked (a calibration file was read into it when loading)."""
    camera = product.camera
    problems = cam.check_camera(camera)
    if problems:
        raise ServoInputError("; ".join(problems))
    return camera


def check_settings(settings: ServoSettings) -> None:
    if settings.interaction not in INTERACTION_MODES:
        raise ServoInputError(
            f"servo.interaction: '{settings.interaction}' is not one of {', '.join(INTERACTION_MODES)}"
        )
    for name in ("gain", "dt", "tolerance", "k_r", "k_v", "weight"):
        value = getattr(settings, name)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ServoInputError(f"servo.{name} must be a finite number")
    if not isinstance(settings.max_iterations, int) or settings.max_iterations < 0:
        raise ServoInputError("servo.max_iterations must be an integer >= 0")


def _pose_key(pose):
    return None if pose is None else [[float(a) for a in pose.xyz], [float(a) for a in pose.rpy]]


def _digest(obj) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def resolve_setting(product: Product, robots=None, robot: Optional[RobotModel] = None,
                    camera: Optional[Camera] = None) -> Setting:
    """Camera, robot, settings and the product-wide cache key of the product's trajectories.

    ``robots``: a store with ``robot(key, build)`` (the TrajectoryCache) so a loaded arm is
    shared; ``robot``/``camera`` given by the caller are used as they are.
    Raises ServoInputError when the camera, the settings or the robot cannot be used.
    """
    r = product.robot
    s = product.servo
    c = camera if camera is not None else resolve_camera(product)
    check_settings(s)
    key = {
        "camera": [float(c.fx), float(c.fy), float(c.cx), float(c.cy), int(c.width), int(c.height)],
        "servo": [float(s.gain), float(s.dt), int(s.max_iterations), float(s.tolerance),
                  str(s.interaction), float(s.k_r), float(s.k_v)],
    }
    if r.type == FREE_CAMERA:
        key["robot"] = ["free_camera", _pose_key(r.start)]
        start = r.start.matrix() if r.start is not None else None
        return Setting(robot=None, camera=c, settings=s, start=start, key=key)
    try:
        path = resolve_urdf(r.urdf, product_dir(product))
        text = path.read_text(encoding="utf-8")
    except RobotError as exc:
        raise ServoInputError(str(exc))
    except (OSError, UnicodeDecodeError) as exc:
        raise ServoInputError(f"robot.urdf: cannot read {r.urdf}: {exc}")
    robot_key = [
        "arm",
        hashlib.sha256(text.encode("utf-8")).hexdigest(),
        str(r.tip_frame),
        [float(a) for a in r.home],
        _pose_key(r.hand_eye),
    ]
    key["robot"] = robot_key
    if robot is None:
        def build():
            try:
                return build_robot(text, r, name=r.urdf, urdf_path=str(path))
            except RobotError as exc:
                raise ServoInputError(str(exc))

        robot = robots.robot(_digest(robot_key), build) if robots is not None else build()
    return Setting(robot=robot, camera=c, settings=s, start=np.array(robot.home, dtype=float), key=key)


def resolve_robot(product: Product) -> Optional[RobotModel]:
    """The product's arm loaded with Pinocchio, or None for a free camera."""
    return resolve_setting(product).robot


def items_by_id(product: Product) -> dict:
    """id -> component, fastener or subassembly (one pass over the item lists)."""
    return {x.id: x for group in (product.components, product.fasteners, product.subassemblies) for x in group}


def tools_by_id(product: Product) -> dict:
    """id -> tool (the first of a repeated id, as a scan would find it)."""
    out = {}
    for t in product.tools:
        out.setdefault(t.id, t)
    return out


def lookup(product: Product, items: dict, item_id: str, tool_id: str, tools: Optional[dict] = None) -> tuple:
    """(item, tool) for a servo run, checked: known ids and an item with a pose."""
    item = items.get(item_id)
    if item is None:
        raise ServoInputError(f"unknown item '{item_id}' (not a component, fastener or subassembly)")
    if tools is None:
        tools = tools_by_id(product)
    tool = tools.get(tool_id)
    if tool is None:
        raise ServoInputError(f"unknown tool '{tool_id}'")
    if item.pose is None:
        raise ServoInputError(f"item '{item_id}' has no pose; a servo trajectory needs one")
    return item, tool


def trajectory_key(setting: Setting, item, tool) -> str:
    """The cache key of moving ``item`` with ``tool`` (ids excluded: they change no number):
    a hash of the setting's key, the item's pose and feature points, the tool's standoff and yaw."""
    part = [_pose_key(item.pose), item.feature_points().tolist(), float(tool.standoff), float(tool.yaw)]
    text = setting.key_text + json.dumps(part, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def world_points(item, wMx: Optional[np.ndarray] = None) -> np.ndarray:
    """The feature points (N, 3) of ``item`` (with a pose) in the world frame."""
    if wMx is None:
        wMx = item.pose.matrix()
    points = item.feature_points()
    if points.shape[0] == 0:
        raise ServoInputError(f"item '{item.id}' has no feature points")
    return points @ wMx[:3, :3].T + wMx[:3, 3]


def make_task_for(setting: Setting, item, tool) -> ServoTask:
    """The servo problem of moving ``item`` (with a pose) with ``tool`` under ``setting``."""
    wMx = item.pose.matrix()
    return ServoTask(
        item=item.id,
        tool=tool.id,
        points_w=world_points(item, wMx),
        goal=goal_pose(wMx, float(tool.standoff), float(tool.yaw)),
        camera=setting.camera,
        settings=setting.settings,
        robot=setting.robot,
        start=setting.start,
    )


def make_task(
    product: Product,
    item_id: str,
    tool_id: str,
    robot: Optional[RobotModel] = None,
    camera: Optional[Camera] = None,
) -> ServoTask:
    """The servo problem of moving item_id with tool_id (robot and camera resolved if not given)."""
    item, tool = lookup(product, items_by_id(product), item_id, tool_id)
    return make_task_for(resolve_setting(product, robot=robot, camera=camera), item, tool)
