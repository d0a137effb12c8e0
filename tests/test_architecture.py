"""The core's import directions (as napari's import-linter contracts): each subject package
imports only what its docstring allows. Every import is read from the source (including
imports inside functions), so a lazy import cannot slip past."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "disasm_gui" / "core"

# subject -> the core subjects and top-level modules it may import
ALLOWED = {
    "product": {"product"},
    "planning": {"planning", "product", "progress", "numbacache", "interrupts"},
    "servo": {"servo", "product", "progress", "geometry", "numbacache", "interrupts"},
    "geometry": {"geometry", "product", "progress"},
}
FORBIDDEN_EVERYWHERE = ("PySide6", "shiboken6", "pyqtgraph", "disasm_gui.app")


def core_imports(path: Path, root: Path = CORE) -> list:
    """(line, target) for every import of the module at ``path``, targets written as
    'disasm_gui.core.<...>' (relative imports resolved) or the absolute module name."""
    package = ["disasm_gui", "core", *path.relative_to(root).parts[:-1]]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
    return out


def violations(root: Path = CORE) -> list:
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).parts
        subject = rel[0] if len(rel) > 1 else None
        for line, target in core_imports(path, root):
            where = f"{path.relative_to(root)}:{line}"
            if target.startswith(FORBIDDEN_EVERYWHERE):
                found.append(f"{where}: the core imports {target}")
                continue
            if subject is None or not target.startswith("disasm_gui."):
                continue
            parts = target.split(".")
            if parts[1] != "core":
                found.append(f"{where}: {subject} imports {target} from outside the core")
                continue
            other = parts[2] if len(parts) > 2 else ""
            if other not in ALLOWED[subject]:
                found.append(f"{where}: {subject} may not import {target}")
    return found


def test_core_packages_are_the_subjects():
    subjects = {p.name for p in CORE.iterdir() if (p / "__init__.py").is_file()}
    assert subjects == set(ALLOWED)
    for name in subjects:
        doc = ast.get_docstring(ast.parse((CORE / name / "__init__.py").read_text()))
        assert doc and "import" in doc.lower(), f"core/{name}/__init__.py must say what it may import"


def test_imports_run_one_way():
    assert violations() == []


@pytest.mark.parametrize(
    "subject, source, expected",
    [
        ("product", "from ..servo.robot import load_robot\n", "product may not import disasm_gui.core.servo.robot"),
        ("product", "def f():\n    from ..planning import rules\n", "product may not import disasm_gui.core.planning.rules"),
        ("planning", "from ..servo.costs import servo_cost_table\n", "planning may not import disasm_gui.core.servo.costs"),
        ("servo", "import disasm_gui.core.planning.plan\n", "servo may not import disasm_gui.core.planning.plan"),
        ("servo", "from .. import document\n", "servo may not import disasm_gui.core.document"),
        ("planning", "from ... import cli\n", "planning imports disasm_gui.cli from outside the core"),
        ("servo", "from PySide6 import QtCore\n", "the core imports PySide6"),
        ("planning", "from ...app import mainwindow\n", "the core imports disasm_gui.app.mainwindow"),
    ],
)
def test_a_wrong_import_is_caught(tmp_path, subject, source, expected):
    """The checker on a fake core with one wrong import finds exactly it."""
    for name in ALLOWED:
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text('"""x"""\n')
    (tmp_path / subject / "fake.py").write_text(source)
    found = violations(tmp_path)
    assert len(found) == 1 and expected in found[0], found
    (tmp_path / subject / "fake.py").write_text("from ..product import model\nfrom . import other\n")
    assert violations(tmp_path) == []
