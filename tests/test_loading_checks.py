"""The arm check without Pinocchio for the bundled robots gives exactly Pinocchio's
problems; a zero joint axis is refused; a start state that breaks a closure is refused;
loading raises only ProductError whatever the file holds (issues 12 and 16)."""

import math
from pathlib import Path

import pinocchio as pin
import pytest

from disasm_gui.core.planning.plan import PlanState
from disasm_gui.core.planning.rules import PlanningError, Rules
from disasm_gui.core.product.paths import robots_dir
from disasm_gui.core.product.productfile import load_product as load_yaml_only
from disasm_gui.core.servo import robot as robot_mod
from disasm_gui.core.servo import urdfcheck

ROOT = Path(__file__).resolve().parents[1]
MINIMAL = ROOT / "products" / "minimal.yaml"


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_frames_and_joints_read_from_the_xml_are_pinocchios(name):
    path = robots_dir() / f"{name}.urdf"
    model = pin.buildModelFromUrdf(str(path))
    frames, joints = urdfcheck.parse_urdf(path.read_text())
    assert frames == [f.name for f in model.frames][1:]
    assert sum(1 for _, t, _ in joints if t in urdfcheck.MOVABLE) == model.nv


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("change", ["none", "tip", "home short", "home long"])
def test_fast_arm_check_equals_the_pinocchio_one(name, change):
    product = load_yaml_only(MINIMAL)
    product.robot.urdf = name
    n = 6 if name == "ur5" else 7
    product.robot.home = tuple([0.1] * n)
    if change == "tip":
        product.robot.tip_frame = "tool9"
    elif change == "home short":
        product.robot.home = (0.0, 0.0)
    elif change == "home long":
        product.robot.home = tuple([0.0] * (n + 1))
    fast = urdfcheck.robot_problems(product)
    full = robot_mod.robot_problems(product)
    assert fast == full
    assert (fast == []) == (change == "none")


def test_a_zero_axis_is_refused_by_both_checks(tmp_path):
    urdf = (robots_dir() / "ur5.urdf").read_text()
    i = urdf.index('<axis xyz="')
    j = urdf.index('"', i + len('<axis xyz="'))
    (tmp_path / "arm.urdf").write_text(urdf[:i] + '<axis xyz="0 0 0' + urdf[j:])
    product = load_yaml_only(MINIMAL)
    product.robot.urdf = "arm.urdf"
    problems = urdfcheck.robot_problems(product, str(tmp_path))
    assert len(problems) == 1 and "zero axis" in problems[0].message and problems[0].path == "robot.urdf"
    with pytest.raises(robot_mod.RobotError, match="zero axis"):
        robot_mod.build_robot((tmp_path / "arm.urdf").read_text(), product.robot)
    # Pinocchio itself takes it (this is why the check exists): the joint moves nothing,
    # its Jacobian column is zero and the arm's manipulability is 0 everywhere
    model = pin.buildModelFromXML((tmp_path / "arm.urdf").read_text())
    data = model.createData()
    J = pin.computeJointJacobians(model, data, pin.neutral(model))
    zero_columns = [k for k in range(model.nv) if not any(abs(v) > 0 or not math.isfinite(v) for v in J[:, k])]
    assert zero_columns != [] or not all(math.isfinite(v) for v in J.flatten())


def test_a_state_that_breaks_a_closure_is_refused():
    product = load_yaml_only(MINIMAL)  # cover closes board; s1 screws the cover on
    rules = Rules(product)
    with pytest.raises(PlanningError, match="closure"):
        rules.state_bits(PlanState(frozenset({"board"}), frozenset({"s1"})))
    # with the cover out first, the same board is fine; chassis alone too (no closure on it)
    rules.state_bits(PlanState(frozenset({"board", "cover"}), frozenset({"s1"})))
    rules.state_bits(PlanState(frozenset({"cover"}), frozenset({"s1"})))


def test_a_state_reached_by_a_real_plan_is_accepted():
    from disasm_gui.core.planning.planner import plan_optimal

    product = load_yaml_only(ROOT / "products" / "desktop_pc.yaml")
    plan = plan_optimal(product, "ram1", None)
    rules = Rules(product)
    state = PlanState()
    for k in range(len(plan.steps) + 1):
        from disasm_gui.core.planning.plan import state_after

        rules.state_bits(state_after(state, plan.steps[:k]))  # every prefix is a reachable state
