"""GUI benchmark (run on demand, not part of the test run).

    python tests/benchmarks/bench_gui.py                  # 200 components, 3 seeds
    python tests/benchmarks/bench_gui.py --sizes 50 200 500 --seeds 1

Goal (issue 5): a generated product of 200 components opens and paints all its tables
within 1 s. For each product, ``generate_product(n, seed)`` is written to a file; the timed
part is MainWindow.open_path(file) (load, validate, build the models) followed by painting
the tree and every matrix tab (each view rendered with ``grab()``, so every visible cell is
drawn). The window itself is made before the clock starts. By default the window is the
editor alone; ``--panels`` installs the plan view and servo playback too (what reacts to
opening a document there is timed with it). Then one cell edit
(U_contact toggled) and the repaint of its view are timed, and the models are checked not
to have been reset by it.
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

from PySide6.QtWidgets import QApplication  # noqa: E402

from disasm_gui.app.mainwindow import MainWindow  # noqa: E402
from disasm_gui.core.product.generate import generate_product, random_servo_table  # noqa: E402
from disasm_gui.core.product.productfile import save_product  # noqa: E402

GOAL_S = 1.0


class _Answers:
    """No dialogs in a benchmark: anything the window asks is answered 'discard'."""

    def warn(self, title, text):
        print(f"  warning: {text}")

    def problems(self, title, intro, problems):
        print(f"  problems: {intro} {problems[:3]}")

    def ask_unsaved(self, name):
        return "discard"


def open_and_paint(app, window, path):
    began = time.perf_counter()
    assert window.open_path(path, ask=False)
    opened = time.perf_counter()
    window.tree.grab()
    for view in window.matrix_views.values():
        window.tabs.setCurrentWidget(view.parentWidget())
        view.parentWidget().grab()
    app.processEvents()
    painted = time.perf_counter()
    return opened - began, painted - began


def edit_one_cell(app, window):
    model = window.matrix_models["U_contact"]
    view = window.matrix_views["U_contact"]
    window.tabs.setCurrentIndex(list(window.matrix_models).index("U_contact"))
    resets = []
    for m in window.matrix_models.values():
        m.modelReset.connect(lambda: resets.append(1))
    window.tree_model.modelReset.connect(lambda: resets.append(1))
    began = time.perf_counter()
    assert model.toggle(model.index(0, model.columnCount() - 1))
    view.viewport().grab()
    app.processEvents()
    return time.perf_counter() - began, len(resets)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[200])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--panels", action="store_true",
                    help="also install the plan view and servo playback (issue 6) in the window")
    args = ap.parse_args(argv)
    app = QApplication.instance() or QApplication([])
    worst_200 = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            opens, totals, edits = [], [], []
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
                t_open, t_total = open_and_paint(app, window, path)
                window.document.set_servo_table(random_servo_table(window.document.product, seed))
                t_edit, resets = edit_one_cell(app, window)
                p = window.document.product
                print(f"n={n:4d} seed={seed}: {len(p.components)} components, {len(p.fasteners)} fasteners, "
                      f"{len(p.subassemblies)} subassemblies, {len(p.unions)} unions, {len(p.tools)} tools | "
                      f"open {t_open * 1000:6.0f} ms, open + paint tree and {len(window.matrix_views)} tables "
                      f"{t_total * 1000:6.0f} ms | cell edit + repaint {t_edit * 1000:5.1f} ms, model resets {resets}")
                opens.append(t_open)
                totals.append(t_total)
                edits.append(t_edit)
                window.close()
                window.deleteLater()
                app.processEvents()
            if n == 200:
                worst_200 = max(worst_200, max(totals))
            print(f"n={n}: open+paint median {statistics.median(totals) * 1000:.0f} ms, worst {max(totals) * 1000:.0f} ms;"
                  f" cell edit median {statistics.median(edits) * 1000:.1f} ms")
    if 200 in args.sizes:
        verdict = "meets" if worst_200 <= GOAL_S else "MISSES"
        print(f"goal: 200 components open and paint within {GOAL_S:.0f} s: worst {worst_200:.3f} s, {verdict} it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
