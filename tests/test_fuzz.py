"""A mutation fuzz test of the four readers that take files from users (issue 16): the
product reader, the calibration reader, the URDF loader and the start-state reader.

Each reader gets a few hundred inputs made from real files by seeded random mutations
(bytes flipped, deleted, repeated; YAML/XML/JSON tricks spliced in: anchors and aliases,
merge keys, tags, deep brackets, huge numbers, NUL and control bytes; truncation). For every
input the reader must

- return or raise only its own error type (ProductError problems, ValueError, RobotError,
  PlanStateError), never anything else;
- give one-line messages;
- finish within ``TIME_BUDGET_S`` and allocate at most ``MEMORY_BUDGET_MB`` (tracemalloc's
  peak of Python allocations; OpenCV's own buffers are bounded by the size and dimension
  checks made before it is called).

The seeds are fixed, so a failure is reproducible: the assertion names the input index.
The whole file runs in well under a minute.
"""

import random
import time
import tracemalloc
from pathlib import Path

import pytest

from disasm_gui.core.product.model import Robot
from disasm_gui.core.product.paths import robots_dir

ROOT = Path(__file__).resolve().parents[1]
TIME_BUDGET_S = 2.0
MEMORY_BUDGET_MB = 200

YAML_TRICKS = [b"&a ", b"*a", b"<<: *a\n", b"!!binary ", b"!!python/object:os.system ", b"!!timestamp ",
               b"[" * 200, b"{" * 200, b": ", b"\n- ", b"\x00", b"1e999", b"9" * 500, b"\t", b"---\n",
               b"? ", b"%TAG ! tag:x,2000:\n", b"\xff\xfe", b"\x1b[31m", b"\"\\u0000\"", b"&b [*a, *a, *a]\n",
               b"'", b'"', b"#", b"|\n", b">\n", b"id: ", b"costs: {", b"between: [", b"kind: closure\n"]
XML_TRICKS = [b"<a>" * 300, b"</", b"<rows>100000</rows>", b"<cols>99999999</cols>", b"<!DOCTYPE x [<!ENTITY a 'b'>]>",
              b"&a;", b"<![CDATA[", b"\x00", b'xyz="0 0 0"', b'xyz="nan 1 0"', b'type="floating"', b'type="continuous"',
              b"<joint name=\"j\" type=\"revolute\">", b"</joint>", b"<link name=\"l\"/>", b"1e999", b"-"]
JSON_TRICKS = [b"[" * 5000, b"{" * 5000, b"9" * 5000, b"\x00", b"\xe9", b'"\\ud800"', b"NaN", b"Infinity", b"null",
               b'"extracted"', b'"removed"', b'"tool"', b",", b":", b"]", b"}", b'"\\n"', b"1e999"]


def mutate(data: bytes, tricks, rng: random.Random) -> bytes:
    data = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        if not data:
            data += rng.choice(tricks)
            continue
        op = rng.randrange(6)
        i = rng.randrange(len(data))
        if op == 0:
            data[i] = rng.randrange(256)
        elif op == 1:
            del data[i:i + rng.randint(1, 64)]
        elif op == 2:
            j = min(len(data), i + rng.randint(1, 200))
            data[i:i] = data[i:j] * rng.randint(2, 20)
        elif op == 3:
            data[i:i] = rng.choice(tricks)
        elif op == 4:
            del data[i:]
        else:
            data[i:i] = rng.choice(tricks) * rng.randint(1, 50)
    return bytes(data)


def run_budgeted(fn, arg, index):
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        return fn(arg)
    finally:
        elapsed = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert elapsed < TIME_BUDGET_S, f"input {index}: {elapsed:.2f} s"
        assert peak < MEMORY_BUDGET_MB * 1e6, f"input {index}: {peak / 1e6:.0f} MB"


def inputs(seeds, tricks, n, seed):
    rng = random.Random(seed)
    for k in range(n):
        yield k, mutate(rng.choice(seeds), tricks, rng)


