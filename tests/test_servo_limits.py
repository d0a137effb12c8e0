"""Servo input that cannot be servoed, and servo runs bounded by a time limit (issue 16):
fewer than 3 feature points fail ``rank_deficient``; past a deadline the running trajectories
stop with ``time_limit`` and what they sampled; the CLI's --time-limit bounds plan, servo, costs."""

import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from disasm_gui.core.loading import load_product
from disasm_gui.core.product.productfile import save_product
from disasm_gui.core.servo import costs
from disasm_gui.core.servo import servo as sv
from disasm_gui.core.servo import tasks as servo_tasks

ROOT = Path(__file__).resolve().parents[1]
PC = ROOT / "products" / "desktop_pc.yaml"
SCHEMAS = ROOT / "resources" / "schemas"


def disasm(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "disasm_gui.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def _variant(tmp_path, name, old, new):
    text = PC.read_text()
    assert old in text
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace(old, new))
    shutil.copytree(ROOT / "products" / "meshes", tmp_path / "meshes", dirs_exist_ok=True)  # its shapes
    return path


def _slow(tmp_path):
    """desktop_pc with a servo that would run for ages: a tiny gain and max_iterations 1e9."""
    return _variant(tmp_path, "slow", "gain: 1.0, dt: 0.04, max_iterations: 1000,",
                    "gain: 0.00001, dt: 0.04, max_iterations: 1000000000,")


@pytest.fixture(scope="module")
def pc():
    return load_product(PC)


# ------------------------------------------------------------------------------------------
# rank-deficient interaction matrices


@pytest.mark.parametrize("points", [1, 2])
def test_fewer_than_three_points_fail_rank_deficient_alone_and_in_a_batch(pc, points):
    product = pc.copy()
    product.component("ram1").features = [[0.02 * i, 0.01, 0.0] for i in range(points)]
    task = servo_tasks.make_task(product, "ram1", "gripper")
    one = sv.run_servo(task)
    assert (one.converged, one.failure, one.iterations, one.samples, one.c_r) == (False, "rank_deficient", 0, 0, None)
    assert f"{2 * points}×6" in one.failure_message
    assert sv.servo_cost(one, product.servo) == float("inf")
    others = [servo_tasks.make_task(product, "ram2", t) for t in ("gripper", "suction")]
    batch = sv.simulate([task] + others + [servo_tasks.make_task(product, "ram1", "suction")])
    assert [t.failure for t in batch] == ["rank_deficient", None, None, "rank_deficient"]
    doc = sv.trajectory_to_json(one, float("inf"))
    jsonschema.validate(doc, json.loads((SCHEMAS / "servo.schema.json").read_text()))


def test_three_points_still_run(pc):
    """Three points give a 6×6 L: the least the loop needs (SPEC §3 holds as before)."""
    product = pc.copy()
    product.component("ram1").features = [[0.02, 0.0, 0.0], [-0.02, 0.01, 0.0], [0.0, -0.02, 0.0]]
    traj = sv.run_servo(servo_tasks.make_task(product, "ram1", "gripper"))
    assert traj.failure != "rank_deficient" and traj.samples > 0


@pytest.mark.parametrize("features", ["[[0.02, 0, 0]]", "[[0.02, 0, 0], [-0.02, 0, 0]]"])
def test_cli_servo_and_plan_with_two_points_no_traceback(tmp_path, features):
    product = load_product(PC)
    product.component("ram1").features = json.loads(features)
    path = tmp_path / "few.yaml"
    save_product(product, path)
    shutil.copytree(ROOT / "products" / "meshes", tmp_path / "meshes")  # its shapes
    out = disasm("servo", path, "--item", "ram1", "--tool", "gripper", "--json", "-")
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    doc = json.loads(out.stdout)
    assert doc["failure"] == "rank_deficient" and doc["servo_cost"] is None
    plan = disasm("plan", path, "--target", "ram1")
    assert plan.returncode in (0, 3) and "Traceback" not in plan.stderr, plan.stderr
    run = disasm("costs", path, "--json", "-")
    assert run.returncode == 0 and "Traceback" not in run.stderr
    rows = {(t["item"], t["tool"]): t for t in json.loads(run.stdout)["trajectories"]}
    assert rows[("ram1", "gripper")]["failure"] == "rank_deficient"
    jsonschema.validate(json.loads(run.stdout), json.loads((SCHEMAS / "costs.schema.json").read_text()))


# ------------------------------------------------------------------------------------------
# time limits


def _slow_product(pc):
    product = pc.copy()
    product.servo.gain = 1e-5
    product.servo.max_iterations = 10**9
    return product


def test_deadline_passed_before_the_start(pc):
    tasks = [servo_tasks.make_task(pc, "ram1", t) for t in ("gripper", "suction")]
    out = sv.simulate(tasks, deadline=time.monotonic() - 1.0)
    assert [(t.failure, t.iterations, t.samples) for t in out] == [("time_limit", 0, 0)] * 2
    assert sv.cut_short(out) == out


