"""Servo speed goals (issues 4 and 12), run on demand:

    python tests/benchmarks/bench_servo.py [--repeat N] [--components 640]

1. one trajectory (UR5, desktop_pc items) through ``servo.run_servo``: goal (issue 12) >= 100,000
   steps/s;
2. ``costs.run_all`` (no cache) on products/desktop_pc.yaml and on a generated product of
   ``--components`` components (poses spread over desktop_pc's, every tool of desktop_pc, no
   shapes): goal (issue 12) >= 500,000 steps/s aggregate on one core; desktop_pc with
   ``servo.geometry`` off, since its SPEC §7 offender checks are not the servo loop (their
   time is printed on its own);
3. set-up (everything ``compute_trajectories`` does besides stepping: settings, look-ups, cache
   keys, tasks) per trajectory for 20 to 640 components: goal linear (constant per trajectory);
4. the same single trajectories with a straightforward per-step numpy loop (np.linalg.pinv
   each step, np.linalg.det for ω_r and ω_v), checked to give the same trajectory, and the
   ratio of the two.

BLAS is limited to one thread; rates are from the median wall-clock time of the repeats
(best in brackets) and, last, from the median process CPU time, which other programs on a
busy machine disturb less; the goals are judged on the CPU-time rates (one core).

The arm trajectories run in the compiled kernel (core/servo/kernel.py, numba); ``--numpy``
times the numpy loop alone (what runs without numba).
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from disasm_gui.core.servo import costs  # noqa: E402
from disasm_gui.core.servo import servo as sv  # noqa: E402
from disasm_gui.core.servo import tasks as servo_tasks  # noqa: E402
from disasm_gui.core.loading import load_product  # noqa: E402
from disasm_gui.core.product.model import Component, Pose  # noqa: E402

PAIRS = [("odd_screw", "screwdriver"), ("ram1", "gripper"), ("psu", "gripper"), ("side_cover", "suction")]


def naive_servo(task):
    """The control law of SPEC §3 written plainly, one numpy call after another.

    Returns (iterations, converged, final q, ω list) for the arm.
    """
    s, c, r = task.settings, task.camera, task.robot
    K = c.matrix()
    goal_c = np.linalg.inv(task.goal)
    pg = (goal_c[:3, :3] @ task.points_w.T).T + goal_c[:3, 3]
    s_star = (pg[:, :2] / pg[:, 2:3]).reshape(-1)
    uv_star = (pg[:, :2] / pg[:, 2:3]) * (c.fx, c.fy) + (c.cx, c.cy)
    q = np.array(task.start, dtype=float)
    omegas = []
    k = 0
    while True:
        pin.computeJointJacobians(r.model, r.data, q)
        pin.updateFramePlacements(r.model, r.data)
        wMc = r.data.oMf[r.camera_frame_id].homogeneous
        J = pin.getFrameJacobian(r.model, r.data, r.camera_frame_id, pin.LOCAL)
        cMw = np.linalg.inv(wMc)
        pc = (cMw[:3, :3] @ task.points_w.T).T + cMw[:3, 3]
        Z = pc[:, 2]
        if np.any(Z <= 0):
            return k, False, q, omegas
        x, y = pc[:, 0] / Z, pc[:, 1] / Z
        uv = np.column_stack([x, y]) @ K[:2, :2].T + K[:2, 2]
        if np.any(uv < 0) or np.any(uv[:, 0] >= c.width) or np.any(uv[:, 1] >= c.height):
            return k, False, q, omegas
        if np.any(q < r.lower) or np.any(q > r.upper):
            return k, False, q, omegas
        L = sv.interaction_matrix(x, y, Z)
        w_r = np.sqrt(max(np.linalg.det(J @ J.T), 0.0))
        w_v = np.sqrt(max(np.linalg.det(L.T @ L), 0.0))
        omegas.append(s.k_r * w_r + s.k_v * w_v)
        if w_r < 1e-9:
            return k, False, q, omegas
        if np.all(np.linalg.norm(uv - uv_star, axis=1) <= s.tolerance):
            return k, True, q, omegas
        if k >= s.max_iterations:
            return k, False, q, omegas
        e = np.column_stack([x, y]).reshape(-1) - s_star
        v = -s.gain * np.linalg.pinv(L) @ e
        q = q + np.linalg.pinv(J) @ v * s.dt
        k += 1


def generated_product(base, components: int, seed: int = 0):
    """``components`` components posed like desktop_pc's items (uniform over the box their
    poses span, the same yaw), with desktop_pc's tools, robot, camera and servo settings."""
    posed = [x.pose for g in (base.components, base.fasteners, base.subassemblies) for x in g if x.pose]
    xyz = np.array([p.xyz for p in posed])
    lo, hi = xyz.min(0), xyz.max(0)
    rng = np.random.default_rng(seed)
    product = base.copy()
    product.fasteners, product.subassemblies, product.unions = [], [], []
    product.components = [Component(f"c{i}", pose=Pose(tuple(rng.uniform(lo, hi)), posed[0].rpy))
                          for i in range(components)]
    return product


def setup_per_trajectory(product, repeat):
    """Seconds per trajectory of compute_trajectories without the stepping (simulate stubbed)."""
    real = sv.simulate
    sv.simulate = lambda tasks, state=None, deadline=None: [None] * len(tasks)
    try:
        pairs = costs.all_pairs(product)
        _, wall, _, _ = timed(lambda: costs.compute_trajectories(product, pairs), repeat)
    finally:
        sv.simulate = real
    return wall / len(pairs), len(pairs)


