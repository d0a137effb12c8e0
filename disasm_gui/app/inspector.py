"""The inspector: the selected item's id, name, membership, pose, features and costs per tool.

The widgets are made once and filled from the product after every change (signals blocked
while filling), so an edit never rebuilds the panel under the user's hands. Every field
commits a core command when editing finishes.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QAbstractItemView, QCheckBox, QComboBox, QDoubleSpinBox, QFormLayout, QGroupBox, QHBoxLayout,
    QGridLayout, QHeaderView, QLabel, QLineEdit, QListWidget, QListWidgetItem, QPlainTextEdit, QPushButton,
    QScrollArea, QSizePolicy, QTableView, QVBoxLayout, QWidget,
)

from ..core.product.commands import (
    CommandRefused, MoveItem, RenameId, SetFastens, SetFeatures, SetInitialTool, SETTINGS, SetName, SetPose,
    SetSetting, SetToolField, descendants, parent_of,
)
from ..core.product.model import DEFAULT_FEATURES, INTERACTION_MODES, Pose
from .icons import icon
from .costtable import CostTableModel
from .shapeeditor import ShapeBox

KIND_TITLES = {
    "component": "Component",
    "fastener": "Fastener",
    "subassembly": "Subassembly",
    "tool": "Tool",
    "product": "Product",
    "tools": "Tools",
}


def _spin(low, high, decimals=4, step=0.01, suffix=""):
    s = QDoubleSpinBox()
    s.setRange(low, high)
    s.setDecimals(decimals)
    s.setSingleStep(step)
    s.setKeyboardTracking(False)
    s.setSuffix(suffix)
    return s


def parse_features(text: str) -> list:
    """Feature points from text, one "x, y, z" (or "x y z") a line; raises CommandRefused."""
    points = []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip().strip("[]")
        if not line:
            continue
        parts = line.replace(",", " ").split()
        try:
            pt = [float(x) for x in parts]
        except ValueError:
            raise CommandRefused(f"features line {n}: '{line}' is not three numbers") from None
        if len(pt) != 3:
            raise CommandRefused(f"features line {n}: a point is three numbers x y z, this has {len(pt)}")
        points.append(pt)
    return points


class Inspector(QScrollArea):
    """Shows and edits one item (None: the product, "tools": the tools section)."""

    selectRequested = Signal(object)  # an id the inspector wants selected (after a rename)

    def __init__(self, editor, parent=None):
        super().__init__(parent)
        self.editor = editor
        self.item_id = None
        self.section = "product"
        self.setWidgetResizable(True)
        # never clipped: a panel narrower than its fields scrolls sideways too
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarAsNeeded)
        self.setMinimumWidth(220)
        body = QWidget()
        self.setWidget(body)
        lay = QVBoxLayout(body)
        lay.setContentsMargins(6, 6, 6, 6)

        head = QHBoxLayout()
        self.kind_icon = QLabel()
        self.title = QLabel()
        self.title.setStyleSheet("font-weight: bold; font-size: 13pt")
        head.addWidget(self.kind_icon)
        head.addWidget(self.title, 1)
        lay.addLayout(head)

        self.item_box = QGroupBox("Item")
        form = QFormLayout(self.item_box)
        self.id_edit = QLineEdit()
        self.id_edit.setToolTip("the id; renaming it updates every reference")
        self.name_edit = QLineEdit()
        self.summary = QLabel()
        self.summary.setWordWrap(True)
        form.addRow("ID", self.id_edit)
        form.addRow("Name", self.name_edit)
        form.addRow(self.summary)
        self.id_label = form.labelForField(self.id_edit)
        lay.addWidget(self.item_box)

        self.member_box = QGroupBox("Membership")
        mform = QFormLayout(self.member_box)
        self.parent_combo = QComboBox()
        self.parent_combo.setToolTip("the subassembly this item is a direct member of")
        mform.addRow("In", self.parent_combo)
        self.members_label = QLabel()
        self.members_label.setWordWrap(True)
        mform.addRow(self.members_label)
        self.fastens_list = QListWidget()
        self.fastens_list.setMaximumHeight(150)
        self.fastens_label = QLabel("Fastens")
        mform.addRow(self.fastens_label)
        mform.addRow(self.fastens_list)
        lay.addWidget(self.member_box)

        self.pose_box = QGroupBox("Pose (world frame)")
        pform = QFormLayout(self.pose_box)
        self.has_pose = QCheckBox("has a pose (needed for the servo cost)")
        pform.addRow(self.has_pose)
        self.xyz = [_spin(-100, 100, decimals=6, suffix=" m") for _ in range(3)]
        self.rpy = [_spin(-10, 10, decimals=6, step=0.05, suffix=" rad") for _ in range(3)]
        grid = QGridLayout()
        for i, (a, b) in enumerate(zip("xyz", ("roll", "pitch", "yaw"))):
            grid.addWidget(QLabel(a), i, 0)
            grid.addWidget(self.xyz[i], i, 1)
            grid.addWidget(QLabel(b), i, 2)
            grid.addWidget(self.rpy[i], i, 3)
        for box in self.xyz + self.rpy:
            box.setMinimumWidth(60)
            box.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Fixed)
        grid.setColumnStretch(1, 1)
        grid.setColumnStretch(3, 1)
        pform.addRow(grid)
        lay.addWidget(self.pose_box)

        self.features_box = QGroupBox("Feature points (item frame)")
        fl = QVBoxLayout(self.features_box)
        self.default_features = QCheckBox("the default 0.04 m square")
        self.features_edit = QPlainTextEdit()
        self.features_edit.setPlaceholderText("x, y, z  (one point a line, metres)")
        self.features_edit.setMaximumHeight(90)
        self.features_apply = QPushButton("Apply points")
        fl.addWidget(self.default_features)
        fl.addWidget(self.features_edit)
        fl.addWidget(self.features_apply, 0, Qt.AlignRight)
        lay.addWidget(self.features_box)

        self.shape_box = ShapeBox(editor, self)
        lay.addWidget(self.shape_box)

        self.tool_box = QGroupBox("Tool")
        tform = QFormLayout(self.tool_box)
        self.change_cost = _spin(0, 1e6, decimals=3, step=0.5)
        self.standoff = _spin(0.001, 10, decimals=3, step=0.01, suffix=" m")
        self.yaw = _spin(-10, 10, step=0.05, suffix=" rad")
        self.initial_tool = QCheckBox("mounted at the start (planner.initial_tool)")
        tform.addRow("Change cost", self.change_cost)
        tform.addRow("Standoff", self.standoff)
        tform.addRow("Yaw", self.yaw)
        tform.addRow(self.initial_tool)
        lay.addWidget(self.tool_box)

        self.cost_box = QGroupBox("Costs per tool (base)")
        cl = QVBoxLayout(self.cost_box)
        self.costs = CostTableModel(editor, self)
        self.cost_view = QTableView()
        self.cost_view.setModel(self.costs)
        self.cost_view.setEditTriggers(QAbstractItemView.DoubleClicked | QAbstractItemView.EditKeyPressed
                                       | QAbstractItemView.AnyKeyPressed)
        self.cost_view.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeToContents)
        self.cost_view.horizontalHeader().setMinimumSectionSize(44)
        self.cost_view.verticalHeader().setSectionResizeMode(QHeaderView.ResizeToContents)
        self.cost_view.setMaximumHeight(180)
        cl.addWidget(self.cost_view)
        lay.addWidget(self.cost_box)

        self.settings_box = QGroupBox("Product settings")
        sl = QVBoxLayout(self.settings_box)
        self.setting_widgets = {}  # (section, name) -> widget
        for section, title in (("servo", "Servo (SPEC §3)"), ("camera", "Camera"), ("robot", "Robot")):
            sub = QGroupBox(title)
            sub.setFlat(True)
            form = QFormLayout(sub)
            for name, kind in SETTINGS[section].items():
                w = self._setting_widget(section, name, kind)
                self.setting_widgets[(section, name)] = w
                form.addRow(name, w)
            sl.addWidget(sub)
        self.initial_combo = QComboBox()
        self.initial_combo.setToolTip("the tool mounted when the plan starts (planner.initial_tool)")
        self.initial_combo.activated.connect(self._commit_initial_combo)
        planner = QFormLayout()
        planner.addRow("initial tool", self.initial_combo)
        sl.addLayout(planner)
        lay.addWidget(self.settings_box)
        lay.addStretch(1)

        self.id_edit.editingFinished.connect(self._commit_id)
        self.name_edit.editingFinished.connect(self._commit_name)
        self.parent_combo.activated.connect(self._commit_parent)
        self.fastens_list.itemChanged.connect(self._commit_fastens)
        self.has_pose.toggled.connect(self._commit_pose)
        for b in self.xyz + self.rpy:
            b.editingFinished.connect(self._commit_pose)
        self.default_features.toggled.connect(self._commit_default_features)
        self.features_apply.clicked.connect(self._commit_features)
        self.change_cost.editingFinished.connect(lambda: self._commit_tool("change_cost", self.change_cost))
        self.standoff.editingFinished.connect(lambda: self._commit_tool("standoff", self.standoff))
        self.yaw.editingFinished.connect(lambda: self._commit_tool("yaw", self.yaw))
        self.initial_tool.toggled.connect(self._commit_initial_tool)

        editor.changed.connect(self._on_change)
        editor.documentReplaced.connect(lambda _doc: self.show_item(None))
        self.show_item(None)

    def comfortable_width(self) -> int:
        """A width showing every section without a sideways scroll bar (the widest section's
        minimum, the vertical scroll bar and the frame), at least 340 px."""
        body = self.widget()
        widest = body.minimumSizeHint().width()
        for box in (self.item_box, self.member_box, self.pose_box, self.features_box, self.tool_box,
                    self.cost_box, self.settings_box):
            widest = max(widest, box.minimumSizeHint().width() + 12)
        bar = self.style().pixelMetric(self.style().PixelMetric.PM_ScrollBarExtent)
        return max(340, widest + bar + 2 * self.frameWidth() + 4)

    def _setting_widget(self, section, name, kind):
        if kind == "bool":
            w = QCheckBox()
            w.toggled.connect(lambda v, s=section, n=name: self._push(SetSetting(s, n, bool(v))))
        elif kind == "text" and (section, name) == ("servo", "interaction"):
            w = QComboBox()
            w.addItems(list(INTERACTION_MODES))
            w.activated.connect(lambda _i, s=section, n=name, w=w: self._push(SetSetting(s, n, w.currentText())))
        elif kind == "text":
            w = QLineEdit()
            w.editingFinished.connect(lambda s=section, n=name, w=w: self._push(SetSetting(s, n, w.text())))
        else:
            w = _spin(-1e6, 1e6, decimals=0 if kind == "whole" else 6, step=1 if kind == "whole" else 0.01)
            w.editingFinished.connect(lambda s=section, n=name, w=w: self._push(SetSetting(s, n, w.value())))
        return w

    def _fill_settings(self, p):
        for (section, name), w in self.setting_widgets.items():
            value = getattr(getattr(p, section), name)
            if isinstance(w, QCheckBox):
                w.setChecked(bool(value))
            elif isinstance(w, QComboBox):
                w.setCurrentText(str(value))
            elif isinstance(w, QLineEdit):
                w.setText(str(value))
            else:
                w.setValue(float(value))
        tools = [None] + p.tool_ids()
        self.initial_combo.clear()
        for t in tools:
            self.initial_combo.addItem("(none)" if t is None else t, t)
        self.initial_combo.setCurrentIndex(tools.index(p.planner.initial_tool) if p.planner.initial_tool in tools else 0)

    def _commit_initial_combo(self, _row):
        self._push(SetInitialTool(self.initial_combo.currentData()))

    # --- what is shown ---------------------------------------------------------------------
    def show_item(self, item_id, section=None):
        """Show an item by id; None shows the product, section="tools" the tools section."""
        p = self.editor.product
        if item_id is not None and p.item(item_id) is None:
            item_id = None
        self.item_id = item_id
        self.section = section or (p.kind_of(item_id) if item_id else "product")
        self.costs.set_item(item_id)
        self.refresh()

    def _on_change(self, change):
        if change.kind == "saved":  # the file shown, and file names a Save As rewrote
            self.refresh()
            return
        if change.kind not in ("edit", "servo"):
            return
        if self.item_id in change.renamed:
            self.item_id = change.renamed[self.item_id]
        if self.item_id is not None and self.editor.product.item(self.item_id) is None:
            self.show_item(None)
            return
        self.costs.refresh()
        self.refresh()

    def refresh(self):
        p = self.editor.product
        kind = self.section
        item = p.item(self.item_id) if self.item_id else None
        widgets = [self.id_edit, self.name_edit, self.parent_combo, self.fastens_list, self.has_pose,
                   *self.xyz, *self.rpy, self.default_features, self.features_edit, self.change_cost,
                   self.standoff, self.yaw, self.initial_tool, self.initial_combo, *self.setting_widgets.values()]
        for w in widgets:
            w.blockSignals(True)
        try:
            self.kind_icon.setPixmap(icon(kind).pixmap(20, 20))
            self.title.setText(f"{KIND_TITLES[kind]} {item.id}" if item else KIND_TITLES[kind])
            placed = kind in ("component", "fastener", "subassembly")
            self.item_box.setVisible(kind != "tools")
            self.id_edit.setVisible(item is not None)
            self.id_label.setVisible(item is not None)
            self.member_box.setVisible(placed)
            self.pose_box.setVisible(placed)
            self.features_box.setVisible(placed)
            self.shape_box.setVisible(kind in ("component", "fastener"))
            self.tool_box.setVisible(kind == "tool")
            self.cost_box.setVisible(kind in ("component", "fastener"))
            self.settings_box.setVisible(kind == "product")
            if kind == "product":
                self._fill_settings(p)
                self.name_edit.setText(p.name)
                self.summary.setText(
                    f"{len(p.components)} components, {len(p.fasteners)} fasteners, "
                    f"{len(p.subassemblies)} subassemblies, {len(p.unions)} unions, {len(p.tools)} tools"
                    + (f"\nFile: {p.source}" if p.source else "")
                )
            elif item is not None:
                self.id_edit.setText(item.id)
                self.name_edit.setText(item.name)
                self.summary.setText("")
            if placed:
                self._fill_membership(p, kind, item)
                self._fill_pose(item)
                self._fill_features(item)
            if kind in ("component", "fastener"):
                self.shape_box.fill(item, kind)
            if kind == "tool":
                self.change_cost.setValue(item.change_cost)
                self.standoff.setValue(item.standoff)
                self.yaw.setValue(item.yaw)
                self.initial_tool.setChecked(p.planner.initial_tool == item.id)
            if kind == "component":
                self.cost_box.setTitle(f"Unions of {item.id}: base cost per tool, route")
            elif kind == "fastener":
                self.cost_box.setTitle(f"Removing {item.id}: base cost per tool")
        finally:
            for w in widgets:
                w.blockSignals(False)

    def _fill_membership(self, p, kind, item):
        par = parent_of(p, item.id)
        below = set(descendants(p, item.id)) | {item.id}
        choices = [None] + [s.id for s in p.subassemblies if s.id not in below]
        if par is not None and par.id not in choices:  # a cycle (a product with problems): show it as it is
            choices.append(par.id)
        self.parent_combo.clear()
        for c in choices:
            self.parent_combo.addItem("(the product)" if c is None else c, c)
        self.parent_combo.setCurrentIndex(choices.index(par.id if par else None))
        if kind == "subassembly":
            self.members_label.setText("Members: " + ", ".join(item.members))
        self.members_label.setVisible(kind == "subassembly")
        is_fastener = kind == "fastener"
        self.fastens_label.setVisible(is_fastener)
        self.fastens_list.setVisible(is_fastener)
        if is_fastener:
            ids = p.component_ids()
            if [self.fastens_list.item(i).data(Qt.UserRole) for i in range(self.fastens_list.count())] != ids:
                self.fastens_list.clear()
                for c in ids:
                    li = QListWidgetItem(c)
                    li.setData(Qt.UserRole, c)
                    li.setFlags(Qt.ItemIsEnabled | Qt.ItemIsUserCheckable)
                    self.fastens_list.addItem(li)
            for i in range(self.fastens_list.count()):
                li = self.fastens_list.item(i)
                li.setCheckState(Qt.Checked if li.data(Qt.UserRole) in item.fastens else Qt.Unchecked)

    def _fill_pose(self, item):
        has = item.pose is not None
        self.has_pose.setChecked(has)
        pose = item.pose or Pose()
        for b, v in zip(self.xyz + self.rpy, tuple(pose.xyz) + tuple(pose.rpy)):
            b.setValue(float(v))
            b.setEnabled(has)

    def _fill_features(self, item):
        default = item.features is None
        self.default_features.setChecked(default)
        pts = DEFAULT_FEATURES if default else item.features
        self.features_edit.setPlainText("\n".join(", ".join(f"{v:g}" for v in pt) for pt in pts))
        self.features_edit.setReadOnly(default)
        self.features_apply.setEnabled(not default)

    # --- commits ---------------------------------------------------------------------------
    def _push(self, command):
        ok = self.editor.push(command)
        if not ok:
            self.refresh()  # show the model's values again after a refusal
        return ok

    def _commit_id(self):
        if self.item_id is None:
            return
        new = self.id_edit.text().strip()
        if new != self.item_id and self._push(RenameId(self.item_id, new)):
            self.selectRequested.emit(new)

    def _commit_name(self):
        if self.section == "product":
            self._push(SetName(None, self.name_edit.text()))
        elif self.item_id is not None:
            self._push(SetName(self.item_id, self.name_edit.text()))

    def _commit_parent(self, _row):
        if self.item_id is not None:
            self._push(MoveItem(self.item_id, self.parent_combo.currentData()))

    def _commit_fastens(self, li):
        if self.item_id is not None:
            self._push(SetFastens(self.item_id, li.data(Qt.UserRole), li.checkState() == Qt.Checked))

    def _commit_pose(self, *_):
        if self.item_id is None:
            return
        if not self.has_pose.isChecked():
            self._push(SetPose(self.item_id, None))
            return
        pose = Pose(tuple(b.value() for b in self.xyz), tuple(b.value() for b in self.rpy))
        self._push(SetPose(self.item_id, pose))

    def _commit_default_features(self, checked):
        if self.item_id is None:
            return
        self._push(SetFeatures(self.item_id, None if checked else [list(p) for p in DEFAULT_FEATURES]))

    def _commit_features(self):
        if self.item_id is None:
            return
        try:
            points = parse_features(self.features_edit.toPlainText())
        except CommandRefused as exc:
            self.editor.refuse(exc.message)
            return
        self._push(SetFeatures(self.item_id, points))

    def _commit_tool(self, name, box):
        if self.item_id is not None:
            self._push(SetToolField(self.item_id, name, box.value()))

    def _commit_initial_tool(self, checked):
        if self.item_id is not None:
            self._push(SetInitialTool(self.item_id if checked else None))
