"""GUI benchmark (run on demand, not part of the test run).

    python tests/benchmarks/bench_gui.py                          # 200 components, 3 seeds
    python tests/benchmarks/bench_gui.py --sizes 250 500 1000 --seeds 1

Goals: a generated product of 200 components opens and paints all its tables within 1 s
(issue 5); a cell edit at 1000 components repaints in <= 30 ms and open + paint grows
linearly with the size (issue 12).

For each product, ``generate_product(n, seed)`` is written to a file; the timed part is
MainWindow.open_path(file) (load, validate, build the models) followed by painting the
tree and every matrix tab (each view rendered with ``grab()``, so every visible cell is
drawn). The window itself is made before the clock starts. By default the window is the
editor alone; ``--panels`` installs the plan view and servo playback too (what reacts to
opening a document there is timed with it).

Then cell edits, each timed from the edit to the end of the repaint the window does for
it (the event loop run until nothing is pending; a paint of the table's viewport is
counted, so a repaint that did not happen cannot pass): the first edit after opening
(U_contact toggled), then ``--edits`` more of several kinds (U_contact and U_closure
toggles, C^t and C_fasteners costs, F toggles), reported as median and worst. "+ grab" is
the same edit followed by a full repaint of the visible table (every visible cell drawn
again), an upper bound. The models must not have been reset by any of these edits.
Times are wall clock and, in brackets, this process's CPU time (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import QEvent, QObject  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402

from disasm_gui.app.mainwindow import MainWindow  # noqa: E402
from disasm_gui.core.product.generate import generate_product, random_servo_table  # noqa: E402
from disasm_gui.core.product.productfile import save_product  # noqa: E402

GOAL_S = 1.0
EDIT_GOAL_MS = 30.0


class _Answers:
    """No dialogs in a benchmark: anything the window asks is answered 'discard'."""

    def warn(self, title, text):
        print(f"  warning: {text}")

    def problems(self, title, intro, problems):
        print(f"  problems: {intro} {problems[:3]}")

    def ask_unsaved(self, name):
        return "discard"


def open_and_paint(app, window, path, cpu=None):
    """(open, open + paint) in seconds of wall clock; ``cpu``, a list, gets the CPU time of both."""
    began, cpu0 = time.perf_counter(), time.process_time()
    assert window.open_path(path, ask=False)
    opened, cpu1 = time.perf_counter(), time.process_time()
    window.tree.grab()
    for view in window.matrix_views.values():
        window.tabs.setCurrentWidget(view.parentWidget())
        view.parentWidget().grab()
    app.processEvents()
    painted = time.perf_counter()
    if cpu is not None:
        cpu[:] = [cpu1 - cpu0, time.process_time() - cpu0]
    return opened - began, painted - began


class _PaintCounter(QObject):
    def __init__(self):
        super().__init__()
        self.paints = 0

    def eventFilter(self, obj, event):
        if event.type() == QEvent.Paint:
            self.paints += 1
        return False


def _edit_cases(window, seed, count):
    """(matrix name, row, column, value) for ``count`` edits of several kinds, reproducibly."""
    import random

    rng = random.Random(seed)
    p = window.document.product
    comps = p.component_ids()
    joined = [u for u in p.unions if u.costs]
    cases = []
    kinds = ["U_contact", "U_closure", "C", "C_fasteners", "F"]
    for i in range(count):
        kind = kinds[i % len(kinds)]
        model = window.matrix_models[kind]
        if kind == "C":
            u = rng.choice(joined)
            cases.append((kind, comps.index(u.between[0]), comps.index(u.between[1]), f"{rng.uniform(0.5, 5):.2f}"))
        elif kind == "C_fasteners":
            cases.append((kind, rng.randrange(model.rowCount()), rng.randrange(model.columnCount()),
                          f"{rng.uniform(0.5, 5):.2f}"))
        else:
            r = rng.randrange(model.rowCount())
            c = rng.randrange(model.columnCount())
            if model.square and r == c:
                c = (c + 1) % model.columnCount()
            cases.append((kind, r, c, None))
    return cases


def _one_edit(app, window, name, row, col, value, grab):
    model = window.matrix_models[name]
    view = window.matrix_views[name]
    window.tabs.setCurrentWidget(view.parentWidget())
    view.scrollTo(model.index(row, col))
    app.processEvents()
    counter = _PaintCounter()
    view.viewport().installEventFilter(counter)
    began, cpu = time.perf_counter(), time.process_time()
    ix = model.index(row, col)
    done = model.toggle(ix) if value is None else model.setData(ix, value)
    if grab:
        view.viewport().grab()
    app.processEvents()
    wall, cpu = time.perf_counter() - began, time.process_time() - cpu
    view.viewport().removeEventFilter(counter)
    if not done:
        return None
    assert counter.paints, "the table was not repainted after the edit"
    return wall, cpu


def edit_cells(app, window, seed, count):
    """(first edit (wall, cpu), [later edits (wall, cpu)], [later edits + grab], model resets)."""
    resets = []
    for m in window.matrix_models.values():
        m.modelReset.connect(lambda: resets.append(1))
    window.tree_model.modelReset.connect(lambda: resets.append(1))
    first = _one_edit(app, window, "U_contact", 0, window.matrix_models["U_contact"].columnCount() - 1, None, False)
    later, grabbed = [], []
    for i, case in enumerate(_edit_cases(window, seed, 2 * count)):
        t = _one_edit(app, window, *case, grab=i % 2 == 1)
        if t is not None:
            (grabbed if i % 2 else later).append(t)
    return first, later, grabbed, len(resets)


def _ms(t):
    return f"{t[0] * 1000:5.1f} ({t[1] * 1000:5.1f})"


def _median(ts):
    return (statistics.median(t[0] for t in ts), statistics.median(t[1] for t in ts))


def _worst(ts):
    return (max(t[0] for t in ts), max(t[1] for t in ts))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[200])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--edits", type=int, default=10, help="cell edits timed after the first one")
    ap.add_argument("--panels", action="store_true",
                    help="also install the plan view and servo playback (issue 6) in the window")
    args = ap.parse_args(argv)
    app = QApplication.instance() or QApplication([])
    worst_200 = 0.0
    per_size = {}
    per_size_cpu = {}
    worst_edit = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            totals, firsts, laters, cpus = [], [], [], []
            for seed in range(args.seeds):
                product = generate_product(n, seed)
                path = Path(tmp) / f"gen_{n}_{seed}.yaml"
                save_product(product, path)
                # servo costs are computed in the background: not part of opening and painting
                window = MainWindow(settings=None, prompter=_Answers(), recovery=None, servo_costs=False,
                                    plan_panels=args.panels)
                window.resize(1440, 900)
                window.show()
                app.processEvents()
                cpu = []
                t_open, t_total = open_and_paint(app, window, path, cpu)
                window.document.set_servo_table(random_servo_table(window.document.product, seed))
                app.processEvents()
                first, later, grabbed, resets = edit_cells(app, window, seed, args.edits)
                p = window.document.product
                print(f"n={n:4d} seed={seed}: {len(p.components)} components, {len(p.fasteners)} fasteners, "
                      f"{len(p.subassemblies)} subassemblies, {len(p.unions)} unions, {len(p.tools)} tools | "
                      f"open {t_open * 1000:6.0f} ms ({cpu[0] * 1000:.0f} cpu), open + paint tree and "
                      f"{len(window.matrix_views)} tables {t_total * 1000:6.0f} ms ({cpu[1] * 1000:.0f} cpu)")
                print(f"    cell edit + repaint, ms wall (cpu): first {_ms(first)}; next {len(later)}: "
                      f"median {_ms(_median(later))}, worst {_ms(_worst(later))}; "
                      f"with a full table grab: median {_ms(_median(grabbed))} | model resets {resets}")
                totals.append(t_total)
                cpus.append(cpu[1])
                firsts.append(first)
                laters += later
                window.close()
                window.deleteLater()
                app.processEvents()
            if n == 200:
                worst_200 = max(worst_200, max(totals))
            per_size[n] = statistics.median(totals)
            per_size_cpu[n] = statistics.median(cpus)
            worst_edit[n] = max([f[1] for f in firsts] + [t[1] for t in laters])
            print(f"n={n}: open+paint median {per_size[n] * 1000:.0f} ms ({per_size[n] / n * 1e6:.0f} µs per "
                  f"component); cell edit median {_median(laters)[0] * 1000:.1f} ms wall, "
                  f"{_median(laters)[1] * 1000:.1f} ms cpu; first edits {', '.join(_ms(f) for f in firsts)}")
    if 200 in args.sizes:
        verdict = "meets" if worst_200 <= GOAL_S else "MISSES"
        print(f"goal: 200 components open and paint within {GOAL_S:.0f} s: worst {worst_200:.3f} s, {verdict} it")
    for n, worst in worst_edit.items():
        if n >= 1000:
            verdict = "meets" if worst * 1000 <= EDIT_GOAL_MS else "MISSES"
            print(f"goal: a cell edit at {n} components repaints within {EDIT_GOAL_MS:.0f} ms: worst "
                  f"{worst * 1000:.1f} ms cpu, {verdict} it")
    if len(per_size) > 1:
        sizes = sorted(per_size)
        ratios = ", ".join(f"{n}: {per_size[n] / n * 1e6:.0f} ({per_size_cpu[n] / n * 1e6:.0f} cpu)" for n in sizes)
        print(f"open + paint per component, µs wall (cpu): {ratios} (linear or better: not growing with the size)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
