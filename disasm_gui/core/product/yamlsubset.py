"""The YAML product files are written in, read without a node tree; anything else declined.

PyYAML's composer builds a Python node object, with two marks, for each of the ~50,000
values of a 1000-component product: that was half the time of loading one. ``read`` reads
the subset of YAML that ``save_product`` writes, and that people write by hand, straight
into plain data and a {path: line} map. It returns None for anything outside the subset,
and the file is then read by ``yamlnodes`` as before. Whatever it accepts, it reads into
the same data as ``yamlnodes.compose`` + ``read_data``, with the same lines for
``problems.line_of`` (tests compare the two on products and on thousands of mutated files).

The subset, line by line:

- block mappings whose keys are plain words (``[A-Za-z_][A-Za-z0-9_.-]*``, not a YAML
  keyword such as ``yes`` or ``null``), block sequences (indented or not) and mappings
  that start on a sequence's dash (``- id: c0``);
- after a key or a dash: a nested block on the next lines, or on the same line a plain
  scalar, a quoted one without escapes, or a flow collection (``[..]``, ``{..}``) that may
  go on over more lines; plain scalars inside flow collections are numbers (JSON's form) or
  words: they start with a letter, ``_`` or a character past ASCII and hold only those,
  digits, spaces and ``.-/()+;=<>&*!|%~^$@``;
- comment lines, and `` #`` comments on lines without quotes.

Rows may end in CR LF. Declined (the slow path reads, and reports, them): tabs, other line
breaks, a byte-order mark, control characters, document markers and directives, anchors,
aliases, tags, block scalars (``|``, ``>``), plain or quoted scalars over several lines,
empty values, duplicate keys, keys that are not plain words, quotes in flow collections,
nesting over 16 levels in a block or in a flow collection.

Flow collections are read in one go: all of them are joined into one JSON array, their
plain words quoted and YAML 1.1's true/false/null words replaced by regular expressions,
and ``json.loads`` reads it. The lines of the values inside a flow collection over several
rows are asked of PyYAML's composer, on those rows alone, when a problem needs them.
"""

from __future__ import annotations

import json
import re

MAX_BLOCK_DEPTH = 16
MAX_FLOW_DEPTH = 16

# Characters a product file in the subset never holds (PyYAML reads or refuses them).
# (Written as the few odd ranges: the complement, as a negated class, takes 9 ms to compile.)
_ODD = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\ud800-\udfff\ufeff\ufffe\uffff]")
# Every row: its indent, a dash (with its spaces), a lone dash, a key (its colon and spaces
# dropped), and the rest.
_ROW = re.compile(r"^( *)(?:(- +)|(-)$)?(?:([A-Za-z_][A-Za-z0-9_.\-]*):(?: +|$))?(.*)$", re.M)
_SINGLE = re.compile(r"'((?:[^']|'')*)'")
_DOUBLE = re.compile(r'"([^"\\]*)"')
# The first character of a word: a letter, "_", or any other character past ASCII (no YAML
# implicit type starts with one of those), written as its complement's few ranges.
_FIRST = r"[^\x00-\x40\x5b-\x5e\x60\x7b-\x9f]"
# A plain scalar in block context starting so (quotes may follow, as in "it's"): YAML
# resolves it to text unless it is one of the KEYWORDS.
_WORDS = re.compile(_FIRST + r"[^:#\[\]{}\\]*")
# Numbers as JSON writes them: YAML 1.1 (with 1e-3 read as a number, as yamlnodes does)
# reads them as the same int or float.
_NUMBER = re.compile(r"-?(?:0|[1-9][0-9]*)(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?")
# Other plain scalars in block context (012, .inf, ~ and the like), typed by PyYAML's resolver.
_OTHER = re.compile(r"[0-9+.~]|-[^ ]")
# YAML 1.1's true/false and null words, as PyYAML's resolver reads them (yamlnodes' fast
# walk reads a bool with this table too).
KEYWORDS = {
    **dict.fromkeys(("true", "True", "TRUE", "yes", "Yes", "YES", "on", "On", "ON"), True),
    **dict.fromkeys(("false", "False", "FALSE", "no", "No", "NO", "off", "Off", "OFF"), False),
    **dict.fromkeys(("null", "Null", "NULL"), None),
}
# In the joined flow text: a plain word after an opening bracket, a comma or a space (to
# be quoted: a word after a space that is not after a delimiter leaves two values side by
# side, which JSON refuses), then the keyword words (quoted by then) made JSON's true,
# false and null. Checking the character before the first one, rather than looking behind
# at every position, lets the search skip to the letters.
_W = r"[^\x00-\x20\"#',:?\[\]\\`{}\x7f-\x9f]"  # letters, digits, !$%&()*+-./;<=>@^_|~, past ASCII
_WORD = re.compile(rf"({_FIRST}(?<=[\[{{, ].){_W}*(?: +{_W}+)*)(?= *(?:[\]}},]|: ))")
# The same when flow collections went on over several rows (joined by newlines): a key is
# on one row; a value may go on over rows (each newline then reads as one space).
_WORD_ROWS = re.compile(rf"({_FIRST}(?<=[\[{{, \n].)(?:{_W}*(?: +{_W}+)*(?= *: )"
                        rf"|{_W}*(?:[ \n]+{_W}+)*(?=[ \n]*[\]}},])))")
