"""The arm check of loading, without Pinocchio where it is not needed.

``robot_problems`` is what ``core.loading`` runs on every product: the problems only the
arm shows (a tip frame the URDF lacks, a home of the wrong length, a URDF that cannot be
used, a joint with a zero axis). For the bundled robots (``ur5``, ``panda``), whose URDFs
are known to load, the frames and joints are read from the XML here, in the order
Pinocchio gives them (tests/test_robot.py compares the two), so ``disasm validate`` need not
import Pinocchio; any other URDF goes through Pinocchio (``robot.robot_problems``).
"""

from __future__ import annotations

import math
from pathlib import Path

from ..product import paths
from ..product.model import FREE_CAMERA
from ..product.problems import Problem

MOVABLE = ("revolute", "prismatic")
AXIS_JOINTS = ("revolute", "prismatic", "continuous")


class UrdfError(ValueError):
    """XML that is not a URDF this check can read."""


def parse_urdf(text: str):
    """(frame names in Pinocchio's order without 'universe', joints [(name, type, axis)]).

    Pinocchio names a frame after the root link, then walks the tree depth first: each
    joint (fixed ones too) and then its child link, a link's joints in name order (urdfdom's)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError(f"not valid XML ({exc})") from None
    if root.tag != "robot":
        raise UrdfError("the XML root is not <robot>")
    links = [link.get("name") for link in root.findall("link")]
    joints = []
    children = {}
    child_links = set()
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise UrdfError(f"joint '{j.get('name')}' lacks a parent or a child")
        axis_el = j.find("axis")
        text_axis = axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0"
        try:
            axis = tuple(float(v) for v in text_axis.split())
        except ValueError:
            raise UrdfError(f"joint '{j.get('name')}' has an axis that is not three numbers") from None
        joints.append((j.get("name"), j.get("type"), axis))
        children.setdefault(parent.get("link"), []).append((j.get("name"), child.get("link")))
        child_links.add(child.get("link"))
    roots = [name for name in links if name not in child_links]
    if len(roots) != 1:
        raise UrdfError("the URDF has no single root link")
    frames = [roots[0]]

    def walk(link):
        # urdfdom keeps joints in a map by name: a link's child joints come in name order
        for joint_name, child in sorted(children.get(link, ())):
            frames.append(joint_name)
            frames.append(child)
            walk(child)

    walk(roots[0])
    return frames, joints


def zero_axis_problem(text: str):
    """The message for a revolute/prismatic/continuous joint whose axis is zero or not
    three finite numbers (Pinocchio would accept it and give NaN kinematics), or None."""
    try:
        _, joints = parse_urdf(text)
    except UrdfError:
        return None  # Pinocchio's own message says what is wrong
    for name, jtype, axis in joints:
        if jtype not in AXIS_JOINTS:
            continue
        if len(axis) != 3 or not all(math.isfinite(v) for v in axis):
            return f"joint '{name}' has an axis that is not three finite numbers"
        if math.sqrt(sum(v * v for v in axis)) < 1e-9:
            return f"joint '{name}' has a zero axis (its xyz must give a direction)"
    return None


def robot_problems(product, base_dir=None) -> list:
    """The arm's problems as located problems (see the module docstring)."""
    robot = product.robot
    if robot.type == FREE_CAMERA:
        return []
    path = paths.find_urdf(robot.urdf, base_dir)
    bundled = path is not None and Path(path).parent == paths.robots_dir()
    if not bundled:
        from .robot import robot_problems as full_check

        return full_check(product, base_dir)
    text = Path(path).read_text(encoding="utf-8")
    frames, joints = parse_urdf(text)
    if any(jtype not in MOVABLE + ("fixed",) for _, jtype, _ in joints) or zero_axis_problem(text):
        from .robot import robot_problems as full_check

        return full_check(product, base_dir)
    where = str(path)
    problems = []
    if robot.tip_frame not in frames:
        problems.append(Problem(f"'{robot.tip_frame}' is not a frame of {where} (frames: {', '.join(frames)})",
                                "robot.tip_frame"))
        return problems
    n = sum(1 for _, jtype, _ in joints if jtype in MOVABLE)
    if len(robot.home) != n:
        problems.append(Problem(f"{len(robot.home)} values for a robot with {n} joints ({where})", "robot.home"))
    elif not all(math.isfinite(v) for v in robot.home):
        problems.append(Problem("values must be finite", "robot.home"))
    return problems
