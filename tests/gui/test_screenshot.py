"""`disasm-gui FILE --screenshot OUT.png` writes a laid-out, non-blank picture of the window."""

import subprocess
import sys

import numpy as np
from PySide6.QtGui import QImage

from disasm_gui.app.main import main
from disasm_gui.core.product.paths import project_root


def image_array(path):
    """The PNG as an (h, w, 3) RGB array."""
    img = QImage(str(path)).convertToFormat(QImage.Format_RGB888)
    assert not img.isNull()
    rows = np.frombuffer(img.constBits(), dtype=np.uint8, count=img.sizeInBytes()).reshape(img.height(), -1)
    return rows[:, : img.width() * 3].reshape(img.height(), img.width(), 3).copy()


def test_screenshot_is_not_blank(tmp_path, capsys):
    out = tmp_path / "shot.png"
    assert main([str(project_root() / "products" / "desktop_pc.yaml"), "--screenshot", str(out)]) == 0
    a = image_array(out)
    assert a.shape == (900, 1440, 3)
    colours = np.unique(a.reshape(-1, 3), axis=0)
    assert len(colours) > 50  # text, icons, cells: far from a blank or single-colour image
    # the matrix area (centre) holds the highlighted 1-cells of U_closure, a blue of its own
    centre = a[200:700, 350:1050].reshape(-1, 3).astype(int)
    blue = (abs(centre - np.array([0xbc, 0xd3, 0xf2])).sum(axis=1) < 12).sum()
    assert blue > 500
    # the left third (the tree) and the right third (the inspector) both carry dark text
    for part in (a[100:800, 0:300], a[100:800, 1100:1440]):
        assert (part.sum(axis=2) < 200).sum() > 1000


def test_screenshot_of_a_bad_file_reports_its_problems(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: disasm-product/1\ntools: []\ncomponents:\n  - {id: a, colour: red}\n")
    out = tmp_path / "shot.png"
    run = subprocess.run([sys.executable, "-m", "disasm_gui.app.main", str(bad), "--screenshot", str(out)],
                         capture_output=True, text=True, cwd=project_root(), timeout=120)
    assert run.returncode == 2
    assert "bad.yaml:4" in run.stderr and "colour" in run.stderr
    assert "Traceback" not in run.stderr
    assert not out.exists()