def timed(fn, repeat):
    """(result, median wall s, best wall s, median cpu s)."""
    walls, cpus = [], []
    out = None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return out, statistics.median(walls), min(walls), statistics.median(cpus)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--components", type=int, default=640)
    ap.add_argument("--numpy", action="store_true", help="without the compiled kernel")
    args = ap.parse_args(argv)
    from disasm_gui.core.servo import checkkernel, kernel

    if args.numpy:
        kernel.available = lambda: False
    else:  # as a long-lived program would: the compiled kernel loaded once, up front
        t0 = time.perf_counter()
        assert kernel.load() and checkkernel.load(), "numba could not be loaded"
        print(f"kernels loaded in {time.perf_counter() - t0:.2f} s (numba import, compiled code from its "
              f"cache, or compiled now when it lacks them)")
    product = load_product(ROOT / "products" / "desktop_pc.yaml")
    robot = servo_tasks.resolve_robot(product)
    tasks = [servo_tasks.make_task(product, i, t, robot=robot) for i, t in PAIRS]
    for task in tasks:  # warm up
        sv.run_servo(task)
        naive_servo(task)

    print("single trajectory (UR5, products/desktop_pc.yaml), run_servo vs a per-step numpy loop")
    fast_total = naive_total = steps_total = fast_cpu = naive_cpu = 0.0
    for (item, tool), task in zip(PAIRS, tasks):
        traj, t_fast, b_fast, c_fast = timed(lambda: sv.run_servo(task), args.repeat)
        (k, conv, q, omegas), t_naive, b_naive, c_naive = timed(lambda: naive_servo(task), args.repeat)
        assert k == traj.iterations and conv == traj.converged, (item, tool)
        assert np.allclose(q, traj.q[-1], atol=1e-9) and np.isclose(min(omegas), traj.c_r, rtol=1e-9)
        n = traj.iterations
        fast_total += t_fast
        naive_total += t_naive
        fast_cpu += c_fast
        naive_cpu += c_naive
        steps_total += n
        print(f"  {item:>11} {tool:<11} {n:4d} steps: {n / t_fast:9,.0f} steps/s [{n / b_fast:,.0f}] cpu {n / c_fast:,.0f}"
              f"   naive {n / t_naive:8,.0f} steps/s   ratio {t_naive / t_fast:4.1f}x")
    single = steps_total / fast_total
    naive = steps_total / naive_total
    print(f"  all four: {single:,.0f} steps/s (goal 100,000), cpu {steps_total / fast_cpu:,.0f}; "
          f"naive {naive:,.0f} steps/s, cpu {steps_total / naive_cpu:,.0f}; ratio {single / naive:.1f}x")

    long_product = product.copy()
    long_product.servo.tolerance = 1e-9  # runs to max_iterations: the steady-state step rate
    long_task = servo_tasks.make_task(long_product, "ram1", "gripper", robot=robot)
    traj, t_long, b_long, c_long = timed(lambda: sv.run_servo(long_task), args.repeat)
    print(f"  {traj.iterations} steps of one trajectory: {traj.iterations / t_long:,.0f} steps/s "
          f"[{traj.iterations / b_long:,.0f}] cpu {traj.iterations / c_long:,.0f}")

    rates = []
    big = generated_product(product, args.components)
    whole, t_whole, _, _ = timed(lambda: costs.run_all(product), 1)
    print(f"costs.run_all, products/desktop_pc.yaml with its SPEC §7 offender checks: {t_whole * 1e3:.0f} ms, "
          f"{whole.geometry_s * 1e3:.0f} ms of it the checks (wall; not the servo loop, not part of the goal)")
    servo_only = product.copy()
    servo_only.servo.geometry = False  # the servo loop alone
    for name, prod in (("products/desktop_pc.yaml", servo_only), (f"generated, {args.components} components", big)):
        costs.run_all(prod)  # warm up
        run, t_all, b_all, c_all = timed(lambda: costs.run_all(prod), max(1, args.repeat // 2))
        n_ok = sum(t.converged for t in run.trajectories)
        rates.append(run.total_steps / c_all)
        print(f"costs.run_all, {name}: {len(run.trajectories)} trajectories ({n_ok} converged), "
              f"{run.total_steps} steps, {t_all * 1e3:.0f} ms: {run.total_steps / t_all:,.0f} steps/s "
              f"[{run.total_steps / b_all:,.0f}] cpu {run.total_steps / c_all:,.0f} (goal 500,000)")
    assert all(t.converged for t in costs.run_all(product).trajectories)

    print("set-up per trajectory (compute_trajectories without the stepping):")
    for n in (20, 80, 160, 320, 640):
        per, count = setup_per_trajectory(generated_product(product, n), args.repeat)
        print(f"  {n:4d} components, {count:5d} trajectories: {per * 1e6:6.1f} µs per trajectory")
    single_cpu = steps_total / fast_cpu
    # the goals are for one core: judged on process CPU time (wall time counts the other programs
    # of a shared machine too; both are printed above)
    ok = single_cpu >= 100000 and min(rates) >= 500000
    print(f"single trajectory {single_cpu:,.0f} steps/s cpu (goal 100,000); batched "
          + ", ".join(f"{r:,.0f}" for r in rates) + " steps/s cpu (goal 500,000)")
    print("goals met" if ok else "GOALS NOT MET")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
