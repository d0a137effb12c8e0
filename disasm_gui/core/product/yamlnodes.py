"""YAML text → node tree → plain data, refusing what a product file never needs.

The node tree comes from libyaml's composer when PyYAML has it (about ten times faster than
the pure-Python one, with the same line numbers), else from the pure-Python composer. The
tree is turned into plain data (dict, list, str, int, float, bool, None) here rather than by
PyYAML's constructor, so that every refusal is a located problem and nothing runs away:

- explicit tags (``!!binary``, ``!!timestamp``, ``!!python/object``, ``!foo``) are refused;
- merge keys (``<<: *base``) are refused;
- aliases are expanded, but all of them together may not repeat more than
  ``MAX_ALIAS_VALUES`` values (a "billion laughs" alias bomb stops there, in a fraction of
  a second);
- nesting deeper than ``MAX_DEPTH`` is refused.

``compose`` and ``to_data`` are also what the minimal-diff writer (``yamlpatch``) reads.
"""

from __future__ import annotations

import re

import yaml
from yaml.constructor import SafeConstructor

from .problems import Problem, one_line
from .yamlsubset import KEYWORDS

MAX_DEPTH = 64
MAX_ALIAS_VALUES = 100_000  # values repeated by aliases, all aliases together

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

STR = "tag:yaml.org,2002:str"
INT = "tag:yaml.org,2002:int"
FLOAT = "tag:yaml.org,2002:float"
BOOL = "tag:yaml.org,2002:bool"
NULL = "tag:yaml.org,2002:null"
TIMESTAMP = "tag:yaml.org,2002:timestamp"
MERGE = "tag:yaml.org,2002:merge"
SEQ = "tag:yaml.org,2002:seq"
MAP = "tag:yaml.org,2002:map"


_TAG_CACHE = {}  # plain scalar text -> its implicit tag (numbers and names repeat a lot)


class Loader(_Base):
    """Safe loader that also reads YAML 1.2 numbers such as ``1e-3`` (PyYAML wants ``1.0e-3``).

    ``resolve`` is PyYAML's with a cache: the composer asks it for every scalar, and the
    regular expressions it tries are most of the time of a load."""

    def resolve(self, kind, value, implicit):
        if kind is yaml.ScalarNode:
            if not implicit[0]:
                return STR
            tag = _TAG_CACHE.get(value)
            if tag is None:
                tag = _Base.resolve(self, kind, value, implicit)
                if len(_TAG_CACHE) > 200_000:
                    _TAG_CACHE.clear()
                _TAG_CACHE[value] = tag
            return tag
        return SEQ if kind is yaml.SequenceNode else MAP

    def descend_resolver(self, current_node, current_index):
        pass

    def ascend_resolver(self):
        pass


Loader.add_implicit_resolver(
    FLOAT,
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)

_RESOLVER = yaml.resolver.Resolver()
_RESOLVER.yaml_implicit_resolvers = Loader.yaml_implicit_resolvers
_CONSTRUCTOR = SafeConstructor()


