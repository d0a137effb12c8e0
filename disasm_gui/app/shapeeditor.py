"""The inspector's shape section (SPEC §6): an item's solid (box, cylinder, sphere or mesh
file) and a component's extraction directions, each edit one undoable core command."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QCheckBox, QComboBox, QDoubleSpinBox, QFileDialog, QFormLayout, QGroupBox, QHBoxLayout, QLabel, QLineEdit,
    QPlainTextEdit, QPushButton, QStackedWidget, QVBoxLayout, QWidget,
)

from ..core.product.commands import CommandRefused, SetExtract, SetShape
from ..core.product.model import DEFAULT_EXTRACT, Shape

KINDS = ("none", "box", "cylinder", "sphere", "mesh")
MESH_FILTER = "Meshes (*.stl *.obj *.ply *.off *.gltf *.glb *.3mf);;All files (*)"


def _length(value=0.05):
    s = QDoubleSpinBox()
    s.setRange(0.0, 100.0)
    s.setDecimals(6)
    s.setSingleStep(0.001)
    s.setSuffix(" m")
    s.setKeyboardTracking(False)
    s.setValue(value)
    return s


def parse_directions(text: str) -> dict:
    """'label: x, y, z' (or 'label x y z') one a line -> {label: (x, y, z)}."""
    out = {}
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        label, sep, rest = line.partition(":")
        if not sep:
            label, _, rest = line.partition(" ")
        nums = rest.replace(",", " ").replace("[", " ").replace("]", " ").split()
        try:
            vec = tuple(float(v) for v in nums)
        except ValueError:
            raise CommandRefused(f"line {n}: a direction is 'label: x, y, z', not {line!r}") from None
        if len(vec) != 3 or not label.strip():
            raise CommandRefused(f"line {n}: a direction is 'label: x, y, z', not {line!r}")
        if label.strip() in out:
            raise CommandRefused(f"line {n}: the label '{label.strip()}' is given twice")
        out[label.strip()] = vec
    return out


def format_directions(extract: dict) -> str:
    return "\n".join(f"{k}: " + ", ".join(f"{v:g}" for v in d) for k, d in extract.items())


class ShapeBox(QGroupBox):
    """Shape and extraction directions of the inspected component or fastener."""

    def __init__(self, editor, parent=None):
        super().__init__("Shape (item frame, SPEC §6)", parent)
        self.editor = editor
        self.item_id = None
        lay = QVBoxLayout(self)
        self.kind = QComboBox()
        for k in KINDS:
            self.kind.addItem("no shape" if k == "none" else k, k)
        self.kind.setToolTip("the item's solid, centred on its frame (a cylinder along item z); needs a pose")
        lay.addWidget(self.kind)
        self.pages = QStackedWidget()
        self.pages.addWidget(QWidget())  # none
        self.box_size = [_length() for _ in range(3)]
        self.pages.addWidget(self._form([("sx", self.box_size[0]), ("sy", self.box_size[1]), ("sz", self.box_size[2])]))
        self.cyl_radius, self.cyl_length = _length(0.01), _length(0.05)
        self.pages.addWidget(self._form([("radius", self.cyl_radius), ("length", self.cyl_length)]))
        self.sphere_radius = _length(0.01)
        self.pages.addWidget(self._form([("radius", self.sphere_radius)]))
        mesh_page = QWidget()
        mform = QFormLayout(mesh_page)
        row = QHBoxLayout()
        self.mesh_path = QLineEdit()
        self.mesh_path.setPlaceholderText("meshes/part.stl (relative to the product file)")
        self.mesh_browse = QPushButton("…")
        self.mesh_browse.setToolTip("choose a mesh file")
        row.addWidget(self.mesh_path, 1)
        row.addWidget(self.mesh_browse)
        mform.addRow("file", row)
        self.mesh_scale = QDoubleSpinBox()
        self.mesh_scale.setRange(1e-9, 1e6)
        self.mesh_scale.setDecimals(6)
        self.mesh_scale.setValue(1.0)
        self.mesh_scale.setKeyboardTracking(False)
        mform.addRow("scale", self.mesh_scale)
        self.pages.addWidget(mesh_page)
        lay.addWidget(self.pages)
        self.shape_apply = QPushButton("Apply shape")
        lay.addWidget(self.shape_apply, 0, Qt.AlignRight)

        self.extract_label = QLabel("Extraction directions (item frame)")
        self.default_extract = QCheckBox("the default: z: 0, 0, 1 (item +z)")
        self.extract_edit = QPlainTextEdit()
        self.extract_edit.setPlaceholderText("label: x, y, z  (one a line)")
        self.extract_edit.setMaximumHeight(70)
        self.extract_apply = QPushButton("Apply directions")
        for w in (self.extract_label, self.default_extract, self.extract_edit):
            lay.addWidget(w)
        lay.addWidget(self.extract_apply, 0, Qt.AlignRight)

        self.kind.currentIndexChanged.connect(lambda i: self.pages.setCurrentIndex(i))
        self.kind.activated.connect(self._kind_chosen)
        self.shape_apply.clicked.connect(self.commit_shape)
        self.mesh_browse.clicked.connect(self._browse)
        self.default_extract.toggled.connect(self._commit_default_extract)
        self.extract_apply.clicked.connect(self.commit_extract)

    @staticmethod
    def _form(rows):
        w = QWidget()
        f = QFormLayout(w)
        for label, field in rows:
            f.addRow(label, field)
        return w

    def _widgets(self):
        return [self.kind, *self.box_size, self.cyl_radius, self.cyl_length, self.sphere_radius, self.mesh_path,
                self.mesh_scale, self.default_extract, self.extract_edit]

    def fill(self, item, kind) -> None:
        """Show ``item`` (a component or fastener; None hides the fields)."""
        self.item_id = item.id if item is not None else None
        for w in self._widgets():
            w.blockSignals(True)
        try:
            shape = item.shape if item is not None else None
            k = shape.kind if shape is not None else "none"
            self.kind.setCurrentIndex(KINDS.index(k))
            self.pages.setCurrentIndex(KINDS.index(k))
            if shape is not None and k == "box":
                for box, v in zip(self.box_size, shape.size):
                    box.setValue(float(v))
            elif shape is not None and k == "cylinder":
                self.cyl_radius.setValue(shape.radius)
                self.cyl_length.setValue(shape.length)
            elif shape is not None and k == "sphere":
                self.sphere_radius.setValue(shape.radius)
            elif shape is not None and k == "mesh":
                self.mesh_path.setText(shape.mesh)
                self.mesh_scale.setValue(shape.scale)
            is_component = kind == "component"
            for w in (self.extract_label, self.default_extract, self.extract_edit, self.extract_apply):
                w.setVisible(is_component)
            if is_component:
                default = item.extract is None
                self.default_extract.setChecked(default)
                self.extract_edit.setPlainText(format_directions(DEFAULT_EXTRACT if default else item.extract))
                self.extract_edit.setReadOnly(default)
                self.extract_apply.setEnabled(not default)
        finally:
            for w in self._widgets():
                w.blockSignals(False)

    def shape_from_fields(self):
        k = self.kind.currentData()
        if k == "none":
            return None
        if k == "box":
            return Shape("box", tuple(b.value() for b in self.box_size))
        if k == "cylinder":
            return Shape("cylinder", radius=self.cyl_radius.value(), length=self.cyl_length.value())
        if k == "sphere":
            return Shape("sphere", radius=self.sphere_radius.value())
        return Shape("mesh", mesh=self.mesh_path.text().strip(), scale=self.mesh_scale.value())

    def _kind_chosen(self, _row):
        # "no shape" applies at once; the other kinds wait for their sizes and Apply
        if self.kind.currentData() == "none":
            self.commit_shape()

    def commit_shape(self):
        if self.item_id is not None:
            self._push(SetShape(self.item_id, self.shape_from_fields()))

    def _browse(self):
        source = self.editor.product.source
        base = Path(source).parent if source else Path.cwd()
        path, _ = QFileDialog.getOpenFileName(self, "Mesh file", str(base), MESH_FILTER)
        if not path:
            return
        p = Path(path)
        try:
            p = p.resolve().relative_to(base.resolve())
        except ValueError:
            pass  # outside the product's folder: keep it absolute
        self.mesh_path.setText(p.as_posix())

    def _commit_default_extract(self, checked):
        if self.item_id is None:
            return
        self._push(SetExtract(self.item_id, None if checked else dict(DEFAULT_EXTRACT)))

    def commit_extract(self):
        if self.item_id is None:
            return
        try:
            directions = parse_directions(self.extract_edit.toPlainText())
        except CommandRefused as exc:
            self.editor.refuse(exc.message)
            return
        self._push(SetExtract(self.item_id, directions))

    def _push(self, command):
        ok = self.editor.push(command)
        if not ok:
            item = self.editor.product.item(self.item_id)
            self.fill(item, self.editor.product.kind_of(self.item_id))
        return ok
