"""Loading benchmark (issue 12 goal 4; run on demand, not part of the test run).

    python tests/benchmarks/bench_loading.py                  # this tree
    python tests/benchmarks/bench_loading.py --tree /tmp/old  # another checkout (before/after)

Goals: a 1000-component product loads, with located problems, in <= 0.15 s; ``disasm
validate products/minimal.yaml`` takes <= 0.15 s wall; saving a 1000-component product
stays well under a second.

Timed, each as the median of ``--runs`` runs (this machine's speed changes about twofold
from minute to minute: compare trees in turn, ``--tree``):

- ``load``: ``core.loading.load_product`` (YAML, structure, SPEC §1 rules, arm check) of
  ``generate_product(1000, 0)`` saved to a file, in-process after one warm-up load;
- ``load with problems``: the same file with one unknown component in a union (the
  problem is found and located: file, line, path);
- ``validate minimal``: the whole ``python -m disasm_gui.cli validate products/minimal.yaml``
  process, wall clock, start-up and imports included;
- ``save``: ``save_product`` of the loaded product over its file with no edit, and after
  one cost edit.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def median_time(fn, runs):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), max(times)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tree", help="the source tree to measure (default: this one)")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--components", type=int, default=1000)
    args = ap.parse_args()
    tree = Path(args.tree).resolve() if args.tree else ROOT
    sys.path.insert(0, str(tree))

    from disasm_gui.core import loading
    from disasm_gui.core.product.generate import generate_product
    from disasm_gui.core.product.problems import ProductError
    from disasm_gui.core.product.productfile import save_product

    import disasm_gui

    print(f"tree {tree} (disasm_gui from {Path(disasm_gui.__file__).parent})")
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "big.yaml"
        save_product(generate_product(args.components, 0), path)
        size = path.stat().st_size
        loading.load_product(path)  # warm-up (imports, caches)
        med, lo, hi = median_time(lambda: loading.load_product(path), args.runs)
        print(f"load {args.components} components ({size / 1e3:.0f} kB): median {med:.3f} s (min {lo:.3f}, max {hi:.3f})"
              f"  goal <= 0.150 s")
        try:  # which reader read it (a tree from before yamlsubset has PyYAML only)
            from disasm_gui.core.product import yamlsubset
        except ImportError:
            print("    read by PyYAML (this tree has no yamlsubset)")
        else:
            print(f"    read by {'yamlsubset' if yamlsubset.read(path.read_text()) else 'PyYAML'}")

        bad = Path(d) / "bad.yaml"
        text = path.read_text()
        i = text.index("between: [") + len("between: [")
        j = text.index(",", i)
        bad.write_text(text[:i] + "nosuchpart" + text[j:])

        def load_bad():
            try:
                loading.load_product(bad)
            except ProductError as exc:
                assert any(p.line and "nosuchpart" in p.message for p in exc.problems)
                return
            raise AssertionError("the problem was not found")

        med, lo, hi = median_time(load_bad, args.runs)
        print(f"load with a located problem: median {med:.3f} s (min {lo:.3f}, max {hi:.3f})  goal <= 0.150 s")

        product = loading.load_product(path)
        copy = Path(d) / "copy.yaml"
        copy.write_bytes(path.read_bytes())
        med, lo, hi = median_time(lambda: save_product(product, copy), args.runs)
        print(f"save {args.components} components, no edit: median {med:.3f} s (min {lo:.3f}, max {hi:.3f})")

        def edit_and_save():
            u = product.unions[len(product.unions) // 2]
            t = sorted(u.costs)[0]
            u.costs[t] = u.costs[t] + 0.5
            save_product(product, copy)

        med, lo, hi = median_time(edit_and_save, args.runs)
        print(f"save {args.components} components, one cost edited: median {med:.3f} s (min {lo:.3f}, max {hi:.3f})")

    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, "-m", "disasm_gui.cli", "validate", str(ROOT / "products" / "minimal.yaml")]
    subprocess.run(cmd, env=env, capture_output=True, check=True)  # warm the file cache
    med, lo, hi = median_time(lambda: subprocess.run(cmd, env=env, capture_output=True, check=True), args.runs)
    print(f"disasm validate products/minimal.yaml (whole process): median {med:.3f} s (min {lo:.3f}, max {hi:.3f})"
          f"  goal <= 0.150 s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
