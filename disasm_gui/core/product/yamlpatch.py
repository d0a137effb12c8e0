"""Saving a product as an edit of the file it came from: a minimal-diff YAML writer.

A fresh dump (``productfile.dump_product_text``) loses the user's comments, key order,
flow style, number spelling and the defaults they wrote out. Instead, ``patch_text`` takes
the file as it is on disk (``base``) and changes only the text of what the edit changed:

1. the base is composed (node tree with character positions) and read into a model;
2. the two models are turned into the same plain form (``product_to_dict``): where the
   old and new forms agree, the file's text stays as written;
3. where they differ, the smallest node is rewritten: a scalar gets the new value's text,
   a key is added (after the last key of its mapping, in that mapping's style) or removed
   with its lines, a list entry is matched to its old one by id (components, tools, ...)
   and patched, or added/removed as a whole;
4. the result is read back and must give exactly the new model's form; if it does not
   (an unusual layout the edits cannot handle), ``patch_text`` returns None and the caller
   writes a fresh dump instead. So a patched save is never wrong, only sometimes not minimal.

Load → save with no edit gives back the same bytes; an edit of one cost changes one line.
"""

from __future__ import annotations

import difflib
import json
import re

import yaml

from . import yamlnodes

MISSING = object()


def _line_start(text: str, i: int) -> int:
    return text.rfind("\n", 0, i) + 1


def _line_end(text: str, i: int) -> int:
    """Index just after the newline that ends the line holding index i (or len(text))."""
    j = text.find("\n", i)
    return len(text) if j < 0 else j + 1


def _content_end(node) -> int:
    """Where a node's own text ends: a block collection's end mark is the next token
    (after any comments that follow), so use its last scalar or flow descendant."""
    while isinstance(node, (yaml.MappingNode, yaml.SequenceNode)) and not node.flow_style and node.value:
        last = node.value[-1]
        node = last[1] if isinstance(node, yaml.MappingNode) else last
    return node.end_mark.index


def _plain_key(node):
    return node.value if isinstance(node, yaml.ScalarNode) else None


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _same_scalar(a, b) -> bool:
    if _is_number(a) and _is_number(b):
        return float(a) == float(b)
    return type(a) is type(b) and a == b


def scalar_text(v) -> str:
    """The YAML text of one scalar value: plain where it reads back the same, else quoted."""
    if v is None:
        return "null"
    if v is True:
        return "true"
    if v is False:
        return "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    text = str(v)
    if text and text.strip() == text and not any(c in text for c in ":#,[]{}&*!|>'\"%@`\n\t\\") \
            and not text.startswith(("-", "?")) and yamlnodes._RESOLVER.resolve(yaml.ScalarNode, text, (True, False)) == yamlnodes.STR \
            and text.isprintable():
        return text
    return json.dumps(text, ensure_ascii=False)


