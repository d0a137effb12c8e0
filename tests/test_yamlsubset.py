"""yamlsubset reads what PyYAML's composer + yamlnodes read, or declines.

Every text it accepts must give the data of ``yamlnodes.compose`` + ``read_data`` (same
types, the sign of zero, key order) and, through ``problems.line_of``, the line
``yamlnodes``' full map gives every path. Checked on the bundled products, fresh dumps,
generated products, hand-written cases, data dumped by the writer's dumper in random
styles, and thousands of mutated files; and loading gives the same problems, lines
included, either way."""

import math
import random
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from disasm_gui.core.product import productfile, yamlnodes, yamlsubset
from disasm_gui.core.product.generate import generate_product
from disasm_gui.core.product.problems import line_of
from disasm_gui.core.product.productfile import dump_product_text, load_product, read_product

ROOT = Path(__file__).resolve().parents[1]
PRODUCTS = sorted((ROOT / "products").glob("*.yaml"))


def same(a, b):
    """Equal data, types included (1 is not 1.0 nor True), -0.0 apart from 0.0, key order."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        if math.isnan(a):
            return math.isnan(b)
        return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
    return a == b


def compare(text):
    """'declined', or 'one row'/'rows' (a flow collection spans rows) after checking the
    subset's reading against PyYAML's: data, and the line of every path."""
    fast = yamlsubset.read(text)
    if fast is None:
        return "declined"
    root, problems = yamlnodes.compose(text)
    assert root is not None, problems
    data, problems, _ = yamlnodes.read_data(root)
    assert problems == []
    fast_data, lines = fast
    assert same(fast_data, data)
    full, short = yamlnodes.to_data(root)[1], lines()
    for path, line in full.items():
        assert line_of(path, short) == line, path
    reader = yamlsubset._Reader(text.replace("\r\n", "\n"))  # as read() does
    reader.read()
    return "rows" if reader.spans else "one row"


HAND = {
    "blocks": """\
# a comment
format: disasm-product/1   # and one after a value
name: Two words  and more
tools:
  - {id: a, name: Electric screwdriver, change_cost: 3.0}
  - id: b
    standoff: 0.25
components:
- id: c0
  pose: {xyz: [0.5, -0.0, 1e-3], rpy: [0, 0, -1.5708]}
- id: c1

  features:
  - [1, 2, 3]
  -   [4, 5, 6]
nested:
  deeper:
    deepest: [[], {}, [[1]], {a: {b: [c]}}]
  back: 1
after: yes
""",
    "block scalars of every kind": """\
a: 1
b: -0
c: -0.0
d: 1.5e+3
e: .inf
f: -.inf
g: 0x1F
h: 012
i: 1_000
j: +1
k: ~
l: 'it''s'
m: "double"
n: it's
o: a, b
p: True
q: off
r: Null
s: .5
t: 1.
u: 3 screws
v: '1'
w: ''
x: 123456789012345678901234567890
y: 1e400
z: _x
""",
    "flow values of every kind": """\
a: [1, -0, -0.0, 1e5, 1E-5, 2.5, 0, 10, 123456789012345678901234567890, 1e400]
b: [yes, No, ON, off, true, FALSE, null, Null, NULL, y, n, NaN, Infinity, nULL]
c: {k: v, two words: x y, spaced: a  b, slash: a/b, dot: a.b, dash: a-b, odd: a&b*c!d|e%f~g^h$i@j=k<l>m;n+o(p)}
d: [été, a é]
""",
    "flow over rows": """\
tools:
  - {id: screwdriver, name: Electric screwdriver, change_cost: 3.0, standoff: 0.25,
     yaw: 0.0}
  - {id: gripper, name: Parallel
     gripper, change_cost: 2.0}
components:
  - {id: side_cover, features: [[-0.018, -0.027, 0.01], [0.018, -0.027, 0.01]],
     name: Side cover, pose: {xyz: [0.505, 0.13, 0.09], rpy: [0, 0, -1.5708]},   # comment
     shape: {box: [0.06, 0.09, 0.02]}}
