"""Where the bundled resources and products are (source tree, editable install or bundle)."""

from __future__ import annotations

import sys
from pathlib import Path


def project_root() -> Path:
    frozen = getattr(sys, "_MEIPASS", None)
    if frozen:
        return Path(frozen)
    return Path(__file__).resolve().parents[3]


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


def bundled_robots() -> list:
    """Names of the URDFs shipped in resources/robots/."""
    return sorted(p.stem for p in robots_dir().glob("*.urdf"))


def find_urdf(name: str, base_dir=None):
    """The URDF file for ``robot.urdf`` (a bundled name, or a path relative to the product
    file's folder ``base_dir``), or None when there is no such file."""
    if not name:
        return None
    bundled = robots_dir() / f"{name}.urdf"
    if "/" not in name and "\\" not in name and not name.endswith(".urdf") and bundled.is_file():
        return bundled
    path = Path(name)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return path if path.is_file() else None
