"""Where the bundled resources and products are (source tree, editable install or bundle)."""

from __future__ import annotations

import os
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
    if is_bundled_robot(name):
        return robots_dir() / f"{name}.urdf"
    path = Path(name)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return path if path.is_file() else None


def is_bundled_robot(name: str) -> bool:
    """Whether ``robot.urdf`` names a bundled robot (a bare name with a file in
    resources/robots/) rather than a file."""
    return ("/" not in name and "\\" not in name and not name.endswith(".urdf")
            and (robots_dir() / f"{name}.urdf").is_file())


def file_references(product) -> list:
    """(where, object, attribute) for each file the product names relative to its own
    file: the robot's URDF when it is a path (not a bundled name), the camera's
    calibration file and every mesh shape."""
    out = []
    robot = product.robot
    if getattr(robot, "type", "arm") == "arm" and robot.urdf and not is_bundled_robot(robot.urdf):
        out.append(("robot.urdf", robot, "urdf"))
    if product.camera.calibration:
        out.append(("camera.calibration", product.camera, "calibration"))
    for group, items in (("components", product.components), ("fasteners", product.fasteners)):
        for i, item in enumerate(items):
            shape = getattr(item, "shape", None)
            if shape is not None and shape.kind == "mesh" and shape.mesh:
                out.append((f"{group}[{i}].shape.mesh", shape, "mesh"))
    return out


def relocate(product, old_dir, new_dir) -> list:
    """Rewrite the product's relative file names (``file_references``) for a product file
    moving from folder ``old_dir`` to ``new_dir`` (a Save As elsewhere), so that they name
    the same files: a name is rewritten only when it finds a file from ``old_dir`` and does
    not from ``new_dir`` (copied along with the product, it stays as it is). The new name
    is relative to ``new_dir`` ("/" separators), or absolute where no relative one exists
    (another drive). Returns [(where, old name, new name)] (``unrelocate`` puts them back)."""
    old_dir, new_dir = Path(old_dir).resolve(), Path(new_dir).resolve()
    if old_dir == new_dir:
        return []
    changed = []
    for where, obj, attr in file_references(product):
        name = getattr(obj, attr)
        if Path(name).is_absolute():
            continue
        was, now = old_dir / name, new_dir / name
        if not was.is_file() or now.is_file():
            continue
        target = was.resolve()
        try:
            new_name = Path(os.path.relpath(target, new_dir)).as_posix()
        except ValueError:  # another drive
            new_name = str(target)
        setattr(obj, attr, new_name)
        changed.append((where, name, new_name))
    return changed


def unrelocate(product, changed: list) -> None:
    """Put back the names ``relocate`` rewrote (``changed``, as it returned them)."""
    refs = {where: (obj, attr) for where, obj, attr in file_references(product)}
    for where, old, _new in changed:
        setattr(*refs[where], old)
