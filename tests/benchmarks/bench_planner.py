"""Planner benchmarks (run on demand, not part of the test run).

    python tests/benchmarks/bench_planner.py                 # bundled products + generated
    python tests/benchmarks/bench_planner.py --bundled       # every target of each bundled product
    python tests/benchmarks/bench_planner.py --generated --sizes 20 50 --seeds 5 --targets 5
    python tests/benchmarks/bench_planner.py --time-limit 2
    python tests/benchmarks/bench_planner.py --modular --seeds 3 --targets 3   # issue 12 goal 1

The compiled tool-change bounds (``boundkernel``) are loaded before the first search
(``--python-bounds``: not). For each target: wall time of plan_optimal (servo table computed beforehand, not timed),
states expanded, plan steps, the steps the target depends on (relevant removals and
fasteners), total cost, and "proven" or the gap (total - lower bound) / total.
Generated products: generate_product(n, seed) with random_servo_table(seed, inf_share=0.02),
targets sampled from their components. A summary line per group gives how many plans were
proven optimal, how many targets depending on at most 40 steps (and how many plans of at
most 40 steps) were not proven within 2 s, and the worst times.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from disasm_gui.core.product.generate import (  # noqa: E402
    generate_modular_product,
    generate_product,
    random_servo_table,
)
from disasm_gui.core.planning.planner import plan_optimal, relevant  # noqa: E402
from disasm_gui.core.planning.rules import Rules, UnreachableTarget, bits  # noqa: E402


def depends_on(product, target) -> int:
    """How many steps the target depends on: relevant removals + relevant fasteners."""
    rules = Rules(product)
    items, fasteners = relevant(rules, rules.target_index(target))
    return len(bits(items)) + len(bits(fasteners))


def run_one(product, target, servo, time_limit, max_states=None):
    deps = depends_on(product, target)
    began = time.perf_counter()
    try:
        kwargs = {} if max_states is None else {"max_expansions": max_states}
        plan = plan_optimal(product, target, servo, time_limit=time_limit, **kwargs)
    except UnreachableTarget as exc:
        return {"target": target, "time": time.perf_counter() - began, "unreachable": True,
                "why": exc.reasons[0] if exc.reasons else "", "deps": deps}
    elapsed = time.perf_counter() - began
    gap = None
    if not plan.optimal and plan.lower_bound is not None and plan.total_cost > 0:
        gap = (plan.total_cost - plan.lower_bound) / plan.total_cost
    return {"target": target, "time": elapsed, "unreachable": False, "optimal": plan.optimal,
            "expanded": plan.states_expanded, "steps": len(plan.steps), "cost": plan.total_cost,
            "lower": plan.lower_bound, "gap": gap, "deps": deps}


def print_row(label, r):
    if r["unreachable"]:
        print(f"  {label:<28} {'unreachable':>11} {r['time']:8.3f}s {'':>9} {'':>6} {r['deps']:5d}  {r['why'][:60]}")
        return
    proof = "proven" if r["optimal"] else f"gap {100 * r['gap']:.1f}%"
    print(f"  {label:<28} {r['cost']:11.3f} {r['time']:8.3f}s {r['expanded']:9d} {r['steps']:6d} {r['deps']:5d}  {proof}")


def summary(name, rows):
    done = [r for r in rows if not r["unreachable"]]
    proven = [r for r in done if r["optimal"]]
    small = [r for r in done if r["steps"] <= 40]
    slow_small = [r for r in small if not r["optimal"] or r["time"] > 2.0]
    dep40 = [r for r in done if r["deps"] <= 40]
    slow_dep40 = [r for r in dep40 if not r["optimal"] or r["time"] > 2.0]
    times = [r["time"] for r in done] or [0.0]
    gaps = [r["gap"] for r in done if r["gap"] is not None]
    print(f"  == {name}: {len(rows)} targets, {len(rows) - len(done)} unreachable, "
          f"{len(proven)}/{len(done)} proven; depending on <=40 steps: {len(dep40)}, of them not "
          f"proven within 2 s: {len(slow_dep40)}; plans of <=40 steps: {len(small)}, of them not "
          f"proven within 2 s: {len(slow_small)}; time median {statistics.median(times):.3f}s "
          f"max {max(times):.3f}s" + (f"; worst gap {100 * max(gaps):.1f}%" if gaps else ""))


HEADER = f"  {'target':<28} {'total cost':>11} {'time':>9} {'expanded':>9} {'steps':>6} {'deps':>5}  proof"


def bench_bundled(time_limit, use_servo):
    from disasm_gui.core.loading import load_product

    for path in sorted((ROOT / "products").glob("*.yaml")):
        product = load_product(path)
        servo = {}
        if use_servo:
            from disasm_gui.core.servo.costs import servo_cost_table

            t0 = time.perf_counter()
            servo = servo_cost_table(product)
            print(f"{path.name}: servo table {len(servo)} pairs in {time.perf_counter() - t0:.2f}s")
        print(f"{path.name} ({len(product.components)} components, {len(product.fasteners)} fasteners, "
              f"{len(product.subassemblies)} subassemblies, servo {'on' if use_servo else 'off'})")
        print(HEADER)
        rows = []
        for target in product.component_ids() + product.subassembly_ids():
            r = run_one(product, target, servo, time_limit)
            rows.append(r)
            print_row(target, r)
        summary(path.name, rows)


def bench_generated(sizes, seeds, n_targets, time_limit):
    for n in sizes:
        print(f"generated, {n} components ({seeds} seeds x {n_targets} targets)")
        print(HEADER)
        rows = []
        for seed in range(seeds):
            product = generate_product(n, seed)
            servo = random_servo_table(product, seed, inf_share=0.02)
            rng = random.Random(seed)
            for target in rng.sample(product.component_ids(), min(n_targets, n)):
                r = run_one(product, target, servo, time_limit)
                rows.append(r)
                print_row(f"seed {seed} {target}", r)
        summary(f"{n} components", rows)


def modular_targets(product, seed, n_targets):
    """Targets of a modular product: parts (deep ones included), sampled with the seed."""
    rng = random.Random(1000 + seed)
    parts = [c for c in product.component_ids() if c.startswith("part")]
    return rng.sample(parts, min(n_targets, len(parts)))


def bench_modular(sizes, seeds, n_targets, time_limit, free_changes, max_states=None):
    """Products shaped like real ones (issue 12): modules, covers with routes, neighbours."""
    for free in free_changes:
        for n in sizes:
            label = f"modular, {n} components, tool changes {'free' if free else 'on'}"
            print(f"{label} ({seeds} seeds x {n_targets} targets)")
            print(HEADER)
            rows = []
            for seed in range(seeds):
                product = generate_modular_product(n, seed, free_tool_changes=free)
                servo = random_servo_table(product, seed, inf_share=0.0)  # failures: none
                for target in modular_targets(product, seed, n_targets):
                    r = run_one(product, target, servo, time_limit, max_states)
                    rows.append(r)
                    print_row(f"seed {seed} {target}", r)
            summary(label, rows)
            sys.stdout.flush()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bundled", action="store_true")
    ap.add_argument("--generated", action="store_true")
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 50, 100, 200])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--targets", type=int, default=5)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--no-servo", action="store_true", help="bundled products without servo costs")
    ap.add_argument("--modular", action="store_true",
                    help="products shaped like real ones (generate_modular_product), issue 12")
    ap.add_argument("--modular-sizes", type=int, nargs="+", default=[80, 160, 320])
    ap.add_argument("--changes", choices=["free", "on", "both"], default="both",
                    help="modular: tool changes free, on, or both")
    ap.add_argument("--python-bounds", action="store_true",
                    help="do not load the compiled tool-change bounds (boundkernel) first")
    args = ap.parse_args(argv)
    if not args.python_bounds:
        # as in a process that has planned a while (or an app whose cache is warm): the
        # compiled bounds from the start; the first time this compiles them (not timed)
        from disasm_gui.core.planning import boundkernel

        t0 = time.perf_counter()
        ok = boundkernel.load()
        print(f"compiled bounds: {'loaded' if ok else 'not available'} in {time.perf_counter() - t0:.1f} s")
    if args.modular:
        free = {"free": [True], "on": [False], "both": [True, False]}[args.changes]
        bench_modular(args.modular_sizes, args.seeds, args.targets, args.time_limit, free)
        return
    both = not args.bundled and not args.generated
    if args.bundled or both:
        bench_bundled(args.time_limit, not args.no_servo)
    if args.generated or both:
        bench_generated(args.sizes, args.seeds, args.targets, args.time_limit)


if __name__ == "__main__":
    main()