""",
}

DECLINED = {
    "tab": "a:\t1\n",
    "carriage return": "a: 1\rb: 2\r",
    "carriage return in a row": "a: x\ry\n",
    "line separator": "a: x\u2028y\n",
    "byte-order mark": "\ufeffa: 1\n",
    "control character": "a: \x07\n",
    "document marker": "---\na: 1\n",
    "directive": "%YAML 1.1\n---\na: 1\n",
    "anchor and alias": "a: &x [1]\nb: *x\n",
    "tag": "a: !!binary aGk=\n",
    "local tag": "a: !thing 1\n",
    "merge key": "a: {b: 1}\nc:\n  <<: {b: 2}\n",
    "block scalar": "a: |\n  text\n",
    "folded scalar": "a: >\n  text\n",
    "plain over rows": "a: one\n  two\n",
    "quoted over rows": "a: 'one\n  two'\n",
    "empty value": "a:\nb: 1\n",
    "empty value at the end": "a: 1\nb:\n",
    "lone dash": "a:\n-\n  b: 1\n",
    "dash and spaces": "a:\n-   \n- b\n",
    "duplicate key": "a: 1\na: 2\n",
    "duplicate flow key": "a: {b: 1, b: 2}\n",
    "keyword key": "yes: 1\n",
    "keyword flow key": "a: {on: 1}\n",
    "quoted key": "'a': 1\n",
    "number key": "1: a\n",
    "quotes in flow": "a: ['x', y]\n",
    "two collections": "a: [1], [2]\n",
    "text after a collection": "a: [1] b\n",
    "trailing comma": "a: [1, 2,]\n",
    "key over rows in flow": "a: {b: 1, long\n  key: 2}\n",
    "date": "a: 2024-05-01\n",
    "date in flow": "a: [2024-05-01]\n",
    "minus infinity in flow": "a: [-Infinity]\n",
    "hash in text": "a: part#2\n",
    "colon in text": "a: b:c\n",
    "colon in flow": "a: [b:c]\n",
    "root sequence": "- a\n- b\n",
    "root scalar": "just text\n",
    "empty": "",
    "comments only": "# nothing\n",
    "indented root": "  a: 1\n",
    "misplaced dash": "a: 1\n- b\n",
    "misplaced key": "a:\n  b: 1\n   c: 2\n",
    "deep block": "".join(f"{' ' * 2 * k}k{k}:\n" for k in range(20)) + " " * 40 + "v: 1\n",
    "deep flow": "a: " + "[" * 20 + "]" * 20 + "\n",
    "dedented flow row": "a:\n  b: [1,\n  2]\n",
    "blank row in flow": "a: [1,\n\n  2]\n",
}


def _generated(n, seed):
    return dump_product_text(generate_product(n, seed))


@pytest.mark.parametrize("path", PRODUCTS, ids=lambda p: p.name)
def test_bundled_products_and_their_fresh_dumps_read_as_pyyaml_reads_them(path):
    assert compare(path.read_text()) == "rows"
    assert compare(dump_product_text(load_product(path))) == "one row"


@pytest.mark.parametrize("n, seed", [(5, 1), (40, 2), (300, 3)])
def test_generated_products_read_as_pyyaml_reads_them(n, seed):
    assert compare(_generated(n, seed)) in ("one row", "rows")  # long member lists wrap


@pytest.mark.parametrize("name", HAND)
def test_hand_written_cases_read_as_pyyaml_reads_them(name):
    assert compare(HAND[name]) == ("rows" if name == "flow over rows" else "one row")


@pytest.mark.parametrize("path", PRODUCTS, ids=lambda p: p.name)
def test_rows_ending_in_cr_lf_read_as_pyyaml_reads_them(path):
    assert compare(path.read_text().replace("\n", "\r\n")) == "rows"
    assert compare(dump_product_text(load_product(path)).replace("\n", "\r\n")) == "one row"


def test_hand_written_values_are_the_ones_yaml_1_1_gives():
    """A few values written out, so that the comparison above cannot pass on a shared bug."""
    data = yamlsubset.read(HAND["block scalars of every kind"])[0]
    assert data["b"] == 0 and type(data["b"]) is int
    assert math.copysign(1.0, data["c"]) == -1.0
    assert data["g"] == 31 and data["h"] == 10 and data["i"] == 1000 and data["j"] == 1
    assert data["k"] is None and data["p"] is True and data["q"] is False and data["r"] is None
    assert data["l"] == "it's" and data["n"] == "it's" and data["o"] == "a, b"
    assert data["s"] == 0.5 and data["t"] == 1.0 and data["u"] == "3 screws" and data["v"] == "1"
    assert data["y"] == math.inf
    flow = yamlsubset.read(HAND["flow values of every kind"])[0]
    assert flow["b"] == [True, False, True, False, True, False, None, None, None, "y", "n", "NaN",
                         "Infinity", "nULL"]
    assert flow["c"]["two words"] == "x y" and flow["c"]["spaced"] == "a  b"
    rows = yamlsubset.read(HAND["flow over rows"])[0]
    assert rows["tools"][1]["name"] == "Parallel gripper"  # a row break reads as one space


@pytest.mark.parametrize("name", DECLINED)
def test_what_it_cannot_read_as_pyyaml_does_is_declined(name):
    assert yamlsubset.read(DECLINED[name]) is None


_PLAIN_TEXT = st.text(alphabet="abcxyz _-./()", min_size=1, max_size=12).filter(
    lambda s: s[0].isalpha() and s == s.strip())
_SCALARS = st.one_of(
    st.integers(-10**20, 10**20), st.floats(allow_nan=False), st.booleans(), st.none(),
    _PLAIN_TEXT, st.sampled_from(["yes", "no", "null", "~", "1e5", "012", "0x1F", "a b", "é"]),
)
_KEYS = st.from_regex(r"[a-z_][a-z0-9_]{0,6}", fullmatch=True)
_DATA = st.recursive(_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(_KEYS, inner, max_size=4)), max_leaves=25)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.dictionaries(_KEYS, _DATA, min_size=1, max_size=5),
       flow=st.sampled_from([False, None, True]), width=st.sampled_from([20, 40, 100]),
       indent=st.sampled_from([2, 4]))
def test_what_the_writers_dumper_writes_reads_as_pyyaml_reads_it(data, flow, width, indent):
    text = yaml.dump(data, Dumper=productfile._dumper(), sort_keys=False, allow_unicode=True,
                     default_flow_style=flow, width=width, indent=indent)
    compare(text)


_ALPHABET = list(":- #'\"[]{},\n&*!|>?~%@.0123456789abyn\t\r_") + [
    "yes", "null", "~", ".inf", "0x1F", "1e5", "012", "-0", "2024-01-01", ": ", "- ", "  ",
    "\n  ", "\n- ", "<<", "on", "NULL", "True", "*a", "&a ", "!!str ", "-Infinity", "NaN", "1.",
    ".5", "[", "]}",
]
_VALUES = [
    "yes", "No", "ON", "off", "null", "Null", "~", ".inf", "-.inf", ".nan", "0x1F", "0o7", "0b11",
    "1e5", "1E-5", "1.5e+3", "012", "-0", "-0.0", "+1", "+1.5", "1.", ".5", "1_000", "1:30",
    "2024-01-01", "a b", "a  b", "Side cover (2)", "x=y", "=", "<<", "a&b", "-a", "-", "_x", "NaN",
    "Infinity", "-Infinity", "1e400", "123456789012345678901234567890", "00", "1e5x", "y", "é",
    "a.b", "a/b", "a:b", "a?b", "a#b", "a|b", "%a", "@a", "`a", "a\\b",
]


def _mutate(text, rng):
    for _ in range(rng.randint(1, 3)):
        op = rng.random()
        if op < 0.35:
            i = rng.randrange(len(text) + 1)
            text = text[:i] + rng.choice(_ALPHABET) + text[i:]
        elif op < 0.5:
            i = rng.randrange(len(text))
            text = text[:i] + text[i + 1:]
        elif op < 0.65:
            rows = text.split("\n")
            rows.insert(rng.randrange(len(rows)), rows[rng.randrange(len(rows))])
            text = "\n".join(rows)
        elif op < 0.8:
            rows = text.split("\n")
            i = rng.randrange(len(rows))
            rows[i] = " " * rng.randint(0, 4) + rows[i].lstrip(" ") if rng.random() < 0.5 \
                else rows[i][rng.randint(0, 3):]
            text = "\n".join(rows)
        else:
            words = list(re.finditer(r"(?<=[\[{, ])[A-Za-z0-9_.\-]+(?=[\]},\n])", text))
            if words:
                m = rng.choice(words)
                text = text[:m.start()] + rng.choice(_VALUES) + text[m.end():]
    return text


def test_mutated_files_read_as_pyyaml_reads_them_or_are_declined():
    """Thousands of mutated products and cases: every one read is read as PyYAML reads it;
    the test counts that many were read, so it cannot pass by declining everything."""
    seeds = [p.read_text() for p in PRODUCTS] + [_generated(12, 2), _generated(30, 3)]
    seeds += list(HAND.values())
    rng = random.Random(20261222)
    outcomes = {"declined": 0, "one row": 0, "rows": 0}
    for _ in range(2500):
        outcomes[compare(_mutate(rng.choice(seeds), rng))] += 1
    assert outcomes["one row"] > 150 and outcomes["rows"] > 150, outcomes


def _problems(text, monkeypatch, fast):
    """(product, problems, read by the subset) of loading ``text`` through the subset or,
    the subset made to decline, through PyYAML."""
    read = yamlsubset.read
    used = []
    with monkeypatch.context() as m:
        m.setattr(yamlsubset, "read", lambda text: used.append(read(text) if fast else None) or used[-1])
        product, problems = read_product(text, "p.yaml", str(ROOT / "products"))
    return product, problems, bool(used) and used[0] is not None


@pytest.mark.parametrize("path", PRODUCTS, ids=lambda p: p.name)
def test_loading_gives_the_same_problems_and_lines_either_way(path, monkeypatch):
    """Broken products (an unknown id, a wrong type, a bad number, a missing key, an unknown
    key), read through the subset and through PyYAML: the same problems, lines included."""
    rng = random.Random(path.name)
    texts = [path.read_text(), dump_product_text(load_product(path))]
    broken = 0
    for _ in range(60):
        text = rng.choice(texts)
        words = list(re.finditer(r"(?<=[\[{, ])[A-Za-z0-9_.\-]+(?=[\]},\n])", text))
        m = rng.choice(words)
        text = text[:m.start()] + rng.choice(["nosuchpart", "-1", "yes", "1e400", "x y", "[1]", "{}"]) \
            + text[m.end():]
        fast_product, fast_problems, subset = _problems(text, monkeypatch, fast=True)
        slow_product, slow_problems, pyyaml_only = _problems(text, monkeypatch, fast=False)
        assert not pyyaml_only
        assert fast_problems == slow_problems
        assert fast_product == slow_product
        broken += bool(slow_problems) and subset
    assert broken > 10  # broken products the subset read


def test_reading_a_product_in_the_subset_does_not_import_pyyaml(tmp_path):
    """``disasm validate products/minimal.yaml`` must not pay for PyYAML's import (its
    reader compiles a large character class); a save, or a file outside the subset, does."""
    import subprocess
    import sys

    code = ("import sys\n"
            "from disasm_gui.core.loading import load_product, check_file\n"
            "load_product(sys.argv[1])\n"
            "print('yaml' in sys.modules)\n"
            "check_file(sys.argv[2])\n"
            "print('yaml' in sys.modules)\n")
    outside = tmp_path / "outside.yaml"
    outside.write_text("format: disasm-product/1\nname: &n x\n")  # an anchor: PyYAML reads it
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "products" / "minimal.yaml"), str(outside)],
                         capture_output=True, text=True, check=True, cwd=ROOT).stdout.split()
    assert out == ["False", "True"]


def test_the_odd_characters_are_the_complement_of_what_the_subset_reads():
    """_ODD lists the few odd ranges; on every code point it agrees with the complement of
    newline and YAML's printable characters less tab, CR, NEL, the line and paragraph
    separators and the byte-order mark."""
    every = "".join(map(chr, range(0x110000)))
    complement = re.compile("[^\n\x20-\x7e\xa0-\u2027\u202a-\ud7ff\ue000-\ufefe\uff00-\ufffd\U00010000-\U0010ffff]")
    assert yamlsubset._ODD.findall(every) == complement.findall(every)
    assert "\t" in yamlsubset._ODD.findall(every) and "\n" not in yamlsubset._ODD.findall(every)


def test_the_keyword_table_is_pyyamls_true_false_and_null_words():
    """KEYWORDS (read by the subset and by yamlnodes' fast walk) against PyYAML's resolver
    and constructor, and a few spellings that are text."""
    loader = yaml.SafeLoader("")
    for word, value in yamlsubset.KEYWORDS.items():
        tag = yamlnodes._RESOLVER.resolve(yaml.ScalarNode, word, (True, False))
        assert tag in (yamlnodes.BOOL, yamlnodes.NULL), word
        assert loader.construct_object(yaml.ScalarNode(tag, word)) is value, word
    for word in ("tRUE", "y", "n", "Yes!", "nul", "~"):
        assert word not in yamlsubset.KEYWORDS
