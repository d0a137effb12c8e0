"""Where the bundled resources and products are (source tree, editable install or bundle)."""

from __future__ import annotations

import sys
from pathlib import Path


def project_root() -> Path:
    frozen = getattr(sys, "_MEIPASS", None)
    if frozen:
        return Path(frozen)
    return Path(__file__).resolve().parents[2]


def resources_dir() -> Path:
    return project_root() / "resources"


def products_dir() -> Path:
    return project_root() / "products"


def robots_dir() -> Path:
    return resources_dir() / "robots"


def schemas_dir() -> Path:
    return resources_dir() / "schemas"


def default_product() -> Path:
    return products_dir() / "desktop_pc.yaml"
