"""Qt constants for the models' hot paths, looked up once.

PySide6 resolves the short spellings (``Qt.DisplayRole``) through a slow fallback, about
7 µs each, and ``data()`` runs for every role of every painted cell. The models compare
the role (an int) with these ints and return these prepared values instead.
"""

from PySide6.QtCore import Qt

DISPLAY = int(Qt.ItemDataRole.DisplayRole)
DECORATION = int(Qt.ItemDataRole.DecorationRole)
EDIT = int(Qt.ItemDataRole.EditRole)
TOOLTIP = int(Qt.ItemDataRole.ToolTipRole)
FONT = int(Qt.ItemDataRole.FontRole)
ALIGNMENT = int(Qt.ItemDataRole.TextAlignmentRole)
BACKGROUND = int(Qt.ItemDataRole.BackgroundRole)
USER = int(Qt.ItemDataRole.UserRole)

HORIZONTAL = Qt.Orientation.Horizontal
VERTICAL = Qt.Orientation.Vertical
ALIGN_CENTER = int(Qt.AlignmentFlag.AlignCenter)

NO_FLAGS = Qt.ItemFlag.NoItemFlags
SELECTABLE = Qt.ItemFlag.ItemIsSelectable
ENABLED = Qt.ItemFlag.ItemIsEnabled
EDITABLE = Qt.ItemFlag.ItemIsEditable
DRAG = Qt.ItemFlag.ItemIsDragEnabled
DROP = Qt.ItemFlag.ItemIsDropEnabled
READ_ONLY_CELL = SELECTABLE | ENABLED
EDITABLE_CELL = SELECTABLE | ENABLED | EDITABLE