# (The look-ahead at the first letters first: a third faster over the quotes of every word.)
_KEYWORD = re.compile('"(?=[' + "".join(sorted({w[0] for w in KEYWORDS})) + '])(?:' + "|".join(KEYWORDS) + ')"')
_JSON_KEYWORDS = {f'"{word}"': json.dumps(value) for word, value in KEYWORDS.items()}
_BRACKETS = re.compile(r"[\[\]{}]")
_MISSING = object()


class _Decline(Exception):
    """The text is outside the subset."""


def read(text: str):
    """(data, lines) of YAML text in the subset, or None outside it. ``lines()`` gives the
    {path: line} map for ``problems.line_of``: every path gets the line ``yamlnodes``' map
    gives it (a flow collection on one row records its own line only, as there)."""
    if "\r" in text:
        text = text.replace("\r\n", "\n")  # one line break to YAML too; a lone CR stays odd
    if not text.replace("\n", " ").isprintable() and _ODD.search(text) is not None:
        return None  # (every odd character is one Python does not print: the quick test first)
    try:
        return _Reader(text).read()
    except (_Decline, ValueError, RecursionError):
        return None


def _pairs(pairs):
    out = dict(pairs)
    if len(out) != len(pairs):
        raise _Decline  # a duplicate key: yamlnodes names it
    return out


def _refuse(name):
    raise _Decline  # -Infinity: YAML text, JSON a number


def _flow_depth(text):
    depth = deepest = 0
    for ch in _BRACKETS.findall(text):
        depth += 1 if ch in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


def _cut_comment(row):
    """A row without its `` #`` comment; rows with quotes (where "#" may be text) declined."""
    if "'" in row or '"' in row:
        raise _Decline
    k = row.find(" #")
    if k >= 0:
        row = row[:k]
    if "#" in row:
        raise _Decline  # "a#b": text in YAML, but rare enough to leave to yamlnodes
    return row


