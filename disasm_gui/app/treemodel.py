"""The product tree as a QAbstractItemModel over the core product.

Top level: the product (its subassemblies, nested, then components and fasteners, each group
in file order) and a "Tools" section. The model keeps only a tree of ids; names and the
rest are read from the product each time. After every edit it brings its tree in line with
the product with precise insert / move / remove signals (no reset), so views keep their
selection and expanded branches.

Editing column 0 renames the id, column 1 sets the name. Dragging items onto a subassembly
(or the product) moves them there; a move the core refuses is reported through the
editor's ``refused`` signal and nothing changes.
"""

from __future__ import annotations

from PySide6.QtCore import QAbstractItemModel, QByteArray, QMimeData, QModelIndex, Qt
from PySide6.QtGui import QFont

from ..core.product.commands import Macro, MoveItem, RenameId, SetName
from ..core.product.hierarchy import build_hierarchy
from .icons import icon
from .roles import (
    DECORATION, DISPLAY, DRAG, DROP, EDIT, EDITABLE, EDITABLE_CELL, FONT, HORIZONTAL, READ_ONLY_CELL, TOOLTIP,
    USER,
)

PRODUCT = ("product",)  # keys of the two section nodes (tuples, so never equal to an id)
TOOLS = ("tools",)
MIME = "application/x-disasm-item-ids"
ItemIdRole = ITEM_ID = USER + 1  # the item id (None for the product node and the Tools section)
KindRole = KIND = USER + 2  # "product", "tools", "component", "fastener", "subassembly", "tool"
COLUMNS = ("Item", "Name")
_ROLES = frozenset((DISPLAY, EDIT, DECORATION, FONT, TOOLTIP, ITEM_ID, KIND))
_PRODUCT_FLAGS = {True: READ_ONLY_CELL | DROP | EDITABLE, False: READ_ONLY_CELL | DROP}
_ITEM_FLAGS = EDITABLE_CELL | DRAG | DROP


class _Node:
    __slots__ = ("key", "kind", "parent", "children")

    def __init__(self, key, kind, parent):
        self.key, self.kind, self.parent = key, kind, parent
        self.children = []


class _Reset(Exception):
    pass