def flow_text(v) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{scalar_text(k)}: {flow_text(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(flow_text(x) for x in v) + "]"
    return scalar_text(v)


def _entry_key(e):
    """What identifies a list entry across an edit: its id, a union's ends and kind."""
    if isinstance(e, dict):
        if "id" in e:
            return "id:" + str(e["id"])
        if "between" in e:
            return "u:" + json.dumps([list(e["between"]), e.get("kind"), e.get("route")], default=str)
    return "v:" + json.dumps(e, sort_keys=True, default=str)


class _Patcher:
    def __init__(self, text, dump_block):
        self.text = text
        self.edits = []  # (start, end, new text)
        self.structural = False  # any edit other than a scalar's new text
        self.dump_block = dump_block  # value -> block YAML text (the fresh dump's style)

    # --- values ------------------------------------------------------------------------
    def value(self, node, old, new):
        """Make the text at ``node`` (which reads as ``old``'s form) read as ``new``."""
        if old == new and old is not MISSING:
            return
        if isinstance(node, yaml.MappingNode) and isinstance(new, dict):
            self.mapping(node, old if isinstance(old, dict) else {}, new)
        elif isinstance(node, yaml.SequenceNode) and isinstance(new, (list, tuple)):
            self.sequence(node, old if isinstance(old, (list, tuple)) else [], list(new))
        elif isinstance(node, yaml.ScalarNode) and not isinstance(new, (dict, list, tuple)):
            current = yamlnodes.plain_data(node)[0]
            if not _same_scalar(current, new):
                text = scalar_text(new)
                if not _same_scalar(yamlnodes.plain_data(yamlnodes.compose(text)[0])[0], new):
                    raise ValueError("a scalar that does not read back")
                self.replace(node, text)
        else:
            self.structural = True
            self.replace(node, flow_text(new))

    def replace(self, node, text):
        self.edits.append((node.start_mark.index, _content_end(node), text))

    # --- mappings ------------------------------------------------------------------------
    def mapping(self, node, old, new):
        entries = {_plain_key(k): (k, v) for k, v in node.value}
        for key in list(dict.fromkeys(list(old) + list(new))):
            o, n = old.get(key, MISSING), new.get(key, MISSING)
            if o == n and o is not MISSING:
                continue
            if key in entries:
                k_node, v_node = entries[key]
                if n is MISSING:
                    self.delete_entry(node, k_node, v_node)
                else:
                    self.value(v_node, o, n)
            elif n is not MISSING:
                self.insert_entry(node, key, n)

    def delete_entry(self, node, k_node, v_node):
        self.structural = True
        text = self.text
        if node.flow_style:
            start, end = k_node.start_mark.index, v_node.end_mark.index
            rest = text[end:node.end_mark.index]
            if rest.lstrip().startswith(","):
                end += len(rest) - len(rest.lstrip()) + 1
                while end < len(text) and text[end] == " ":
                    end += 1
            else:
                before = text[node.start_mark.index:start].rstrip()
                if before.endswith(","):
                    start = node.start_mark.index + len(before) - 1
            self.edits.append((start, end, ""))
            return
        start = _line_start(text, k_node.start_mark.index)
        if text[start:k_node.start_mark.index].strip():
            raise ValueError("a key that shares its line")  # e.g. "- id: x": fresh dump
        self.edits.append((start, _line_end(text, _content_end(v_node)), ""))

    def insert_entry(self, node, key, value):
        self.structural = True
        text = self.text
        if node.flow_style or not node.value:
            if not node.flow_style:
                raise ValueError("an empty block mapping")
            close = text.rindex("}", node.start_mark.index, node.end_mark.index)
            sep = ", " if node.value else ""
            self.edits.append((close, close, f"{sep}{scalar_text(key)}: {flow_text(value)}"))
            return
        first_key = node.value[0][0]
        indent = first_key.start_mark.column
        at = _line_end(text, _content_end(node.value[-1][1]))
        lines = self.dump_block({key: value})
        pad = " " * indent
        block = "".join(pad + line + "\n" for line in lines.rstrip("\n").split("\n"))
        if at == len(text) and not text.endswith("\n"):
            block = "\n" + block
        self.edits.append((at, at, block))

    # --- sequences -----------------------------------------------------------------------
    def sequence(self, node, old, new):
        items = list(node.value)
        if len(items) != len(old):
            raise ValueError("file list and model differ in length")
        if len(old) == len(new):
            keys_same = all(_entry_key(a) == _entry_key(b) for a, b in zip(old, new))
            if keys_same or not all(isinstance(x, dict) for x in old + new):
                for item, o, n in zip(items, old, new):
                    self.value(item, o, n)
                return
        if node.flow_style and not all(isinstance(x, dict) for x in old + new):
            # a flow list of values (points, numbers) that changes length: rewrite it whole,
            # in flow style (entry-wise edits of its last item and its neighbour would overlap)
            self.structural = True
            self.replace(node, flow_text(new))
            return
        matcher = difflib.SequenceMatcher(None, [_entry_key(e) for e in old], [_entry_key(e) for e in new],
                                          autojunk=False)
        for op, i1, i2, j1, j2 in matcher.get_opcodes():
            if op == "equal" or (op == "replace" and i2 - i1 == j2 - j1):
                for k in range(i2 - i1):
                    self.value(items[i1 + k], old[i1 + k], new[j1 + k])
                continue
            for k in range(i1, i2):
                self.delete_item(node, items, k)
            if j2 > j1:
                self.insert_items(node, items, i1 if op == "insert" else i2, new[j1:j2])

    def delete_item(self, node, items, k):
        self.structural = True
        text = self.text
        item = items[k]
        if node.flow_style:
            start, end = item.start_mark.index, item.end_mark.index
            if k + 1 < len(items):
                end = items[k + 1].start_mark.index
            elif k > 0:
                start = items[k - 1].end_mark.index
            self.edits.append((start, end, ""))
            return
        start = _line_start(text, item.start_mark.index)
        if text[start:item.start_mark.index].strip() not in ("-",):
            raise ValueError("a list entry that shares its line")
        self.edits.append((start, _line_end(text, _content_end(item)), ""))

    def insert_items(self, node, items, before, values):
        """Insert ``values`` before file item ``before`` (== len(items): at the end)."""
        self.structural = True
        text = self.text
        if node.flow_style:
            body = ", ".join(flow_text(v) for v in values)
            if not items:
                close = text.rindex("]", node.start_mark.index, node.end_mark.index)
                self.edits.append((close, close, body))
            elif before < len(items):
                at = items[before].start_mark.index
                self.edits.append((at, at, body + ", "))
            else:
                at = items[-1].end_mark.index
                self.edits.append((at, at, ", " + body))
            return
        if not items:
            raise ValueError("an empty block list")
        first = items[0]
        dash = text.rfind("-", _line_start(text, first.start_mark.index), first.start_mark.index)
        if dash < 0:
            raise ValueError("a block list without a dash")
        pad = " " * (dash - _line_start(text, dash))
        if all(getattr(item, "flow_style", False) for item in items):  # a list of one-line entries
            block = "".join(f"{pad}- {flow_text(v)}\n" for v in values)
        else:
            block = "".join(pad + line + "\n" for line in self.dump_block(list(values)).rstrip("\n").split("\n"))
        if before < len(items):
            at = _line_start(text, items[before].start_mark.index)
        else:
            at = _line_end(text, _content_end(items[-1]))
            if at == len(text) and not text.endswith("\n"):
                block = "\n" + block
        self.edits.append((at, at, block))

    # --- result --------------------------------------------------------------------------
    def result(self) -> str:
        edits = sorted(self.edits, key=lambda e: (e[0], e[1]))
        for (a0, a1, _), (b0, b1, _) in zip(edits, edits[1:]):
            if b0 < a1:
                raise ValueError("overlapping edits")
        out = self.text
        for start, end, new in reversed(edits):
            out = out[:start] + new + out[end:]
        return out


_PATH_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _entry_at(root, path):
    """(mapping node, key node, value node) of the key at a document path such as
    ``components[1].colour``; ValueError when the path does not lead there."""
    parts = [(m.group(1), m.group(2)) for m in _PATH_PART.finditer(path)]
    node, parent, key_node = root, None, None
    for name, index in parts:
        if index is not None:
            if not isinstance(node, yaml.SequenceNode) or int(index) >= len(node.value):
                raise ValueError(f"no list entry at {path}")
            node, parent, key_node = node.value[int(index)], None, None
            continue
        if not isinstance(node, yaml.MappingNode):
            raise ValueError(f"no mapping at {path}")
        found = [(k, v) for k, v in node.value if _plain_key(k) == name]
        if len(found) != 1:
            raise ValueError(f"no single key at {path}")
        parent, (key_node, node) = node, found[0]
    if parent is None:
        raise ValueError(f"{path} is not a key")
    return parent, key_node, node


def patch_text(base: str, root, old_form: dict, new_form: dict, dump_block, remove=()):
    """(text, structural): the base text (composed as ``root``) edited so that it reads as
    ``new_form`` (it reads as ``old_form`` now) with the keys at the paths ``remove``
    deleted, and whether any edit was more than a scalar's new text (each of those is
    checked to read back as its value; the caller reads a structural result back whole).
    None when the edit cannot be made in place."""
    if not isinstance(root, yaml.MappingNode):
        return None
    patcher = _Patcher(base, dump_block)
    try:
        for path in remove:
            parent, key_node, value_node = _entry_at(root, path)
            patcher.delete_entry(parent, key_node, value_node)
        patcher.value(root, old_form, new_form)
        return patcher.result(), patcher.structural
    except (ValueError, IndexError, AttributeError, TypeError):
        return None
