"""Loading and saving product files: round trip, atomic save, unreadable input."""

from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from disasm_gui.core.product.model import Pose
from disasm_gui.core.product.problems import ProductError
from disasm_gui.core.product.productfile import dump_product_text, save_product
from disasm_gui.core.loading import load_product, product_from_text, read_product

ROOT = Path(__file__).resolve().parents[1]
PRODUCTS = sorted((ROOT / "products").glob("*.yaml"))


@pytest.mark.parametrize("path", PRODUCTS, ids=lambda p: p.name)
def test_bundled_products_load_and_round_trip(path, tmp_path):
    import shutil

    product = load_product(path)
    shutil.copytree(path.parent / "meshes", tmp_path / "meshes")  # mesh paths are relative
    out = tmp_path / path.name
    save_product(product, out)
    again = load_product(out)
    assert again == product
    # saved with no edit: the very same bytes (comments, order, spelling kept)
    assert out.read_bytes() == path.read_bytes()
    # and a fresh dump of what was read back is stable
    assert dump_product_text(again) == dump_product_text(product)


def test_minimal_has_what_the_file_says():
    p = load_product(ROOT / "products" / "minimal.yaml")
    assert p.component_ids() == ["cover", "board", "chassis"]
    assert p.tool("screwdriver").standoff == 0.25
    assert p.tool("gripper").standoff == 0.3  # default
    assert p.component("chassis").name == "Chassis"
    assert p.component("cover").pose == Pose((0.49, 0.11, 0.12), (0.0, 0.0, -1.5708))
    assert p.servo.weight == 0.05 and p.servo.gain == 1.0
    assert p.unions[1].kind == "closure" and p.unions[1].between == ("cover", "board")
    assert p.fastener("s1").costs == {"screwdriver": 2.0}


def test_defaults_fill_in_the_optional_keys():
    p = product_from_text("format: disasm-product/1\ntools: []\ncomponents: [{id: a}]\n")
    assert p.name == "Untitled product"
    assert p.components[0].name == "a"
    assert p.robot.urdf == "ur5" and p.robot.tip_frame == "tool0"
    assert p.camera.fx == 800 and p.camera.width == 640
    assert p.servo.max_iterations == 1000 and p.servo.interaction == "current"
    assert p.planner.initial_tool is None
    # defaults are not written back
    assert "servo" not in yaml.safe_load(dump_product_text(p))


def test_save_is_atomic_and_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    p = load_product(ROOT / "products" / "minimal.yaml")
    target = tmp_path / "box.yaml"
    target.write_text("old content")
    import disasm_gui.core.product.files as files

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "replace", boom)
    with pytest.raises(ProductError) as err:
        save_product(p, target)
    assert "no space left" in str(err.value)
    assert target.read_text() == "old content"
    assert [f.name for f in tmp_path.iterdir()] == ["box.yaml"]  # no temporary left behind


def test_save_into_missing_folder_is_a_product_error(tmp_path):
    p = load_product(ROOT / "products" / "minimal.yaml")
    with pytest.raises(ProductError) as err:
        save_product(p, tmp_path / "nope" / "x.yaml")
    assert "cannot write" in str(err.value)


@pytest.mark.parametrize(
    "text, expected",
    [
        (b"", "empty"),
        (b"\x00\x01\x02binary", "not a text file"),
        (b"\xff\xfe\xfa", "UTF-8"),
        (b"format: [unclosed", "not valid YAML"),
        (b"- just\n- a list\n", "must be a mapping"),
        (b"a: 1\n---\nb: 2\n", "several YAML documents"),
        (b"format: disasm-product/1\ntools: []\ncomponents: [{id: a, pose: {xyz: [1e400, 0, 0]}}]", "finite"),
        (b"format: disasm-product/1\ntools: []\ncomponents: [{id: a, pose: {xyz: [" + b"9" * 400 + b", 0, 0]}}]", "too large"),
        (b"format: disasm-product/1\nformat: x\ntools: []\ncomponents: []", "appears twice"),
        (b"&a [*a]", "must be a mapping"),
    ],
)
def test_broken_files_give_problems_not_exceptions(text, expected):
    product, problems = read_product(text, "broken.yaml")
    assert problems, "a broken file must report a problem"
    assert any(expected in p.message for p in problems), [str(p) for p in problems]
    assert all(p.file == "broken.yaml" for p in problems)


def test_missing_file_is_a_product_error(tmp_path):
    with pytest.raises(ProductError) as err:
        load_product(tmp_path / "absent.yaml")
    assert "cannot read" in str(err.value)