class _Reader:
    def __init__(self, text):
        self.text = text
        self.rows = text.split("\n")
        self.lines = {}
        self.flows = []  # flow collections' texts, in file order
        self.slots = []  # (container, key or index) each flow collection's value goes to
        self.spans = []  # (path, first row, end row) of each flow collection over several rows
        self.scalars = {}  # block plain scalar text -> value, for this read

    def read(self):
        table = _ROW.findall(self.text)  # (indent, dash, lone dash, key, rest) of every row
        lines = self.lines
        stack = []  # frames [indent, container, path, is_mapping]
        pending = None  # (mapping, key, path, indent) of a "key:" waiting for its block
        root = None
        i = 0
        n = len(table)
        while i < n:
            indent, dash, lone, key, rest = table[i]
            i += 1
            if "#" in rest:
                if rest[0] == "#":
                    if dash or key:
                        raise _Decline  # an empty value with a comment
                    continue
                rest = _cut_comment(rest)
            if rest and rest[-1] == " ":
                rest = rest.rstrip(" ")
            if not (rest or key or dash):
                if lone:
                    raise _Decline  # a lone dash: the item on the next rows
                continue
            indent = len(indent)
            if root is None:
                if indent or dash or not key:
                    raise _Decline  # a product is a mapping at the left margin
                root = {}
                lines[""] = i
                stack.append([0, root, "", True])
            elif pending is not None:
                mapping, pkey, path, pindent = pending
                pending = None
                if indent > pindent or (indent == pindent and dash):
                    value = [] if dash else {}
                    mapping[pkey] = value
                    lines[path] = i
                    if len(stack) >= MAX_BLOCK_DEPTH:
                        raise _Decline
                    stack.append([indent, value, path, not dash])
                else:
                    raise _Decline  # an empty value (null): yamlnodes gives its line
            else:
                while stack[-1][0] > indent:
                    stack.pop()
                    if not stack:
                        raise _Decline
                top = stack[-1]
                if key and not dash and not top[3] and top[0] == indent:
                    stack.pop()  # a key after an unindented sequence ends it
                    if not stack:
                        raise _Decline
                    top = stack[-1]
                if top[0] != indent:
                    raise _Decline  # a continuation row or a misplaced entry
            top = stack[-1]
            if dash:
                if top[3]:
                    raise _Decline  # a dash where the mapping wants a key
                seq = top[1]
                path = f"{top[2]}[{len(seq)}]"
                lines[path] = i
                if key:
                    mapping = {}
                    seq.append(mapping)
                    if len(stack) >= MAX_BLOCK_DEPTH:
                        raise _Decline
                    top = [indent + len(dash), mapping, path, True]
                    stack.append(top)
                else:
                    if not rest:
                        raise _Decline  # "- " and nothing: an empty item, or one on the next rows
                    seq.append(None)
                    seq[-1], i = self.value(rest, seq, len(seq) - 1, path, indent, i)
                    continue
            elif not key or not top[3]:
                raise _Decline  # not "key: value" where a mapping wants one
            mapping = top[1]
            if key in mapping or key in KEYWORDS:
                raise _Decline  # a duplicate, or a key YAML reads as true/false/null
            path = f"{top[2]}.{key}" if top[2] else key
            if not rest:
                mapping[key] = None  # its place in the key order, until its block is read
                pending = (mapping, key, path, top[0])
                continue
            lines[path] = i
            mapping[key], i = self.value(rest, mapping, key, path, top[0], i)
        if root is None or pending is not None:
            raise _Decline
        self.fill()
        return root, self.all_lines

    def clean(self, row):
        """A continuation row without its comment and trailing spaces ('' for a blank or
        comment row)."""
        if "#" in row:
            if row.lstrip(" ").startswith("#"):
                return ""
            row = _cut_comment(row)
        return row.rstrip(" ")

    def value(self, rest, container, key, path, indent, i):
        """(value, next row) of the text after a key or a dash; a flow collection's value is
        filled in later (``fill``)."""
        first = rest[0]
        if first == "[" or first == "{":
            opens = rest.count("[") + rest.count("{")
            if opens != rest.count("]") + rest.count("}"):
                first_row = i
                parts = [rest]
                while True:  # the collection goes on over the next rows
                    if i >= len(self.rows):
                        raise _Decline
                    row = self.clean(self.rows[i])
                    i += 1
                    if not row or len(row) - len(row.lstrip(" ")) <= indent:
                        raise _Decline  # a blank line (a line break in a value) or a dedent
                    parts.append(row.strip(" "))
                    rest = "\n".join(parts)
                    opens = rest.count("[") + rest.count("{")
                    if opens == rest.count("]") + rest.count("}"):
                        break
                self.spans.append((path, first_row, i))
            if rest[-1] not in "]}":
                raise _Decline  # text after the collection
            if "'" in rest or '"' in rest:
                raise _Decline
            if opens > MAX_FLOW_DEPTH and _flow_depth(rest) > MAX_FLOW_DEPTH:
                raise _Decline
            self.flows.append(rest)
            self.slots.append((container, key))
            return None, i
        if first == "'":
            m = _SINGLE.fullmatch(rest)
            if m is None:
                raise _Decline
            return m.group(1).replace("''", "'"), i
        if first == '"':
            m = _DOUBLE.fullmatch(rest)
            if m is None:
                raise _Decline
            return m.group(1), i
        return self.plain(rest), i

    def plain(self, text):
        """The value of a plain scalar in block context."""
        value = self.scalars.get(text, _MISSING)
        if value is not _MISSING:
            return value
        if _WORDS.fullmatch(text) is not None:
            value = KEYWORDS.get(text, text)
        elif _NUMBER.fullmatch(text) is not None:
            value = int(text) if text.isdigit() or text[1:].isdigit() else float(text)
        elif _OTHER.match(text) is not None and not any(c in text for c in ":#[]{}'\"\\"):
            import yaml

            from . import yamlnodes

            tag = yamlnodes._RESOLVER.resolve(yaml.ScalarNode, text, (True, False))
            try:
                value = yamlnodes._fast(yaml.ScalarNode(tag, text), 0, set())
            except (yamlnodes._Unusual, ValueError, OverflowError, KeyError):
                raise _Decline from None  # a date, a merge key, an unreadable number
        else:
            raise _Decline
        self.scalars[text] = value
        return value

    def fill(self):
        """Every flow collection read by one ``json.loads`` and put in its place."""
        if not self.flows:
            return
        # split() gives [text, word, text, word, ..., text]: joined by '"', every word quoted
        text = "[" + ",".join(self.flows) + "]"
        if not self.spans:
            text = '"'.join(_WORD.split(text))
        else:
            text = '"'.join(_WORD_ROWS.split(text)).replace("\n", " ")
        if _KEYWORD.search(text) is not None:
            text = _KEYWORD.sub(lambda m: _JSON_KEYWORDS[m.group()], text)
        try:
            values = json.loads(text, object_pairs_hook=_pairs, parse_constant=_refuse)
        except json.JSONDecodeError:
            raise _Decline from None
        if len(values) != len(self.flows):
            raise _Decline  # a text held two collections ("[a], [b]")
        for (container, key), value in zip(self.slots, values):
            container[key] = value

    def all_lines(self):
        """{path: line}: the block rows' lines, and those of the values of each flow
        collection over several rows, from PyYAML's composer on its rows alone."""
        from . import yamlnodes

        lines = dict(self.lines)
        for path, first, end in self.spans:
            row = self.rows[first - 1]
            start = min(k for k in (row.find("["), row.find("{")) if k >= 0)  # keys hold no brackets
            root, _ = yamlnodes.compose(" " * start + row[start:] + "\n" + "\n".join(self.rows[first:end]))
            if root is None:  # not expected: the whole file's map, then
                root, _ = yamlnodes.compose(self.text)
                return {} if root is None else yamlnodes.line_map(root, tree=True)
            for sub, line in yamlnodes.line_map(root, tree=True).items():
                lines[path + sub if sub[:1] in ("", "[") else f"{path}.{sub}"] = line + first - 1
        return lines
