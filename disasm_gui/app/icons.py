"""Icons per item kind, from the SVG files in resources/icons/."""

from __future__ import annotations

from PySide6.QtGui import QIcon

from ..core.product.paths import resources_dir

KINDS = ("product", "tools", "component", "fastener", "subassembly", "tool", "app")


def icon(kind: str) -> QIcon:
    """The icon of a kind ('component', 'fastener', 'subassembly', 'tool', 'tools',
    'product', 'app'); an empty icon for anything else. Views keep the ones they use."""
    path = resources_dir() / "icons" / f"{kind}.svg"
    return QIcon(str(path)) if path.is_file() else QIcon()
