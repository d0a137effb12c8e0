"""The core never imports Qt: import every core module with PySide6 blocked."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import sys, importlib, pkgutil
class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('PySide6', 'shiboken6', 'pyqtgraph', 'PyQt5', 'PyQt6'):
            raise ImportError('Qt is blocked in the core: ' + name)
        return None
sys.meta_path.insert(0, Blocker())
sys.modules['PySide6'] = None
import disasm_gui.core as core
names = [m.name for m in pkgutil.walk_packages(core.__path__, 'disasm_gui.core.')]
for n in names:
    importlib.import_module(n)
import disasm_gui.cli
loaded = [m for m in sys.modules if m.split('.')[0] in ('PySide6', 'shiboken6', 'pyqtgraph')]
assert not [m for m in loaded if sys.modules[m] is not None], loaded
print(len(names))
"""


def test_core_imports_without_qt():
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    core = ROOT / "disasm_gui" / "core"
    n_core = len([p for p in core.rglob("*.py") if p.name != "__init__.py"]) + len(list(core.glob("*/__init__.py")))
    assert int(out.stdout.strip()) == n_core >= 20


def test_blocker_really_blocks_qt():
    """The probe's blocker must make a Qt import fail, or the test above proves nothing."""
    probe = PROBE.split("import disasm_gui.core")[0] + "import PySide6.QtCore\n"
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode != 0
    assert "ImportError" in out.stderr or "ModuleNotFoundError" in out.stderr
