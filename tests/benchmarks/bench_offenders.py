"""SPEC §7 check cost (issue 15), run on demand:

    python tests/benchmarks/bench_offenders.py [PRODUCT] [--repeat N]

Goal: the occlusion and collision checks of ``disasm costs`` cost at most 2× its servo
time. One ``costs.run_all`` (no cache) measures both in the same run: ``elapsed_s −
geometry_s`` is the servo, ``geometry_s`` the checks. PRODUCT defaults to the bundled
desktop PC; when it has no shapes, every component and fastener gets a box (a stand-in
until the bundled file carries shapes) and the arm's links get boxes too when the URDF has
no ``<collision>``. BLAS is limited to one thread; figures are medians of the repeats,
and the first run's apart. The compiled servo kernel and checks are loaded first (compiled
when numba's cache lacks them), as a run with a warm cache has them: a run that finds no
cache uses the numpy loops instead (core/numbacache.py).
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from disasm_gui.core.loading import load_product  # noqa: E402
from disasm_gui.core.product.model import Shape  # noqa: E402
from disasm_gui.core.servo import costs  # noqa: E402
from disasm_gui.core.servo import offenders as geo  # noqa: E402
from disasm_gui.core.servo.robot import resolve_urdf  # noqa: E402

STAND_IN_BOX = (0.03, 0.03, 0.006)  # a small board-like box per item
STAND_IN_LINK = '<collision><origin xyz="0 0 {z}"/><geometry><box size="0.09 0.09 {l}"/></geometry></collision>'


def shaped(product, tmp: Path):
    """The product with stand-in shapes where it has none (see the module docstring)."""
    if not any(x.shape is not None for x in list(product.components) + list(product.fasteners)):
        for x in list(product.components) + list(product.fasteners):
            if x.pose is not None:
                x.shape = Shape("box", size=STAND_IN_BOX)
    if product.robot.type == "arm":
        path = resolve_urdf(product.robot.urdf, Path(product.source).parent if product.source else None)
        text = path.read_text()
        if "<collision" not in text:
            for link, z, length in (("upper_arm_link", 0.21, 0.42), ("forearm_link", 0.2, 0.39),
                                    ("wrist_1_link", 0.0, 0.1), ("wrist_2_link", 0.0, 0.1), ("wrist_3_link", 0.0, 0.08)):
                text = text.replace(f'<link name="{link}">', f'<link name="{link}">' + STAND_IN_LINK.format(z=z, l=length))
            out = tmp / "robot_with_boxes.urdf"
            out.write_text(text)
            product.robot.urdf = str(out)
    return product


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("product", nargs="?", default=str(ROOT / "products" / "desktop_pc.yaml"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    from disasm_gui.core.servo import checkkernel, kernel

    assert kernel.load() and checkkernel.load(), "numba could not be loaded"
    with tempfile.TemporaryDirectory() as tmp:
        product = shaped(load_product(args.product), Path(tmp))
        servo, checks = [], []
        for _ in range(args.repeat + 1):
            run = costs.run_all(product)
            servo.append(run.elapsed_s - run.geometry_s)
            checks.append(run.geometry_s)
        n_obst = len(geo.product_obstacles(product))
        n_off = sum(1 for offs in run.offenders.values() if offs)
        samples = sum(t.samples for t in run.trajectories)
    s, c = statistics.median(servo[1:]), statistics.median(checks[1:])
    print(f"first run (numba loads included): servo {servo[0]:.3f} s, checks {checks[0]:.3f} s")
    print(f"{args.product}: {len(run.trajectories)} trajectories, {samples} samples, {n_obst} shapes, "
          f"{n_off} trajectories with offenders")
    print(f"servo {s:.3f} s, checks {c:.3f} s: checks / servo = {c / s:.2f} (goal <= 2)  [median of {args.repeat}]")


if __name__ == "__main__":
    main()