def test_product_reader_gives_problems_never_exceptions():
    from disasm_gui.core.product.productfile import read_product

    seeds = [p.read_bytes() for p in sorted((ROOT / "products").glob("*.yaml"))]
    seeds.append(seeds[-1] + b"x: &a [1, 2]\ny: [*a, *a]\n")
    for k, data in inputs(seeds, YAML_TRICKS, 400, 16):
        product, problems = run_budgeted(lambda d: read_product(d, "fuzz.yaml", str(ROOT / "products")), data, k)
        assert isinstance(problems, list)
        for p in problems:
            assert "\n" not in str(p) and "\x1b" not in str(p), f"input {k}: {str(p)!r}"


GOOD_CAL_YAML = (b"%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                 b"   rows: 3\n   cols: 3\n   dt: d\n   data: [ 600., 0., 320., 0., 600., 240., 0., 0., 1. ]\n"
                 b"distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [0., 0., 0., 0., 0.]\n")
GOOD_CAL_XML = (b'<?xml version="1.0"?>\n<opencv_storage>\n<image_width>640</image_width>\n<image_height>480</image_height>\n'
                b'<camera_matrix type_id="opencv-matrix">\n  <rows>3</rows>\n  <cols>3</cols>\n  <dt>d</dt>\n'
                b"  <data>600. 0. 320. 0. 600. 240. 0. 0. 1.</data></camera_matrix>\n</opencv_storage>\n")


def test_calibration_reader_raises_only_value_error(tmp_path):
    from disasm_gui.core.product.calibration import read_calibration

    for k, data in inputs([GOOD_CAL_YAML, GOOD_CAL_XML], YAML_TRICKS + XML_TRICKS, 250, 17):
        suffix = ".xml" if data.lstrip().startswith(b"<") else ".yaml"
        path = tmp_path / f"cal{k}{suffix}"
        path.write_bytes(data)

        def read(p):
            try:
                camera = read_calibration(p)
            except ValueError as exc:
                assert "\n" not in str(exc), f"input {k}: {exc!r}"
                return None
            assert camera.width > 0 and camera.height > 0 and camera.fx > 0
            return camera

        run_budgeted(read, path, k)
        path.unlink()


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_urdf_loader_raises_only_robot_error(name):
    from disasm_gui.core.servo import urdfcheck
    from disasm_gui.core.servo.robot import RobotError, build_robot

    seed = (robots_dir() / f"{name}.urdf").read_bytes()
    robot = Robot(urdf=name, tip_frame="tool0", home=tuple([0.0] * (6 if name == "ur5" else 7)))
    for k, data in inputs([seed], XML_TRICKS, 60, 18):
        text = data.decode("utf-8", "replace")

        def load(t):
            try:
                urdfcheck.parse_urdf(t)
            except urdfcheck.UrdfError:
                pass
            assert urdfcheck.zero_axis_problem(t) is None or isinstance(urdfcheck.zero_axis_problem(t), str)
            try:
                return build_robot(t, robot, name=name)
            except RobotError:
                return None

        model = run_budgeted(load, text, k)
        if model is not None:
            assert model.n == model.home.shape[0]


def test_state_reader_raises_only_plan_state_error(tmp_path):
    from disasm_gui.core.planning.plan import PlanState, PlanStateError, load_state

    seeds = [b'{"format": "disasm-plan-state/1", "extracted": ["cover", "board"], "removed": ["s1"], "tool": "gripper"}',
             b'{"extracted": [], "removed": [], "tool": null}']
    for k, data in inputs(seeds, JSON_TRICKS, 400, 19):
        path = tmp_path / "state.json"
        path.write_bytes(data)

        def read(p):
            try:
                return load_state(p)
            except PlanStateError as exc:
                assert "\n" not in str(exc), f"input {k}: {exc!r}"
                return None

        state = run_budgeted(read, path, k)
        assert state is None or isinstance(state, PlanState)