class ProductTreeModel(QAbstractItemModel):
    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.editor = editor
        self._icons = {k: icon(k) for k in ("product", "tools", "component", "fastener", "subassembly", "tool")}
        self._bold = QFont()
        self._bold.setBold(True)
        self._root = _Node(None, "root", None)
        self._nodes = {}
        self._items = {}
        self._build()
        editor.changed.connect(self._on_change)
        editor.documentReplaced.connect(self._on_replaced)

    # --- structure from the product ------------------------------------------------------------
    def _target(self) -> dict:
        """parent key -> child keys, as the product is now. A product with problems shows
        too: a subassembly in a cycle sits at the top, an id used twice once."""
        p = self.editor.product
        h = build_hierarchy(p)
        parent = dict(h.parent)
        for s in p.subassemblies:  # a chain of parents that comes back on itself: show at the top
            seen, cur = {s.id}, parent.get(s.id)
            while cur is not None and cur not in seen:
                seen.add(cur)
                cur = parent.get(cur)
            if cur is not None:
                parent[s.id] = None
        target = {PRODUCT: [], TOOLS: list(dict.fromkeys(t.id for t in p.tools))}
        for s in p.subassemblies:
            target[s.id] = []
        placed = set()
        for group in (p.subassemblies, p.components, p.fasteners):
            for it in group:
                if it.id in placed:
                    continue
                placed.add(it.id)
                par = parent.get(it.id)
                target.setdefault(PRODUCT if par is None else par, []).append(it.id)
        return target

    def _refresh_items(self):
        p = self.editor.product
        self._items = {}
        for kind, group in (("component", p.components), ("fastener", p.fasteners),
                            ("subassembly", p.subassemblies), ("tool", p.tools)):
            for it in group:
                self._items.setdefault(it.id, (kind, it))

    def _kind(self, key):
        if key == PRODUCT:
            return "product"
        if key == TOOLS:
            return "tools"
        return self._items[key][0]

    def _build(self):
        self._refresh_items()
        self._root = _Node(None, "root", None)
        self._nodes = {}
        target = self._target()

        def add(key, parent):
            node = _Node(key, self._kind(key), parent)
            parent.children.append(node)
            self._nodes[key] = node
            for child in target.get(key, ()):
                add(child, node)

        add(PRODUCT, self._root)
        add(TOOLS, self._root)

    def _on_replaced(self, _doc):
        self.beginResetModel()
        self._build()
        self.endResetModel()

    def _on_change(self, change):
        if change.kind != "edit":
            return
        if change.structural:  # else the same item objects under the same ids
            self._refresh_items()
        if change.structural:
            try:
                self._sync(change.renamed)
            except _Reset:
                self.beginResetModel()
                self._build()
                self.endResetModel()
        # the Tools row shows a count: it changes only when items come, go or move
        keys = [PRODUCT, TOOLS] if change.structural else [PRODUCT]
        keys += [i for i in change.ids if i in self._nodes]
        keys += [n for n in change.renamed.values() if n in self._nodes]
        for key in dict.fromkeys(keys):
            node = self._nodes[key]
            self.dataChanged.emit(self._index_of(node, 0), self._index_of(node, len(COLUMNS) - 1))

    def _sync(self, renamed: dict):
        """Insert, move and remove nodes until the tree matches the product."""
        for old, new in renamed.items():
            node = self._nodes.pop(old, None)
            if node is not None:
                node.key = new
                self._nodes[new] = node
        target = self._target()
        want_parent = {c: k for k, kids in target.items() for c in kids}
        for key, node in self._nodes.items():
            if key in want_parent and node.kind != self._kind(key):
                raise _Reset()
        # 1. new nodes, parents first, at the end of their parent
        queue = [PRODUCT, TOOLS]
        while queue:
            key = queue.pop(0)
            pnode = self._nodes[key]
            for child in target.get(key, ()):
                if child not in self._nodes:
                    row = len(pnode.children)
                    self.beginInsertRows(self._index_of(pnode), row, row)
                    node = _Node(child, self._kind(child), pnode)
                    pnode.children.append(node)
                    self._nodes[child] = node
                    self.endInsertRows()
                queue.append(child)
        # 2. nodes that changed parent
        for key, node in list(self._nodes.items()):
            if key not in want_parent:
                continue
            dest = self._nodes[want_parent[key]]
            if node.parent is not dest:
                src = node.parent
                row = src.children.index(node)
                if not self.beginMoveRows(self._index_of(src), row, row, self._index_of(dest), len(dest.children)):
                    raise _Reset()
                src.children.pop(row)
                dest.children.append(node)
                node.parent = dest
                self.endMoveRows()
        # 3. nodes that are gone (with whatever is still below them)
        gone = {k for k in self._nodes if k not in want_parent and k not in (PRODUCT, TOOLS)}
        for key in sorted(gone, key=str):
            node = self._nodes.get(key)
            if node is None or node.parent.key in gone:
                continue
            row = node.parent.children.index(node)
            self.beginRemoveRows(self._index_of(node.parent), row, row)
            node.parent.children.pop(row)
            stack = [node]
            while stack:
                n = stack.pop()
                self._nodes.pop(n.key, None)
                stack.extend(n.children)
            self.endRemoveRows()
        # 4. order inside each parent
        for key, kids in target.items():
            pnode = self._nodes[key]
            for i, child in enumerate(kids):
                node = self._nodes[child]
                cur = pnode.children.index(node)
                if cur != i:
                    pidx = self._index_of(pnode)
                    if not self.beginMoveRows(pidx, cur, cur, pidx, i):
                        raise _Reset()
                    pnode.children.insert(i, pnode.children.pop(cur))
                    self.endMoveRows()
        for key, kids in target.items():
            if [c.key for c in self._nodes[key].children] != kids:
                raise _Reset()

    # --- look-ups for the views ---------------------------------------------------------------
    def _index_of(self, node, column=0) -> QModelIndex:
        if node is None or node is self._root:
            return QModelIndex()
        return self.createIndex(node.parent.children.index(node), column, node)

    def index_for_id(self, item_id, column=0) -> QModelIndex:
        """The index of an item id (None: the product node)."""
        node = self._nodes.get(PRODUCT if item_id is None else item_id)
        return self._index_of(node, column) if node is not None else QModelIndex()

    def tools_index(self) -> QModelIndex:
        return self._index_of(self._nodes[TOOLS])

    @staticmethod
    def id_at(index: QModelIndex):
        return index.data(ItemIdRole) if index.isValid() else None

    @staticmethod
    def kind_at(index: QModelIndex):
        return index.data(KindRole) if index.isValid() else None

    # --- QAbstractItemModel ---------------------------------------------------------------------
    def index(self, row, column, parent=QModelIndex()):
        if not self.hasIndex(row, column, parent):
            return QModelIndex()
        pnode = parent.internalPointer() if parent.isValid() else self._root
        return self.createIndex(row, column, pnode.children[row])

    def parent(self, index=QModelIndex()):
        if not index.isValid():
            return QModelIndex()
        node = index.internalPointer()
        return self._index_of(node.parent)

    def rowCount(self, parent=QModelIndex()):
        if parent.column() > 0:
            return 0
        node = parent.internalPointer() if parent.isValid() else self._root
        return len(node.children)

    def columnCount(self, parent=QModelIndex()):
        return len(COLUMNS)

    def headerData(self, section, orientation, role=DISPLAY):
        if orientation == HORIZONTAL and role == DISPLAY and 0 <= section < len(COLUMNS):
            return COLUMNS[section]
        return None

    def data(self, index, role=DISPLAY):
        if role not in _ROLES or not index.isValid():
            return None
        node = index.internalPointer()
        col = index.column()
        if role == ITEM_ID:
            return node.key if isinstance(node.key, str) else None
        if role == KIND:
            return node.kind
        product = self.editor.product
        kind = node.kind
        if kind == "product":
            if role == DISPLAY or role == EDIT:
                return product.name if col == 0 else ""
            if role == DECORATION:
                return self._icons["product"] if col == 0 else None
            if role == FONT:
                return self._bold
            if role == TOOLTIP:
                return (f"{product.name}: {len(product.components)} components, {len(product.fasteners)} fasteners, "
                        f"{len(product.subassemblies)} subassemblies")
            return None
        if kind == "tools":
            if role == DISPLAY:
                return "Tools" if col == 0 else f"{len(product.tools)} tools"
            if role == DECORATION:
                return self._icons["tools"] if col == 0 else None
            if role == FONT:
                return self._bold
            return None
        entry = self._items.get(node.key)
        if entry is None:  # between an edit and the signal that removes the node
            return None
        kind, item = entry
        if role == DISPLAY or role == EDIT:
            return item.id if col == 0 else item.name
        if role == DECORATION:
            return self._icons[kind] if col == 0 else None
        if role == TOOLTIP:
            return f"{kind} {item.id}: {item.name}"
        return None

    def flags(self, index):
        if not index.isValid():
            return DROP
        kind = index.internalPointer().kind
        if kind == "product":
            return _PRODUCT_FLAGS[index.column() == 0]
        if kind == "tools":
            return READ_ONLY_CELL
        if kind == "tool":
            return EDITABLE_CELL
        return _ITEM_FLAGS

    def setData(self, index, value, role=EDIT):
        if role != EDIT or not index.isValid():
            return False
        node = index.internalPointer()
        text = "" if value is None else str(value)
        if node.kind == "product":
            return index.column() == 0 and self.editor.push(SetName(None, text))
        if node.kind == "tools":
            return False
        if index.column() == 0:
            return self.editor.push(RenameId(node.key, text.strip()))
        return self.editor.push(SetName(node.key, text))

    # --- drag and drop ------------------------------------------------------------------------
    def supportedDropActions(self):
        return Qt.MoveAction

    def supportedDragActions(self):
        return Qt.MoveAction

    def mimeTypes(self):
        return [MIME]

    def mimeData(self, indexes):
        ids = []
        for ix in indexes:
            key = self.id_at(ix)
            if key is not None and self.kind_at(ix) != "tool" and key not in ids:
                ids.append(key)
        data = QMimeData()
        data.setData(MIME, QByteArray("\n".join(ids).encode("utf-8")))
        return data

    def _drop_target(self, row, parent: QModelIndex):
        """(True, subassembly id or None for the root) where a drop lands; (False, None) if nowhere."""
        if not parent.isValid():
            return False, None
        node = parent.internalPointer()
        if node.kind == "product":
            return True, None
        if node.kind == "subassembly":
            return True, node.key
        if node.kind in ("component", "fastener") and row == -1:  # onto a leaf: into its parent
            up = node.parent
            return True, (None if up.kind == "product" else up.key)
        return False, None

    @staticmethod
    def _ids(data) -> list:
        if data is None or not data.hasFormat(MIME):
            return []
        text = bytes(data.data(MIME)).decode("utf-8")
        return [i for i in text.split("\n") if i]

    def canDropMimeData(self, data, action, row, column, parent):
        ok, _ = self._drop_target(row, parent)
        return ok and action == Qt.MoveAction and bool(self._ids(data))

    def dropMimeData(self, data, action, row, column, parent):
        if action == Qt.IgnoreAction:
            return True
        ok, target = self._drop_target(row, parent)
        ids = self._ids(data)
        if not ok or not ids or action != Qt.MoveAction:
            return False
        product = self.editor.product
        h = build_hierarchy(product)
        moves = [MoveItem(i, target) for i in ids if i in h.parent and h.parent[i] != target]
        if not moves:
            return False
        where = target or "the product"
        command = moves[0] if len(moves) == 1 else Macro(f"Move {len(moves)} items to {where}", moves)
        return self.editor.push(command)