def compose(text, file=None):
    """(root node or None, problems). ``text`` is str or bytes (UTF-8)."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            return None, [Problem(f"not a text file (UTF-8 decoding failed at byte {exc.start})", "", file)]
    if "\x00" in text:
        return None, [Problem("not a text file (it contains NUL bytes)", "", file)]
    try:
        nodes = list(yaml.compose_all(text, Loader=Loader))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = one_line(exc.problem or exc.context or "unreadable YAML")
        return None, [Problem(f"not valid YAML: {what}", "", file, line)]
    except (yaml.YAMLError, RecursionError, ValueError, MemoryError) as exc:
        return None, [Problem(f"not valid YAML: {one_line(exc) or type(exc).__name__}", "", file)]
    nodes = [n for n in nodes if n is not None]
    if not nodes:
        return None, [Problem("the file is empty; a product needs at least format, tools and components", "", file)]
    if len(nodes) > 1:
        return None, [Problem("the file holds several YAML documents; a product is one document", "", file,
                              nodes[1].start_mark.line + 1)]
    return nodes[0], []


_SCALAR_TAGS = frozenset((STR, INT, FLOAT, BOOL, NULL, MERGE))


def explicit_tag(node):
    """A tag other than text, number, true/false, null, list and mapping on this node
    (``!!binary``, ``!!timestamp``, ``!!python/tuple``, ``!local``), or None. A date written
    plainly (``2024-05-01``) resolves to a timestamp without a tag: it is text here."""
    tag = node.tag
    if node.__class__ is yaml.ScalarNode:
        if tag in _SCALAR_TAGS:
            return None
        if tag == TIMESTAMP and not node.style and node.end_mark.index - node.start_mark.index == len(node.value):
            return None  # a date written plainly: its text is all there is (a tag would widen the span)
        return tag
    expected = MAP if node.__class__ is yaml.MappingNode else SEQ
    return None if tag == expected else tag


def _short_tag(tag: str) -> str:
    return "!!" + tag[len("tag:yaml.org,2002:"):] if tag.startswith("tag:yaml.org,2002:") else tag


class _Walk:
    def __init__(self, file, lines, problems):
        self.file = file
        self.lines = lines
        self.problems = problems
        self.seen = set()  # ids of the collection nodes walked (an alias repeats one)
        self.inside_alias = 0
        self.repeated = 0
        self.stopped = False

    def problem(self, message, path, node):
        self.problems.append(Problem(message, path, self.file, node.start_mark.line + 1))

    def data(self, node, path, depth):
        line = node.start_mark.line + 1
        if path not in self.lines:
            self.lines[path] = line
        if self.inside_alias:
            self.repeated += 1
            if self.repeated > MAX_ALIAS_VALUES:
                if not self.stopped:
                    self.stopped = True
                    self.problem(f"aliases repeat more than {MAX_ALIAS_VALUES} values (an alias bomb?); "
                                 "not read further", path, node)
                return None
        if depth > MAX_DEPTH:
            self.problem("nested too deeply", path, node)
            return None
        tag = explicit_tag(node)
        if tag is not None:
            self.problem(f"YAML tags such as '{one_line(_short_tag(tag))}' are not allowed in a product file",
                         path, node)
            return None
        cls = node.__class__
        if cls is yaml.ScalarNode:
            return self.scalar(node, path)
        again = id(node) in self.seen
        self.seen.add(id(node))
        self.inside_alias += again
        try:
            return self.collection(node, cls, path, depth)
        finally:
            self.inside_alias -= again

    def collection(self, node, cls, path, depth):
        if cls is yaml.MappingNode:
            out = {}
            for key_node, value_node in node.value:
                if key_node.__class__ is not yaml.ScalarNode:
                    self.problem("a key must be a plain name", path, key_node)
                    continue
                if key_node.tag == MERGE and not key_node.style:
                    self.problem("merge keys ('<<') are not supported in a product file; write the keys out",
                                 path, key_node)
                    continue
                key = self.scalar(key_node, path)
                if not isinstance(key, str):
                    key = str(key)
                sub = f"{path}.{key}" if path else key
                if key in out:
                    self.problem(f"key '{key}' appears twice", sub, key_node)
                    continue
                out[key] = self.data(value_node, sub, depth + 1)
            return out
        if cls is yaml.SequenceNode:
            return [self.data(item, f"{path}[{i}]", depth + 1) for i, item in enumerate(node.value)]
        return None

    def scalar(self, node, path):
        tag = node.tag
        if tag == STR:
            return node.value
        try:
            if tag == INT:
                return _CONSTRUCTOR.construct_yaml_int(node)
            if tag == FLOAT:
                return _CONSTRUCTOR.construct_yaml_float(node)
            if tag == BOOL:
                return _CONSTRUCTOR.construct_yaml_bool(node)
            if tag == NULL:
                return None
        except (ValueError, OverflowError, yaml.YAMLError) as exc:
            self.problem(f"unreadable value: {one_line(exc)}", path, node)
            return None
        # Dates and other implicit exotic scalars are kept as text so the checks name them.
        return node.value


class _Unusual(Exception):
    """The fast walk met something the full walk must report (or an alias)."""


_SCALAR = yaml.ScalarNode
_MAPPING = yaml.MappingNode
_construct_int = _CONSTRUCTOR.construct_yaml_int
_construct_float = _CONSTRUCTOR.construct_yaml_float


def _fast(node, depth, seen):
    """Plain data of a well-formed tree without tracking paths; raises _Unusual for anything
    that needs a located problem (a tag, a merge key, a duplicate key, deep nesting, an
    alias, an unreadable number): the full walk then runs and reports it."""
    cls = node.__class__
    if cls is _SCALAR:
        tag = node.tag
        if tag == STR:
            return node.value
        if tag == INT:
            return _construct_int(node)
        if tag == FLOAT:
            try:  # the same number as PyYAML's (a quarter of its time); .inf, 1:30.5, 1__0.5: PyYAML's
                return float(node.value)
            except ValueError:
                return _construct_float(node)
        if tag == BOOL:
            return KEYWORDS[node.value]  # (a bool's words are among them)
        if tag == NULL:
            return None
        raise _Unusual
    if depth > MAX_DEPTH or id(node) in seen:
        raise _Unusual
    seen.add(id(node))
    if cls is _MAPPING:
        if node.tag != MAP:
            raise _Unusual
        out = {}
        for key_node, value_node in node.value:
            if key_node.__class__ is not _SCALAR or key_node.tag != STR:
                raise _Unusual
            key = key_node.value
            if key in out:
                raise _Unusual
            out[key] = _fast(value_node, depth + 1, seen)
        return out
    if node.tag != SEQ:
        raise _Unusual
    return [_fast(item, depth + 1, seen) for item in node.value]


def read_data(root, file=None):
    """(data, problems, tree) of a composed tree: the fast walk, or the full one when the
    tree holds something to report. ``tree``: the fast walk read it, so no node is reached
    twice (no alias). Lines are left to ``line_map``, needed only for problems."""
    try:
        return _fast(root, 0, set()), [], True
    except (_Unusual, ValueError, OverflowError, KeyError, RecursionError):
        data, _, problems = to_data(root, file)
        return data, problems, False


def plain_data(root, file=None):
    """(data, problems) of a composed tree (``read_data`` without its third value)."""
    data, problems, _ = read_data(root, file)
    return data, problems


def line_map(root, tree: bool = False) -> dict:
    """{document path: line} for ``problems.line_of``: the line of every value of the tree,
    under the paths the full walk gives. Light: no values are built, and a node an alias
    repeats is not walked again (a path under an alias takes the alias's line through
    ``line_of``). ``tree`` (no node is reached twice: ``read_data``'s third value): a
    collection that starts and ends on one line records its own line only; the paths of its
    values, all on that line, take it through ``line_of`` (a flow-style file's map is a sixth
    of the full one)."""
    lines = {}
    seen = set()
    stack = [(root, "")]
    while stack:
        node, path = stack.pop()
        if path not in lines:
            lines[path] = node.start_mark.line + 1
        cls = node.__class__
        if cls is _SCALAR or id(node) in seen:
            continue
        if tree and node.start_mark.line == node.end_mark.line:
            continue
        seen.add(id(node))
        if cls is _MAPPING:
            for key_node, value_node in node.value:
                if key_node.__class__ is _SCALAR:
                    key = key_node.value
                    stack.append((value_node, f"{path}.{key}" if path else key))
        else:
            for i, item in enumerate(node.value):
                stack.append((item, f"{path}[{i}]"))
    return lines


def to_data(root, file=None, lines=None):
    """(data, {path: line}, problems) of a composed node tree."""
    lines = {} if lines is None else lines
    problems = []
    try:
        data = _Walk(file, lines, problems).data(root, "", 0)
    except RecursionError:
        return None, {}, [Problem("the document is nested too deeply", "", file)]
    return data, lines, problems
