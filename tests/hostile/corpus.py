"""A corpus of hostile inputs and outputs for the ``disasm`` command (issue 16), one case per
trick, each run as a real process and judged "clean" or not.

A case builds its files in a fresh temporary folder, runs ``python -m disasm_gui.cli ...``
(optionally with stdout closed, sent to a full device, piped into a reader that stops, or
interrupted by SIGINT) and checks the outcome:

- it ends within the case's time limit (default 20 s) and
- no traceback, no "Error"-class leak and no raw control character reach the terminal,
- the exit status is the expected one (2 for bad input or an unwritable output), and
- the case's own check holds (a device still a device, nothing left behind, ...).

    python tests/hostile/corpus.py                    # this tree
    PYTHONPATH=/tmp/old-tree python tests/hostile/corpus.py   # another tree (before/after)

prints each case with ok/FAIL and the totals per category. ``tests/test_hostile.py`` runs
every case in the suite. Devices and FIFOs are made with mknod/mkfifo inside the
temporary folder, never under /dev.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MINIMAL = (ROOT / "products" / "minimal.yaml").read_text()
DESKTOP = ROOT / "products" / "desktop_pc.yaml"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


@dataclass
class Outcome:
    returncode: int
    stdout: str
    stderr: str
    seconds: float
    timed_out: bool = False


@dataclass
class Case:
    name: str
    category: str
    setup: object  # (tmp Path) -> argv list (paths inside tmp)
    expect: tuple = (2,)
    check: object = None  # (tmp Path, Outcome) -> None or a failure text
    stdout: str = "pipe"  # "pipe" | "closed" | "full" | "head"
    sigint_after: float = None
    timeout: float = 20.0
    needs_root: bool = False
    tags: list = field(default_factory=list)


def product_text(**replace) -> str:
    text = MINIMAL
    for old, new in replace.items():
        text = text.replace(old, new)
    return text


def write(tmp: Path, name: str, text, mode="w") -> Path:
    p = tmp / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def _validate(text_or_bytes, name="p.yaml"):
    def setup(tmp):
        return ["validate", str(write(tmp, name, text_or_bytes))]
    return setup


def _bomb(where: str) -> str:
    levels = ["a0: &a0 [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]"]
    for i in range(1, 10):
        prev = f"*a{i - 1}"
        levels.append(f"a{i}: &a{i} [{', '.join([prev] * 10)}]")
    anchors = "\n".join("  " + line for line in levels)
    if where == "unknown":
        return MINIMAL + f"bomb:\n{anchors}\n"
    text = MINIMAL.replace("  - id: board\n    name: Board\n",
                           "  - id: board\n    name: Board\n    features: *a9\n")
    return text + f"x_anchors:\n{anchors}\n"


def _calibration_case(name, content, suffix=".yaml"):
    def setup(tmp):
        if content is None:
            cal = "/etc/passwd"
        else:
            cal = str(write(tmp, "cam" + suffix, content))
        write(tmp, "p.yaml", MINIMAL + f"camera: {{calibration: {json.dumps(cal)}}}\n")
        return ["validate", str(tmp / "p.yaml")]

    def check(tmp, out):
        if "camera.calibration" not in out.stdout:
            return "the problem is not located at camera.calibration"
        return None
    return Case(f"calibration: {name}", "calibration", setup, check=check)


GOOD_CAL = ("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
            "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 600., 0., 320., 0., 600., 240., 0., 0., 1. ]\n")


def _state_case(name, content):
    def setup(tmp):
        write(tmp, "p.yaml", MINIMAL)
        state = write(tmp, "state.json", content)
        return ["plan", str(tmp / "p.yaml"), "--target", "board", "--no-servo", "--from", str(state)]
    return Case(f"state: {name}", "state", setup)


def _mknod(path: Path, major: int, minor: int) -> Path:
    os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(major, minor))
    return path


def _plan_json(dest_name, prepare=None, check=None, expect=(0,)):
    def setup(tmp):
        write(tmp, "p.yaml", MINIMAL)
        if prepare:
            prepare(tmp)
        return ["plan", str(tmp / "p.yaml"), "--target", "board", "--no-servo", "--json", str(tmp / dest_name)]
    return setup


def _check_device(name, major, minor):
    def check(tmp, out):
        st = os.lstat(tmp / name)
        if not stat.S_ISCHR(st.st_mode) or os.major(st.st_rdev) != major or os.minor(st.st_rdev) != minor:
            return f"{name} is no longer the device it was"
        return None
    return check


def _nothing_left(folder):
    def check(tmp, out):
        left = [p.name for p in (tmp / folder).iterdir()] if (tmp / folder).is_dir() else []
        return f"left behind: {left}" if left else None
    return check


def _fifo_reader(tmp):
    os.mkfifo(tmp / "fifo")
    # a reader that drains the FIFO into a file, so the writer can finish
    subprocess.Popen(["sh", "-c", f"cat '{tmp / 'fifo'}' > '{tmp / 'fifo.out'}'"])


def _check_fifo(tmp, out):
    if not stat.S_ISFIFO(os.lstat(tmp / "fifo").st_mode):
        return "the FIFO was replaced"
    for _ in range(50):
        if (tmp / "fifo.out").exists() and (tmp / "fifo.out").read_text().rstrip().endswith("}"):
            return None
        time.sleep(0.1)
    return "the JSON did not go through the FIFO"


def _symlink_prepare(tmp):
    (tmp / "real").mkdir()
    (tmp / "real" / "plan.json").write_text("old")
    os.chmod(tmp / "real" / "plan.json", 0o664)
    os.symlink("real/plan.json", tmp / "link.json")


def _check_symlink(tmp, out):
    if not os.path.islink(tmp / "link.json"):
        return "the symlink was replaced by a file"
    target = tmp / "real" / "plan.json"
    if not target.read_text().startswith("{"):
        return "the link's target did not get the JSON"
    if stat.S_IMODE(os.stat(target).st_mode) != 0o664:
        return f"mode changed to {oct(stat.S_IMODE(os.stat(target).st_mode))}"
    return None


def _mode_prepare(tmp):
    (tmp / "plan.json").write_text("old")
    os.chmod(tmp / "plan.json", 0o664)


def _check_mode_kept(tmp, out):
    mode = stat.S_IMODE(os.stat(tmp / "plan.json").st_mode)
    return None if mode == 0o664 else f"mode {oct(mode)} instead of 0o664"


def _check_new_mode(tmp, out):
    mode = stat.S_IMODE(os.stat(tmp / "plan.json").st_mode)
    return None if mode == 0o644 else f"a new file got mode {oct(mode)}, not 0o644 (umask 022)"


def _stale_prepare(tmp):
    # what a writer killed by SIGKILL leaves: a temporary of a process that is gone
    dead = subprocess.Popen(["true"])
    dead.wait()
    for name in (f".plan.json.{dead.pid}.disasm-tmp",):
        (tmp / name).write_text("partial")


def _check_only_plan(tmp, out):
    names = sorted(p.name for p in tmp.iterdir() if p.name != "p.yaml")
    return None if names == ["plan.json"] else f"folder holds {names}"


def _no_plan_printed(tmp, out):
    return "the plan was printed before the failure" if "total cost" in out.stdout else None


def _servo_head(tmp):
    write(tmp, "p.yaml", MINIMAL)
    return ["servo", str(tmp / "p.yaml"), "--item", "board", "--tool", "gripper", "--json", str(tmp / "s.json")]


def _check_servo_file(tmp, out):
    try:
        json.loads((tmp / "s.json").read_text())
    except (OSError, ValueError) as exc:
        return f"the JSON file is missing or incomplete ({exc})"
    return None


def _one_line_per_problem(tmp, out):
    lines = out.stdout.splitlines()
    if any(not line.startswith(str(tmp)) for line in lines):
        return f"a line that is not a located problem: {lines}"
    return None


def _no_escape_in_table(tmp, out):
    return "a raw control character in the plan table" if any(c in out.stdout for c in "\x1b\r") else None


def _big_product(tmp):
    p = tmp / "big.yaml"
    with open(p, "w") as fh:
        fh.write(MINIMAL)
        line = "# " + "x" * 98 + "\n"
        for _ in range(17 * 1024 * 1024 // len(line) + 1):
            fh.write(line)
    return ["validate", str(p)]


def _zero_axis(tmp):
    urdf = (ROOT / "resources" / "robots" / "ur5.urdf").read_text()
    i = urdf.index('<axis xyz="')
    j = urdf.index('"', i + len('<axis xyz="'))
    (tmp / "arm.urdf").write_text(urdf[:i] + '<axis xyz="0 0 0' + urdf[j:])
    write(tmp, "p.yaml", MINIMAL + "robot: {urdf: arm.urdf}\n")
    return ["validate", str(tmp / "p.yaml")]


def _closure_state(tmp):
    write(tmp, "p.yaml", MINIMAL)
    # board extracted while the cover that closes it is still in place, its screw removed
    write(tmp, "state.json", json.dumps({"format": "disasm-plan-state/1", "extracted": ["board"], "removed": ["s1"],
                                         "tool": None}))
    return ["plan", str(tmp / "p.yaml"), "--target", "chassis", "--no-servo", "--from", str(tmp / "state.json")]


def cases() -> list:
    c = []
    # --- YAML ---------------------------------------------------------------------------
    c += [
        Case("yaml: !!binary", "yaml", _validate(product_text(**{"name: Minimal box": "name: !!binary aGVsbG8="}))),
        Case("yaml: !!timestamp", "yaml", _validate(product_text(**{"name: Minimal box": "name: !!timestamp 2024-01-01"}))),
        Case("yaml: !!python/object", "yaml", _validate(MINIMAL + "robot: !!python/object:os.system {}\n")),
        Case("yaml: !!python/tuple", "yaml", _validate(MINIMAL + "robot: {home: !!python/tuple [0, 0, 0, 0, 0, 0]}\n")),
        Case("yaml: local tag", "yaml", _validate(product_text(**{"name: Minimal box": "name: !local x"}))),
        Case("yaml: merge key", "yaml", _validate(
            product_text(**{"  - {id: gripper, name: Parallel gripper, change_cost: 2.0}":
                            "  - &g {id: gripper, name: Parallel gripper, change_cost: 2.0}\n"
                            "  - {<<: *g, id: gripper2}"}))),
        Case("yaml: alias bomb in features", "yaml", _validate(_bomb("features")), timeout=10),
        Case("yaml: alias bomb in an unknown key", "yaml", _validate(_bomb("unknown")), timeout=10),
        Case("yaml: recursive alias", "yaml", _validate(MINIMAL + "x: &r [*r]\n"), timeout=10),
    ]
    # --- size and kind of file ----------------------------------------------------------------
    c += [
        Case("size: 17 MB product", "size", _big_product, timeout=10),
        Case("size: a FIFO as the product", "size", lambda tmp: (os.mkfifo(tmp / "f.yaml"), ["validate", str(tmp / "f.yaml")])[1], timeout=10),
        Case("size: a folder as the product", "size", lambda tmp: ["validate", str(tmp)], timeout=10),
        Case("size: a zero device as the product", "size", lambda tmp: ["validate", str(_mknod(tmp / "zero", 1, 5))],
             timeout=10, needs_root=True),
        Case("size: a random device as the product", "size", lambda tmp: ["validate", str(_mknod(tmp / "urandom", 1, 9))],
             timeout=10, needs_root=True),
        Case("size: a zero device as the state", "size",
             lambda tmp: (write(tmp, "p.yaml", MINIMAL), ["plan", str(tmp / "p.yaml"), "--target", "board", "--no-servo",
                                                          "--from", str(_mknod(tmp / "zero", 1, 5))])[1],
             timeout=10, needs_root=True),
        Case("size: a FIFO as the state", "size",
             lambda tmp: (write(tmp, "p.yaml", MINIMAL), os.mkfifo(tmp / "s.json"),
                          ["plan", str(tmp / "p.yaml"), "--target", "board", "--no-servo", "--from", str(tmp / "s.json")])[2],
             timeout=10),
    ]
    # --- calibration files ----------------------------------------------------------------
    c += [
        _calibration_case("binary", bytes(range(256)) * 8),
        _calibration_case("empty", ""),
        _calibration_case("deep YAML", "%YAML:1.0\na: " + "[" * 3000 + "]" * 3000 + "\n"),
        _calibration_case("deep XML", '<?xml version="1.0"?><opencv_storage>' + "<a>" * 3000 + "</a>" * 3000
                          + "</opencv_storage>", ".xml"),
        _calibration_case("garbage", "%YAML:1.0\n}{][ :: ,,, \n"),
        _calibration_case("no header", "image_width: 640\nimage_height: 480\n"),
        _calibration_case("camera_matrix not a matrix", GOOD_CAL.split("camera_matrix")[0] + "camera_matrix: [1, 2, 3]\n"),
        _calibration_case("rows that lie", GOOD_CAL.replace("0., 0., 1. ]", "0. ]")),
        _calibration_case("huge dimensions", GOOD_CAL.replace("rows: 3", "rows: 100000").replace("cols: 3", "cols: 100000")),
        _calibration_case("bad XML", '<?xml version="1.0"?><opencv_storage><image_width>640</image_width><camera_matrix type_id="opencv-matrix"><rows>3</rows>', ".xml"),
        _calibration_case("/etc/passwd", None),
        _calibration_case("width given as text", GOOD_CAL.replace("image_width: 640", 'image_width: "640"')),
        Case("calibration: empty name", "calibration", _validate(MINIMAL + 'camera: {calibration: ""}\n')),
    ]
    # --- URDF ---------------------------------------------------------------------------
    c += [Case("urdf: a joint with a zero axis", "urdf", _zero_axis,
               check=lambda tmp, out: None if "zero axis" in out.stdout else "no zero-axis problem")]
    # --- state files ------------------------------------------------------------------------
    c += [
        _state_case("Latin-1 text", '{"extracted": ["caf\xe9"]}'.encode("latin-1")),
        _state_case("deep nesting", "[" * 100000 + "]" * 100000),
        _state_case("a huge integer", '{"extracted": ' + "9" * 100000 + "}"),
        _state_case("binary", bytes(range(256)) * 4),
        Case("state: breaks a closure", "state", _closure_state),
    ]
    # --- outputs ------------------------------------------------------------------------
    c += [
        Case("output: --json to a null device", "output", _plan_json("null", lambda t: _mknod(t / "null", 1, 3)),
             expect=(0,), check=_check_device("null", 1, 3), needs_root=True),
        Case("output: --json to a full device", "output", _plan_json("full", lambda t: _mknod(t / "full", 1, 7)),
             expect=(2,), check=_check_device("full", 1, 7), needs_root=True),
        Case("output: --json to a FIFO", "output", _plan_json("fifo", _fifo_reader), expect=(0,), check=_check_fifo),
        Case("output: --json through a symlink", "output", _plan_json("link.json", _symlink_prepare), expect=(0,),
             check=_check_symlink),
        Case("output: --json over a 0664 file", "output", _plan_json("plan.json", _mode_prepare), expect=(0,),
             check=_check_mode_kept),
        Case("output: --json to a new file (umask 022)", "output", _plan_json("plan.json"), expect=(0,),
             check=_check_new_mode),
        Case("output: --json to a folder", "output", _plan_json("out", lambda t: (t / "out").mkdir()), expect=(2,),
             check=_nothing_left("out")),
        Case("output: --json into a missing folder", "output", _plan_json("nope/x.json"), expect=(2,),
             check=_no_plan_printed),
        Case("output: a killed writer's temporary is cleaned", "output", _plan_json("plan.json", _stale_prepare),
             expect=(0,), check=_check_only_plan),
        Case("output: matrices --out /proc/self", "output",
             lambda tmp: (write(tmp, "p.yaml", MINIMAL), ["matrices", str(tmp / "p.yaml"), "--no-servo", "--out", "/proc/self"])[1]),
        Case("output: matrices --out a file", "output",
             lambda tmp: (write(tmp, "p.yaml", MINIMAL), ["matrices", str(tmp / "p.yaml"), "--no-servo", "--out", str(tmp / "p.yaml")])[1]),
        Case("output: stdout on a full disk", "output", _validate(MINIMAL), stdout="full", needs_root=True),
        Case("output: stdout closed", "output", _validate(MINIMAL), stdout="closed"),
        Case("output: --json FILE | head -1", "output", _servo_head, expect=(0, 120, -13, 141), stdout="head",
             check=_check_servo_file),
    ]
    # --- messages ---------------------------------------------------------------------------
    c += [
        Case("messages: an id with a newline", "messages", _validate(product_text(
            **{"  - id: board\n": '  - id: "board\\nproducts/x.yaml: valid (3 components, 1 fastener, 0 subassemblies, 3 unions, 2 tools)"\n'})),
            check=_one_line_per_problem),
        Case("messages: a YAML syntax error", "messages", _validate(MINIMAL + "unions: [\n  - {a: [}\n"),
             check=lambda tmp, out: None if len(out.stdout.splitlines()) == 1 else f"{len(out.stdout.splitlines())} lines"),
        Case("messages: names and labels with escapes in the plan table", "messages",
             lambda tmp: (write(tmp, "p.yaml", product_text(**{
                 "name: Minimal box": 'name: "Box\\e[31m red\\r"',
                 "kind: closure, costs: {gripper: 0.5}": 'kind: closure, route: "r\\e[2J", costs: {gripper: 0.5}'})),
                 ["plan", str(tmp / "p.yaml"), "--target", "board", "--no-servo"])[1],
             expect=(0,), check=_no_escape_in_table),
    ]
    # --- signals --------------------------------------------------------------------------------
    # "during imports": the moment numpy's core library is mapped into the process (the plan
    # command imports it lazily, inside main), then a little later; then mid-run
    # (a signal before Python itself has started is the kernel's business, not the program's:
    # the clock starts when the program's own imports are under way)
    for delay in (0.0, 0.02, 0.1, 0.4, 0.8, 1.5):
        c.append(Case(f"signals: SIGINT {delay} s after numpy starts loading", "signals",
                      lambda tmp: ["costs", str(DESKTOP)], expect=(0, 130),
                      sigint_after=("numpy", delay)))
    # the plan command: its servo costs have numba read the kernels from its cache too
    for delay in (0.3, 0.7):
        c.append(Case(f"signals: SIGINT {delay} s after numpy starts loading, plan", "signals",
                      lambda tmp: ["plan", str(DESKTOP), "--target", "ram1"], expect=(0, 130),
                      sigint_after=("numpy", delay)))
    return c


def run_case(case: Case, python=sys.executable, env=None) -> tuple:
    """(clean?, why not, Outcome)"""
    if case.needs_root and not IS_ROOT:
        return None, "needs root (mknod)", None
    with tempfile.TemporaryDirectory(prefix="disasm-hostile-") as d:
        tmp = Path(d)
        argv = case.setup(tmp)
        cmd = [python, "-m", "disasm_gui.cli", *argv]
        full_env = dict(os.environ if env is None else env)
        t0 = time.monotonic()
        stdout_target = subprocess.PIPE
        if case.stdout == "full":
            stdout_target = open(_mknod(tmp / "stdout-full", 1, 7), "w")
        elif case.stdout == "closed":
            stdout_target = subprocess.DEVNULL  # replaced below by closing fd 1 in the child
        try:
            if case.stdout == "head":
                shell = " ".join(_quote(a) for a in cmd) + " | head -c 10 > /dev/null; exit ${PIPESTATUS[0]}"
                proc = subprocess.Popen(["bash", "-c", shell], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True, env=full_env, cwd=tmp)
            elif case.stdout == "closed":
                proc = subprocess.Popen(["sh", "-c", 'exec "$@" >&-', "sh", *cmd], stderr=subprocess.PIPE,
                                        stdout=None, text=True, env=full_env, cwd=tmp)
            else:
                proc = subprocess.Popen(cmd, stdout=stdout_target, stderr=subprocess.PIPE, text=True,
                                        env=full_env, cwd=tmp)
            if case.sigint_after is not None:
                delay = case.sigint_after
                if isinstance(delay, tuple):
                    _wait_for_library(proc, "_multiarray_umath", 15.0)
                    delay = delay[1]
                time.sleep(delay)
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
            try:
                out, err = proc.communicate(timeout=case.timeout)
                timed_out = False
            except subprocess.TimeoutExpired:
                proc.kill()
                out, err = proc.communicate()
                timed_out = True
        finally:
            if case.stdout == "full":
                stdout_target.close()
        outcome = Outcome(proc.returncode, out or "", err or "", time.monotonic() - t0, timed_out)
        why = judge(case, tmp, outcome)
        return why is None, why, outcome


def _wait_for_library(proc, name: str, limit: float) -> None:
    """Until a shared library whose path holds ``name`` is mapped into ``proc`` (Linux)."""
    end = time.monotonic() + limit
    while time.monotonic() < end and proc.poll() is None:
        try:
            if name in Path(f"/proc/{proc.pid}/maps").read_text():
                return
        except OSError:
            return
        time.sleep(0.002)


def _quote(a: str) -> str:
    return "'" + a.replace("'", "'\\''") + "'"


def judge(case: Case, tmp: Path, out: Outcome):
    if out.timed_out:
        return f"still running after {case.timeout} s (killed)"
    text = out.stdout + out.stderr
    if "Traceback" in text or "Exception ignored" in text:
        return "a traceback: " + out.stderr.strip().splitlines()[-1][:200]
    if out.returncode not in case.expect:
        return f"exit {out.returncode}, expected {case.expect}: {out.stderr.strip()[:200]}"
    if case.expect == (2,) and not out.stderr.strip() and not out.stdout.strip():
        return "failed without saying why"
    if any(ch in out.stderr for ch in "\x1b\r"):
        return "a raw control character in the messages"
    if case.check is not None:
        return case.check(tmp, out)
    return None


def main() -> int:
    results = {}
    for case in cases():
        clean, why, outcome = run_case(case)
        if clean is None:
            print(f"skip  {case.name}: {why}")
            continue
        results.setdefault(case.category, []).append(clean)
        secs = f"{outcome.seconds:5.2f} s"
        print(f"{'ok   ' if clean else 'FAIL '} {secs}  {case.name}" + ("" if clean else f": {why}"))
    print()
    total = [0, 0]
    for category, found in results.items():
        print(f"{category:<12} {sum(found):>3} / {len(found):<3} clean")
        total[0] += sum(found)
        total[1] += len(found)
    print(f"{'all':<12} {total[0]:>3} / {total[1]:<3} clean")
    return 0 if total[0] == total[1] else 1


if __name__ == "__main__":
    sys.exit(main())
