"""A located problem in a product, and the error that carries a list of them."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Optional

_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(m) -> str:
    ch = m.group()
    return _NAMED.get(ch) or (f"\\x{ord(ch):02x}" if ord(ch) < 0x100 else f"\\u{ord(ch):04x}")


def printable(text) -> str:
    """``text`` with control characters escaped (a newline as \\n, ESC as \\x1b), so that an
    id, a name or a label from a file is always one line of plain text when printed."""
    text = str(text)
    return _CONTROL.sub(_escape, text) if _CONTROL.search(text) else text


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a product: where (file, path in the document, line) and what."""

    message: str
    path: str = ""  # e.g. "unions[3].between[1]"; "" for the whole document
    file: Optional[str] = None
    line: Optional[int] = None  # 1-based, where YAML knows it

    def __str__(self) -> str:
        """One line, ``file:line: path: message``, control characters escaped."""
        where = self.file or "<product>"
        if self.line is not None:
            where += f":{self.line}"
        if self.path:
            where += f": {self.path}"
        return printable(f"{where}: {self.message}")

    def located(self, file=None, lines=None) -> "Problem":
        """This problem with the file and the line of its path (or of the nearest parent)."""
        line = self.line
        if line is None and lines:
            line = line_of(self.path, lines)
        return Problem(self.message, self.path, file if file is not None else self.file, line)


class ProductError(Exception):
    """Raised when a product cannot be loaded or saved; ``problems`` lists why."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


def one_line(text) -> str:
    """A message on one line: whitespace runs (PyYAML's snippets, newlines) become one space."""
    return " ".join(str(text).split())


def line_of(path: str, lines: dict) -> Optional[int]:
    """The line of ``path`` in a {path: line} map, or of its nearest recorded parent."""
    p = path
    while True:
        if p in lines:
            return lines[p]
        if not p:
            return None
        cut = max(p.rfind("."), p.rfind("["))
        p = p[:cut] if cut > 0 else ""
