"""Issue 16: the hostile-input corpus (tests/hostile/corpus.py), every case as a real
``disasm`` process: no traceback, no hang, the expected exit status, nothing replaced or
left behind. ``python tests/hostile/corpus.py`` prints the same cases with totals."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from hostile.corpus import IS_ROOT, cases, run_case  # noqa: E402

CASES = cases()


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case_ends_cleanly(case):
    if case.needs_root and not IS_ROOT:
        pytest.skip("needs root to make a device node with mknod (in a temporary folder)")
    clean, why, outcome = run_case(case)
    assert clean, f"{case.name}: {why}\nstdout: {outcome.stdout[-2000:]}\nstderr: {outcome.stderr[-2000:]}"


def test_every_category_of_issue_16_is_covered():
    assert {c.category for c in CASES} >= {"yaml", "size", "calibration", "urdf", "state", "output",
                                            "messages", "signals"}