def test_problems_carry_the_yaml_line():
    text = (
        "format: disasm-product/1\n"      # 1
        "tools: [{id: t}]\n"              # 2
        "components:\n"                   # 3
        "  - {id: a}\n"                   # 4
        "  - {id: b}\n"                   # 5
        "unions:\n"                       # 6
        "  - {between: [a, b], costs: {t: 1}}\n"   # 7
        "  - {between: [a, zz], costs: {t: 1}}\n"  # 8
    )
    _, problems = read_product(text, "p.yaml")
    assert [str(p) for p in problems] == ["p.yaml:8: unions[1].between[1]: unknown component 'zz'"]


yaml_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True),
    st.text(max_size=8), st.sampled_from(["ur5", "a", "t", "contact", "closure", "disasm-product/1"]),
)
yaml_values = st.recursive(
    yaml_scalars,
    lambda children: st.one_of(
        st.lists(children, max_size=4),
        st.dictionaries(
            st.sampled_from(["id", "name", "tools", "components", "fasteners", "subassemblies", "unions",
                             "between", "kind", "costs", "route", "members", "fastens", "pose", "xyz", "rpy",
                             "features", "robot", "camera", "servo", "planner", "format", "t", "a"]),
            children, max_size=5,
        ),
    ),
    max_leaves=25,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=yaml_values)
def test_random_documents_never_raise(doc):
    try:
        text = yaml.safe_dump(doc)
    except Exception:  # some generated values cannot even be dumped; nothing to test
        return
    product, problems = read_product(text, "random.yaml")
    if not problems:
        assert product is not None


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=200))
def test_random_bytes_never_raise(data):
    read_product(data, "bytes.yaml")


@settings(max_examples=150, deadline=None)
@given(cut=st.integers(0, 4000), junk=st.text(max_size=5))
def test_mangled_bundled_product_never_raises(cut, junk):
    text = (ROOT / "products" / "desktop_pc.yaml").read_text()
    cut = cut % len(text)
    product, problems = read_product(text[:cut] + junk + text[cut + 3:], "mangled.yaml")
    assert product is not None or problems


FLOAT_FORMS = ["1.0", "-0.0", "+1.5", ".5", "1.", "1e-3", "1.e5", "-1E+3", "1_000.5", "1__0.5", "1:30.5",
               "-1:30.5", ".inf", "-.inf", ".NaN", "1.0_", "6.02e23", "-0.197"]


@pytest.mark.parametrize("text", FLOAT_FORMS)
def test_the_fast_walk_reads_a_float_as_pyyaml_does(text):
    """The fast walk reads numbers with float() and falls back to PyYAML's constructor where
    float() refuses: every YAML float form gives PyYAML's value, sign of zero included."""
    import math

    from disasm_gui.core.product import yamlnodes

    root, problems = yamlnodes.compose(f"a: {text}")
    assert not problems and root.value[0][1].tag == yamlnodes.FLOAT
    reference = yaml.constructor.SafeConstructor().construct_yaml_float(root.value[0][1])
    got, problems = yamlnodes.plain_data(root)
    assert not problems
    value = got["a"]
    if math.isnan(reference):
        assert math.isnan(value)
    else:
        assert value == reference and math.copysign(1.0, value) == math.copysign(1.0, reference)


def _one_line_cases():
    from disasm_gui.core.product.generate import generate_product

    texts = {p.name: p.read_text() for p in sorted((ROOT / "products").glob("*.yaml"))}
    texts["generated 300"] = dump_product_text(generate_product(300, 1))
    texts["block style"] = "format: disasm-product/1\ntools:\n- id: t\n  standoff:\n  - 1\n  - 2\ncomponents: []\n"
    texts["flow over lines"] = "format: x\ncomponents: [{id: a,\n  pose: {xyz: [1,\n   2, 3]}}, {id: b}]\n"
    return texts


@pytest.mark.parametrize("name", list(_one_line_cases()))
def test_the_short_line_map_gives_every_path_the_full_maps_line(name):
    """Without aliases, a collection on one line records its own line only: every path of
    the full map (and one below each) gets the same line through line_of."""
    from disasm_gui.core.product import yamlnodes
    from disasm_gui.core.product.problems import line_of

    root, problems = yamlnodes.compose(_one_line_cases()[name])
    assert not problems
    _, _, tree = yamlnodes.read_data(root)
    assert tree
    full, short = yamlnodes.line_map(root), yamlnodes.line_map(root, tree=True)
    for path, line in full.items():
        assert line_of(path, short) == line, path
        assert line_of(path + ".below", short) == line_of(path + ".below", full), path
    if name in ("generated 300", "flow over lines"):
        assert len(short) < len(full)
