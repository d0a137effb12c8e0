"""Shared test set-up: Qt offscreen, and the repository on sys.path."""

import os
import sys
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
ROOT = Path(__file__).resolve().parents[1]
for _path in (ROOT, ROOT / "tests"):  # the package, and test helpers such as brute_force
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))
