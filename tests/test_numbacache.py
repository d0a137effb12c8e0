"""numba's cache of the compiled kernels (core/numbacache.py, core/warmup.py): found where numba itself keeps it, never
compiled by a run that does not find it, filled by the warming process the app starts."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest
from numba.core.caching import FunctionCache

from disasm_gui.core import numbacache, warmup
from disasm_gui.core.planning import boundkernel
from disasm_gui.core.servo import checkkernel, kernel

ROOT = Path(__file__).resolve().parents[1]
PC = ROOT / "products" / "desktop_pc.yaml"

KERNEL_FUNCTIONS = [kernel._cholesky, kernel._gram, kernel._gram_solve, kernel._least_squares,
                    kernel._step_trajectory, kernel._step_batch, checkkernel._depth, checkkernel._shape_centres,
                    checkkernel._collision_candidates, checkkernel._occlusions,
                    boundkernel._change_bound, boundkernel._tool_bounds]


def numbas_index(f):
    return Path(FunctionCache(getattr(f, "py_func", f))._cache_file._index_path)


@pytest.mark.parametrize("user_dir", [False, True])
def test_the_index_path_is_the_one_numba_uses(tmp_path, monkeypatch, user_dir):
    if user_dir:
        monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
        monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    else:
        monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
        monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    for f in KERNEL_FUNCTIONS:
        assert numbacache.index_path(f) == numbas_index(f), f.__name__
        if user_dir:
            assert str(numbacache.index_path(f)).startswith(str(tmp_path))


def run(args, cache, **kw):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, **kw)


TABLES = """
import json, sys
from disasm_gui.cli import load_product, plan_tables
from disasm_gui.core.servo import checkkernel, kernel
servo, offenders = plan_tables(load_product(sys.argv[1]), "ram1")
print(json.dumps({"loaded": [kernel.loaded(), checkkernel.loaded()],
                  "servo": sorted([list(k) + [v] for k, v in servo.items()]),
                  "offenders": sorted([list(k) + sorted(v) for k, v in offenders.items()])}))
"""


def test_a_run_that_finds_no_cache_compiles_nothing_and_warming_fills_it(tmp_path, monkeypatch):
    """With an empty cache a plan uses the numpy loops (nothing compiled, nothing written:
    a first compile took longer than the CLI's default 10 s limit on a slow machine and cut
    every trajectory short); the warming process compiles all three kernels into the cache,
    after which a run loads them without compiling (no new file in the cache) and computes
    the same servo costs and offenders."""
    cache = tmp_path / "cache"
    out = run(["-m", "disasm_gui.cli", "plan", str(PC), "--target", "ram1", "--json", "-"], cache)
    assert out.returncode == 0, out.stderr
    assert "cut short" not in out.stderr and json.loads(out.stdout)["removal_order"][-1] == "ram1"
    assert not list(cache.rglob("*.nb*"))
    cold = run(["-c", TABLES, str(PC)], cache)
    assert cold.returncode == 0, cold.stderr
    cold = json.loads(cold.stdout)
    assert cold["loaded"] == [False, False] and not list(cache.rglob("*.nb*"))

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    assert not warmup.all_cached()
    proc = warmup.warm_cache_elsewhere()
    assert proc is not None and proc.wait(timeout=600) == 0
    assert warmup.all_cached() and warmup.warm_cache_elsewhere() is None
    written = sorted(p.name for p in cache.rglob("*.nb*"))

    warm = run(["-c", TABLES, str(PC)], cache)
    assert warm.returncode == 0, warm.stderr
    warm = json.loads(warm.stdout)
    assert warm["loaded"] == [True, True]
    assert sorted(p.name for p in cache.rglob("*.nb*")) == written  # read, not compiled again
    assert warm["offenders"] == cold["offenders"]
    assert [row[:2] for row in warm["servo"]] == [row[:2] for row in cold["servo"]]
    for (item, tool, a), (_, _, b) in zip(warm["servo"], cold["servo"]):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), (item, tool)


def test_an_index_counts_only_while_numba_would_use_it(tmp_path, monkeypatch):
    """A function compiled with numba's cache: held; after its source is edited (same line,
    so the same index file), or to a frozen app (whose stamp is its executable's), not held;
    numba itself agrees that the index is stale (its loader finds no entry)."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    source = tmp_path / "tiny_kernel.py"
    source.write_text("import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import tiny_kernel

    assert not numbacache.cache_holds([tiny_kernel.twice])
    assert tiny_kernel.twice(3) == 6
    assert numbacache.cache_holds([tiny_kernel.twice]) and numbacache.index_path(tiny_kernel.twice).is_file()
    assert FunctionCache(tiny_kernel.twice.py_func)._cache_file._load_index() != {}

    with monkeypatch.context() as m:
        m.setattr(sys, "frozen", True, raising=False)
        m.setattr(sys, "executable", str(source.with_name("app")))
        source.with_name("app").write_bytes(b"a frozen app")
        assert not numbacache.cache_holds([tiny_kernel.twice])

    source.write_text(source.read_text() + "# edited\n")
    assert not numbacache.cache_holds([tiny_kernel.twice])
    numbas = FunctionCache(tiny_kernel.twice.py_func)
    assert numbas._cache_file._load_index() == {}  # numba: stale, it would compile again
