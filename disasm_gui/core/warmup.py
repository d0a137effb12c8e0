"""Filling numba's cache of the compiled kernels in a separate process (see core/numbacache.py
for why a run never compiles one itself)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path


def all_cached() -> bool:
    from .planning import boundkernel
    from .servo import checkkernel, kernel

    return boundkernel.cached() and kernel.cached() and checkkernel.cached()


def warm_cache_elsewhere():
    """When numba is there but its cache does not hold every kernel yet (a fresh install),
    compile them in a separate, low-priority process that writes the cache and ends
    (``main``); later runs, and the searches of this process (``boundkernel.
    load_in_background``), then load them. Returns the process, or None when nothing is to
    be done (also in a frozen app, which has no Python to run it with). The app calls this as
    it starts."""
    if getattr(sys, "frozen", False) or importlib.util.find_spec("numba") is None or all_cached():
        return None
    code = "import os; os.nice(10) if hasattr(os, 'nice') else None; from disasm_gui.core import warmup; warmup.main()"
    try:
        return subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                cwd=str(Path(__file__).resolve().parents[2]))
    except OSError:
        return None


def main() -> int:
    """Compile every kernel into numba's cache: the planner's DPs and the checks by their
    ``load()`` (which calls each on inputs of the types of later calls), the servo loop by
    one trajectory of the bundled default product (its first call compiles it for the types
    ``servo`` passes). 0 when all three are cached after it."""
    from .planning import boundkernel
    from .servo import checkkernel, kernel

    boundkernel.load()
    checkkernel.load()
    if kernel.load():
        from .loading import load_product
        from .product.paths import default_product
        from .servo import servo, tasks

        try:
            product = load_product(default_product())
        except Exception:  # no bundled product here: the servo loop stays uncompiled
            product = None
        if product is not None:
            servo.simulate([tasks.make_task(product, "ram1", "gripper")])
    return 0 if all_cached() else 1


if __name__ == "__main__":
    sys.exit(main())
