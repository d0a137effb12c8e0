"""The CLI's words (issue 11): singular where one, the nearest id suggested for a typo, an
unknown tool listing the tools, the unreachable explanation one line per blocking reason
with what blocks first; control characters never printed raw."""

import subprocess
import sys
from pathlib import Path

import pytest

from disasm_gui.cli import blocking_lines, did_you_mean, plural

ROOT = Path(__file__).resolve().parents[1]
MINIMAL = ROOT / "products" / "minimal.yaml"
PC = ROOT / "products" / "desktop_pc.yaml"


def disasm(*args):
    return subprocess.run([sys.executable, "-m", "disasm_gui.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True)


def test_plural():
    assert [plural(n, "fastener") for n in (0, 1, 2)] == ["0 fasteners", "1 fastener", "2 fasteners"]
    assert plural(1, "subassembly", "subassemblies") == "1 subassembly"
    assert plural(3, "subassembly", "subassemblies") == "3 subassemblies"


def test_validate_summary_is_singular_where_one():
    out = disasm("validate", MINIMAL)
    assert out.stdout.strip().endswith("valid (3 components, 1 fastener, 0 subassemblies, 3 unions, 2 tools)")


def test_did_you_mean_picks_the_nearest():
    assert did_you_mean("ram", ["ram1", "hdd", "psu"]) == " (did you mean 'ram1'?)"
    assert did_you_mean("ram", ["ram1", "ram2", "hdd"]) == " (did you mean 'ram1' or 'ram2'?)"
    assert did_you_mean("ram1x", ["ram1", "ram2", "hdd"]) == " (did you mean 'ram1'?)"
    assert did_you_mean("zzzz", ["ram1", "hdd"]) == ""


@pytest.mark.parametrize("args, expected", [
    (("plan", PC, "--target", "ram"), "unknown target 'ram': no component or subassembly has that id; did you mean 'ram1' or 'ram2'?"),
    (("plan", PC, "--target", "ram1", "--exclude-item", "side_covr"), "did you mean 'side_cover'?"),
    (("servo", PC, "--item", "hdd", "--tool", "sucton"), "did you mean 'suction'?"),
])
def test_unknown_ids_suggest_the_nearest(args, expected):
    out = disasm(*args)
    assert out.returncode == 2 and expected in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_an_unknown_tool_lists_the_tools():
    out = disasm("plan", MINIMAL, "--target", "board", "--exclude-tool", "hammer")
    assert out.returncode == 2
    assert "unknown tool 'hammer'" in out.stderr and "the tools are: screwdriver, gripper" in out.stderr


def test_a_misspelt_top_level_key_suggests_the_right_one(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(MINIMAL.read_text().replace("unions:", "unoins:"))
    out = disasm("validate", p)
    assert "unknown key 'unoins'" in out.stdout and "did you mean 'unions'?" in out.stdout


def test_unreachable_explanation_is_one_line_per_reason_what_blocks_first():
    out = disasm("plan", PC, "--target", "ram1", "--no-servo", "--exclude-item", "top_panel",
                 "--exclude-item", "side_cover")
    assert out.returncode == 3
    lines = out.stderr.splitlines()
    assert lines[0] == "disasm: target ram1 is unreachable:"
    body = [line.strip() for line in lines[1:]]
    closures = [line for line in body if line.startswith("closure ")]
    assert len(closures) == 2  # the two routes in, each its own line, the closure first
    assert all("so component ram1 cannot come out" in line for line in closures)
    assert "component side_cover is excluded" in body and "component top_panel is excluded" in body


def test_blocking_lines_put_the_union_or_fastener_first():
    reasons = [
        "board: fastener s1 holding it is excluded",
        "board: no tool can undo fastener s2: tool sd is excluded",
        "component board cannot come out: cover closes board (route top) and cover is still in the product",
        "  cover: no tool can separate union contact cover–chassis when removing cover: tool g is excluded",
        "ram lies in subassembly M, which cannot be taken out",
        "something the CLI does not know\nwith a newline",
    ]
    assert blocking_lines(reasons) == [
        "fastener s1 (holds board): excluded",
        "fastener s2 (holds board): no tool can undo it: tool sd is excluded",
        "closure cover closes board (route top): cover is still in the product, so component board cannot come out",
        "  union contact cover–chassis: no tool can separate it when removing cover: tool g is excluded",
        "subassembly M: holds ram and cannot be taken out",
        "something the CLI does not know\\nwith a newline",
    ]
