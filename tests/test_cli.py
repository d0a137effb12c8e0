"""The command line: exit codes, located messages, no tracebacks (SPEC §4)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from disasm_gui.core.product.matrices import compute_matrices
from disasm_gui.core.loading import load_product

ROOT = Path(__file__).resolve().parents[1]
MINIMAL = ROOT / "products" / "minimal.yaml"


def disasm(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "disasm_gui.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True)


def test_validate_bundled_products():
    out = disasm("validate", *sorted((ROOT / "products").glob("*.yaml")))
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.count("valid (") == 3


def test_validate_broken_file_exit_2_one_problem_a_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(MINIMAL.read_text().replace("fastens: [cover, chassis]", "fastens: [cover, chasis]")
                   .replace("change_cost: 2.0", "change_cost: -2.0"))
    out = disasm("validate", bad)
    assert out.returncode == 2
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 2
    assert any("fasteners[0].fastens[1]: unknown component 'chasis'" in l and str(bad) in l for l in lines)
    assert any("tools[1].change_cost" in l for l in lines)
    assert "Traceback" not in out.stdout + out.stderr


@pytest.mark.parametrize("content", [b"", b"\x89PNG\r\n\x1a\n\x00\x00", b"{{{{", b"format: 3\n"])
def test_validate_garbage_never_tracebacks(tmp_path, content):
    bad = tmp_path / "junk.yaml"
    bad.write_bytes(content)
    out = disasm("validate", bad)
    assert out.returncode == 2 and out.stdout.strip()
    assert "Traceback" not in out.stdout + out.stderr


def test_bad_usage_exit_2():
    for args in (["frobnicate"], [], ["matrices", MINIMAL, "--format", "xml"], ["validate", "/no/such/file.yaml"]):
        out = disasm(*args)
        assert out.returncode == 2, args
        assert "Traceback" not in out.stderr


def test_matrices_json_matches_core():
    out = disasm("matrices", MINIMAL, "--format", "json", "--no-servo")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    mx = compute_matrices(load_product(MINIMAL))
    for key in ("components", "fasteners", "subassemblies", "tools"):
        assert doc[key] == getattr(mx, key)
    for key in ("U_closure", "U_contact", "U", "F", "A", "A_fasteners", "A_assemblies", "C_fasteners"):
        np.testing.assert_array_equal(np.array(doc[key]).reshape(getattr(mx, key).shape), getattr(mx, key))
    assert set(doc["C"]) == {"screwdriver", "gripper"}


def test_matrices_csv_and_text_files(tmp_path):
    out = disasm("matrices", MINIMAL, "--format", "csv", "--out", tmp_path / "csv", "--no-servo")
    assert out.returncode == 0, out.stderr
    files = sorted(p.name for p in (tmp_path / "csv").iterdir())
    assert "C_gripper.csv" in files and "U_closure.csv" in files and len(files) == 10
    rows = (tmp_path / "csv" / "C_gripper.csv").read_text().splitlines()
    assert rows[0] == ",cover,board,chassis"
    assert rows[2] == "board,0.5,0,1.5"
    text = disasm("matrices", MINIMAL, "--no-servo")
    assert "C^gripper (3 × 3)" in text.stdout
