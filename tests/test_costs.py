"""Servo costs for planning, the batch of every trajectory, the trajectory cache, the CLI."""

import json
import shutil
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import jsonschema
import pytest

from disasm_gui.core.servo import costs
from disasm_gui.core.product import moves
from disasm_gui.core.servo import servo as sv
from disasm_gui.core.servo import tasks as servo_tasks
from disasm_gui.core.product.model import Component, Fastener, Pose, Product, Subassembly, Tool, Union
from disasm_gui.core.loading import load_product
from disasm_gui.core.progress import TaskState

ROOT = Path(__file__).resolve().parents[1]
PC = ROOT / "products" / "desktop_pc.yaml"
PUMP = ROOT / "products" / "gear_pump.yaml"
Y = -math.pi / 2  # the bundled products' item yaw (camera axes as at the UR5 home)


def disasm(*args):
    return subprocess.run([sys.executable, "-m", "disasm_gui.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True)


@pytest.fixture(scope="module")
def pc():
    return load_product(PC)


def _small():
    """a and b (posed) in subassembly m with fastener f; c without a pose; three tools."""
    return Product(
        name="small",
        tools=[Tool("t1"), Tool("t2", standoff=0.25), Tool("t3", standoff=0.28, yaw=0.1)],
        components=[
            Component("a", pose=Pose((0.49, 0.11, 0.10), (0, 0, Y))),
            Component("b", pose=Pose((0.47, 0.09, 0.08), (0, 0, Y))),
            Component("c"),
        ],
        fasteners=[Fastener("f", fastens=["a", "b"], costs={"t3": 1.0, "t1": 2.0},
                            pose=Pose((0.50, 0.12, 0.10), (0, 0, Y)))],
        subassemblies=[Subassembly("m", members=["a", "b", "f"], pose=Pose((0.48, 0.10, 0.09), (0, 0, Y)))],
        unions=[
            Union(("a", "b"), costs={"t2": 1.0}),
            Union(("b", "c"), costs={"t1": 0.5}),
            Union(("a", "c"), kind="closure", costs={"t3": 0.2}),
        ],
    )


def test_relevant_pairs_by_hand():
    p = _small()
    # a: unions a–b (t2) and a→c (t3) have one end in {a}; b: a–b (t2), b–c (t1);
    # f: its own costs, tools in file order; m = {a, b}: b–c (t1), a→c (t3) (a–b is inside m)
    assert moves.relevant_pairs(p) == [
        ("a", "t2"), ("a", "t3"), ("b", "t1"), ("b", "t2"),
        ("f", "t1"), ("f", "t3"),
        ("m", "t1"), ("m", "t3"),
    ]
    assert moves.all_pairs(p) == [(x, t) for x in ("a", "b", "f", "m") for t in ("t1", "t2", "t3")]


def test_table_values_are_weight_over_c_r():
    p = _small()
    p.servo = replace(p.servo, weight=2.5)
    table = costs.servo_cost_table(p)
    assert set(table) == set(moves.relevant_pairs(p))
    for (item, tool), value in table.items():
        traj = sv.run_servo(servo_tasks.make_task(p, item, tool))
        assert traj.converged
        assert value == pytest.approx(2.5 / traj.c_r, rel=1e-12)


def test_table_zero_without_pose_or_when_disabled_inf_when_failing():
    p = _small()
    assert costs.servo_cost_table(p, pairs=[("c", "t1")]) == {("c", "t1"): 0.0}
    off = replace(p, servo=replace(p.servo, enabled=False))
    assert costs.servo_cost_table(off) == {pair: 0.0 for pair in moves.relevant_pairs(p)}
    far = _small()
    far.components[0].pose = Pose((0.49, 0.6, 0.10), (0, 0, Y))  # out of the home camera's view
    table = costs.servo_cost_table(far, pairs=[("a", "t2"), ("b", "t2")])
    assert table[("a", "t2")] == math.inf and math.isfinite(table[("b", "t2")])


def test_unknown_pair_is_an_input_error():
    with pytest.raises(servo_tasks.ServoInputError, match="unknown tool 'hammer'"):
        costs.servo_cost_table(_small(), pairs=[("a", "hammer")])
    with pytest.raises(servo_tasks.ServoInputError, match="unknown item 'zz'"):
        costs.servo_cost_table(_small(), pairs=[("zz", "t1")])


class _Counter:
    """Counts the trajectories actually simulated."""

    def __init__(self, monkeypatch):
        self.n = 0
        real = sv.simulate

        def counting(tasks, state=None, deadline=None):
            self.n += len(tasks)
            return real(tasks, state, deadline)

        monkeypatch.setattr(sv, "simulate", counting)


def test_cache_editing_a_cost_recomputes_nothing(monkeypatch):
    p = _small()
    cache = costs.TrajectoryCache()
    count = _Counter(monkeypatch)
    first = costs.servo_cost_table(p, cache=cache)
    assert count.n == len(first)
    p.unions[0].costs["t2"] = 7.0
    p.fasteners[0].costs["t1"] = 0.1
    p.tools[0].change_cost = 9.0
    p.servo = replace(p.servo, weight=3.0)  # weight is not part of a trajectory
    again = costs.servo_cost_table(p, cache=cache)
    assert count.n == len(first)
    for pair, value in first.items():
        assert again[pair] == pytest.approx(3.0 * value)


def test_cache_editing_one_pose_recomputes_only_that_item(monkeypatch):
    p = _small()
    cache = costs.TrajectoryCache()
    costs.run_all(p, cache=cache)
    count = _Counter(monkeypatch)
    p.components[1].pose = Pose((0.48, 0.09, 0.08), (0, 0, Y))
    run = costs.run_all(p, cache=cache)
    assert count.n == len(p.tools)  # b × every tool
    fresh = costs.run_all(p)
    assert [t.iterations for t in run.trajectories] == [t.iterations for t in fresh.trajectories]
    assert [t.c_r for t in run.trajectories] == [t.c_r for t in fresh.trajectories]
    # what a trajectory depends on: tool standoff, camera, servo settings, robot
    for edit in (lambda q: setattr(q.tools[1], "standoff", 0.26),
                 lambda q: setattr(q, "camera", replace(q.camera, fx=801.0)),
                 lambda q: setattr(q, "servo", replace(q.servo, gain=0.9)),
                 lambda q: setattr(q.robot, "home", (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.01))):
        q = p.copy()
        edit(q)
        before = count.n
        costs.run_all(q, cache=cache)
        assert count.n > before


def test_cache_hit_is_relabelled():
    p = _small()
    p.components.append(Component("a2", pose=p.components[0].pose))  # same numbers as a
    cache = costs.TrajectoryCache()
    out = costs.compute_trajectories(p, [("a", "t1"), ("a2", "t1")], cache=cache)
    assert out[("a2", "t1")].item == "a2" and out[("a", "t1")].item == "a"
    assert len(cache) == 1


def test_run_all_order_steps_and_json(pc):
    run = costs.run_all(pc)
    assert [(t.item, t.tool) for t in run.trajectories] == moves.all_pairs(pc)
    assert run.total_steps == sum(t.iterations for t in run.trajectories)
    doc = json.loads(json.dumps(costs.costs_to_json(run), allow_nan=False))
    jsonschema.validate(doc, json.loads((ROOT / "resources" / "schemas" / "costs.schema.json").read_text()))
    assert doc["format"] == "disasm-costs/1" and doc["total_steps"] == run.total_steps


@pytest.mark.parametrize("path", [PC, PUMP])
def test_every_trajectory_of_the_bundled_products_converges(path):
    product = load_product(path)
    run = costs.run_all(product)
    failed = [(t.item, t.tool, t.failure_message) for t in run.trajectories if not t.converged]
    assert failed == []
    assert len(run.trajectories) == len(moves.all_pairs(product))
    for t in run.trajectories:  # a margin from the image border and the joint limits all along
        px = t.features_px
        border = min(px[..., 0].min(), 640 - px[..., 0].max(), px[..., 1].min(), 480 - px[..., 1].max())
        assert border > 40, (t.item, t.tool, border)
        assert abs(t.q).max() < 2 * math.pi - 1.0 and abs(t.q[:, 2]).max() < math.pi - 1.0


def test_progress_and_cancel_of_a_batch(pc):
    fractions = []
    state = TaskState(on_progress=lambda f, m: fractions.append(f))
    run = costs.run_all(pc, state=state)
    assert not run.cancelled and fractions[-1] == 1.0
    stop = TaskState()
    stop.cancel()
    partial = costs.run_all(pc, state=stop)
    assert partial.cancelled and partial.trajectories == []


def test_plans_include_servo_costs():
    out = disasm("plan", PC, "--target", "ram1", "--json", "-")
    assert out.returncode == 0, out.stderr
    plan = json.loads(out.stdout)
    assert plan["servo_cost"] > 0
    table = costs.servo_cost_table(load_product(PC))
    for step in plan["steps"]:
        if step["action"] in ("unfasten", "separate"):
            assert step["servo_cost"] == pytest.approx(table[(step["item"], step["tool"])])
    off = json.loads(disasm("plan", PC, "--target", "ram1", "--no-servo", "--json", "-").stdout)
    assert off["servo_cost"] == 0


# ------------------------------------------------------------------------------------------
# CLI


def test_cli_servo_json_and_summary(tmp_path):
    out = disasm("servo", PC, "--item", "hdd", "--tool", "suction", "--json", "-")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    jsonschema.validate(doc, json.loads((ROOT / "resources" / "schemas" / "servo.schema.json").read_text()))
    assert doc["converged"] and doc["item"] == "hdd" and doc["tool"] == "suction"
    target = tmp_path / "s.json"
    out = disasm("servo", PC, "--item", "hdd", "--tool", "suction", "--json", target)
    assert out.returncode == 0 and "converged in" in out.stdout
    assert json.loads(target.read_text())["iterations"] == doc["iterations"]
    plain = disasm("servo", PC, "--item", "hdd", "--tool", "suction")
    assert plain.returncode == 0 and "C_r" in plain.stdout and "servo cost" in plain.stdout


def pc_copy(tmp_path, text, name="pc.yaml"):
    """A changed copy of the desktop PC in tmp_path, with the meshes its shapes need."""
    shutil.copytree(ROOT / "products" / "meshes", tmp_path / "meshes", dirs_exist_ok=True)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_cli_servo_failure_is_exit_0_with_converged_false(tmp_path):
    path = pc_copy(tmp_path, PC.read_text().replace("max_iterations: 1000", "max_iterations: 5"))
    out = disasm("servo", path, "--item", "hdd", "--tool", "suction", "--json", "-")
    assert out.returncode == 0
    doc = json.loads(out.stdout)
    assert doc["converged"] is False and doc["failure"] == "max_iterations" and doc["servo_cost"] is None


@pytest.mark.parametrize("product, args, message", [
    (PC, ("--item", "nope", "--tool", "gripper"), "item 'nope': no component"),
    (PC, ("--item", "hdd", "--tool", "hammer"), "unknown tool 'hammer'"),
])
def test_cli_servo_bad_usage_exit_2(product, args, message):
    out = disasm("servo", product, *args)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr


def test_cli_servo_item_without_pose_exit_2(tmp_path):
    # every bundled item has a pose now (the pump body got one with its shape): drop the board's
    text = (ROOT / "products" / "minimal.yaml").read_text()
    path = tmp_path / "p.yaml"
    path.write_text(text.replace("    pose: {xyz: [0.48, 0.10, 0.08], rpy: [0, 0, -1.5708]}\n", "", 1))
    out = disasm("servo", path, "--item", "board", "--tool", "gripper")
    assert out.returncode == 2 and "no pose" in out.stderr and "Traceback" not in out.stderr


def test_cli_invalid_product_exit_2(tmp_path):
    bad = pc_copy(tmp_path, PC.read_text().replace("fastens: [side_cover, chassis]", "fastens: [side_cover, chasis]", 1), "bad.yaml")
    for cmd in (("servo", bad, "--item", "hdd", "--tool", "suction"), ("costs", bad)):
        out = disasm(*cmd)
        assert out.returncode == 2 and "chasis" in out.stderr and "Traceback" not in out.stderr


def test_cli_unusable_robot_exit_2(tmp_path):
    path = pc_copy(tmp_path, PC.read_text().replace("tip_frame: tool0", "tip_frame: flange"))
    for cmd in (("servo", path, "--item", "hdd", "--tool", "suction"), ("costs", path)):
        out = disasm(*cmd)
        assert out.returncode == 2 and "flange" in out.stderr and "Traceback" not in out.stderr


def test_cli_costs_json(tmp_path):
    target = tmp_path / "c.json"
    out = disasm("costs", PUMP, "--json", target)
    assert out.returncode == 0 and "steps/s" in out.stdout
    doc = json.loads(target.read_text())
    jsonschema.validate(doc, json.loads((ROOT / "resources" / "schemas" / "costs.schema.json").read_text()))
    assert len(doc["trajectories"]) == len(moves.all_pairs(load_product(PUMP)))