def test_deadline_stops_running_trajectories_with_their_samples(pc):
    product = _slow_product(pc)
    robot = servo_tasks.resolve_robot(product)  # one robot: the three are stepped together
    tasks = [servo_tasks.make_task(product, i, "gripper", robot=robot) for i in ("ram1", "ram2", "gpu")]
    sv.simulate([servo_tasks.make_task(pc, "ram1", "gripper")])  # the kernel loaded before the clock runs
    out = sv.simulate(tasks, deadline=time.monotonic() + 0.5)
    for task, traj in zip(tasks, out):
        assert traj.failure == "time_limit" and not traj.converged
        assert traj.iterations > 0 and traj.samples == traj.iterations
        assert traj.q.shape == (traj.samples, 6) and traj.camera_poses.shape == (traj.samples, 4, 4)
        assert traj.camera_velocity.shape == (traj.iterations, 6)
        assert traj.c_r == traj.omega.min()
        assert "after" in traj.failure_message and sv.servo_cost(traj, product.servo) == float("inf")
        # what was computed before the deadline is the trajectory itself: a run bounded by
        # max_iterations instead gives the same first samples
        bounded = product.copy()
        bounded.servo.max_iterations = 5
        ref = sv.run_servo(servo_tasks.make_task(bounded, task.item, "gripper"))
        np.testing.assert_allclose(traj.q[:6], ref.q, rtol=0, atol=1e-12)


def test_cut_short_trajectories_are_not_cached_and_are_reported(pc):
    product = _slow_product(pc)
    cache = costs.TrajectoryCache()
    short = []
    pairs = [("ram1", "gripper"), ("ram2", "suction")]
    table = costs.servo_cost_table(product, pairs=pairs, cache=cache, deadline=time.monotonic() + 0.2,
                                   cut_short=short)
    assert table == {p: float("inf") for p in pairs}
    assert sorted(short) == sorted(pairs)
    assert len(cache) == 0
    run = costs.run_all(pc.copy(), deadline=time.monotonic() + 60.0)
    assert all(t.converged for t in run.trajectories)  # a generous limit changes nothing


def test_cli_time_limits_bound_slow_servo_runs(tmp_path):
    slow = _slow(tmp_path)
    # the limit counts from the start of the command (loading and imports too): 2 s leave steps
    # to do; the run stops at the limit, or earlier at the sample budget on a fast machine
    out = disasm("servo", slow, "--item", "ram1", "--tool", "gripper", "--time-limit", "2")
    assert out.returncode == 0, out.stderr
    head = out.stdout.splitlines()[0]
    assert re.search(r"FAILED \((time_limit|sample_limit)\) after [1-9][0-9]* steps", head), head
    assert "C_r" in out.stdout

    out = disasm("costs", slow, "--time-limit", "0.5")
    assert out.returncode == 0, out.stderr
    assert "cut short by the time limit" in out.stdout and "ram1/gripper" in out.stdout

    # 0.5 s, as for costs: with 1 s a fast machine used up the servo's 1,000,000-sample budget
    # (servo.SAMPLE_BUDGET) first, and its trajectories stopped with sample_limit, not cut short
    start = time.monotonic()
    out = disasm("plan", slow, "--target", "ram1", "--time-limit", "0.5")
    assert time.monotonic() - start < 60  # a guard against a hang, not a speed measurement
    assert out.returncode in (0, 3) and "Traceback" not in out.stderr, out.stderr
    assert "servo trajectories cut short" in out.stderr and "/screwdriver" in out.stderr

    for bad in ("0", "-1", "nan", "inf"):
        out = disasm("costs", PC, "--time-limit", bad)
        assert out.returncode == 2 and "--time-limit" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.parametrize("numpy_loop", [False, True])
def test_sample_budget_bounds_memory(pc, monkeypatch, numpy_loop):
    """A run keeps at most SAMPLE_BUDGET samples: past it the running trajectories stop with
    ``sample_limit`` and what they have; the budget is shared by all trajectories of a call."""
    from disasm_gui.core.servo import kernel

    if numpy_loop:
        monkeypatch.setattr(kernel, "available", lambda: False)
    else:
        assert kernel.load()
    monkeypatch.setattr(sv, "SAMPLE_BUDGET", 20000)
    product = _slow_product(pc)
    robot = servo_tasks.resolve_robot(product)
    tasks = [servo_tasks.make_task(product, i, "gripper", robot=robot) for i in ("ram1", "ram2", "gpu")]
    out = sv.simulate(tasks)
    assert [t.failure for t in out] == ["sample_limit"] * 3
    assert sum(t.samples for t in out) <= 20000
    assert all(t.samples == t.iterations > 0 and "20,000 samples" in t.failure_message for t in out)
    jsonschema.validate(sv.trajectory_to_json(out[0]), json.loads((SCHEMAS / "servo.schema.json").read_text()))
