"""The plan view's request bar: what to plan (target, planners, servo costs, live replanning,
time limit), the Plan and Cancel buttons and the progress of the running job."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QCheckBox, QComboBox, QDoubleSpinBox, QHBoxLayout, QLabel, QProgressBar, QToolButton, QVBoxLayout,
    QWidget,
)

from .plancontroller import PlanRequest
from .planjobs import DEFAULT_TIME_LIMIT, PLANNERS


class PlanRequestBar(QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        rows = QVBoxLayout(self)  # two rows: the panel fits a narrow window
        rows.setContentsMargins(0, 0, 0, 0)
        rows.setSpacing(2)
        top, options = QHBoxLayout(), QHBoxLayout()
        rows.addLayout(top)
        rows.addLayout(options)
        self.target_combo = QComboBox()
        self.target_combo.setToolTip("the component or subassembly to get out")
        self.target_combo.setMinimumContentsLength(16)
        self.target_combo.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
        self.from_selection = QToolButton()
        self.from_selection.setText("◂ Selection")
        self.from_selection.setToolTip("use the item selected in the product tree as the target")
        self.planner_combo = QComboBox()
        for text, data in (("both", PLANNERS), ("optimal", ("optimal",)), ("paper", ("paper",))):
            self.planner_combo.addItem(text, data)
        self.planner_combo.setToolTip("which planners to run: both side by side, or one")
        self.servo_check = QCheckBox("servo costs")
        self.servo_check.setChecked(True)
        self.servo_check.setToolTip("include the visual-servoing cost weight / C_r of each move (SPEC §3)")
        self.live_check = QCheckBox("live")
        self.live_check.setChecked(True)
        self.live_check.setToolTip("replan after every edit (trajectories are recomputed only where they changed)")
        self.time_limit = QDoubleSpinBox()
        self.time_limit.setRange(0.5, 3600.0)
        self.time_limit.setValue(DEFAULT_TIME_LIMIT)
        self.time_limit.setSuffix(" s")
        self.time_limit.setToolTip("time limit of the optimal search; past it, its best plan comes back "
                                   "with a lower bound")
        # the plan view gives these their actions (Plan › Plan the target, Cancel planning)
        self.plan_button = QToolButton()
        self.cancel_button = QToolButton()
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setTextVisible(False)
        self.progress.setMaximumWidth(160)
        keep = self.progress.sizePolicy()
        keep.setRetainSizeWhenHidden(True)  # shown while a job runs; the bar does not jump
        self.progress.setSizePolicy(keep)
        self.progress.setVisible(False)
        for w in (QLabel("Target:"), self.target_combo, self.from_selection, self.plan_button, self.cancel_button,
                  self.progress):
            top.addWidget(w)
        top.addStretch(1)
        for w in (QLabel("Planners:"), self.planner_combo, self.servo_check, self.live_check, QLabel("time limit:"),
                  self.time_limit):
            options.addWidget(w)
        options.addStretch(1)

    def fill_targets(self, product) -> None:
        """The product's components and subassemblies, keeping the current target if it stays."""
        combo = self.target_combo
        keep = combo.currentData()
        combo.blockSignals(True)
        combo.clear()
        for kind, group in (("component", product.components), ("subassembly", product.subassemblies)):
            for it in group:
                combo.addItem(f"{it.id} — {it.name}" if it.name != it.id else it.id, it.id)
                combo.setItemData(combo.count() - 1, kind, Qt.ToolTipRole)
        i = combo.findData(keep)
        if i >= 0:
            combo.setCurrentIndex(i)
        combo.blockSignals(False)

    def target(self):
        return self.target_combo.currentData()

    def set_target(self, item_id: str) -> None:
        i = self.target_combo.findData(item_id)
        if i >= 0:
            self.target_combo.setCurrentIndex(i)

    def planners(self) -> tuple:
        return tuple(self.planner_combo.currentData())

    def set_planners(self, planners) -> None:
        for i in range(self.planner_combo.count()):
            if tuple(self.planner_combo.itemData(i)) == tuple(planners):
                self.planner_combo.setCurrentIndex(i)

    def live(self) -> bool:
        return self.live_check.isChecked()

    def request(self):
        """The PlanRequest the bar shows (None without a target)."""
        target = self.target()
        if target is None:
            return None
        return PlanRequest(target, self.planners(), self.servo_check.isChecked(), self.time_limit.value())

    def set_progress(self, fraction: float) -> None:
        self.progress.setValue(int(round(1000 * fraction)))

    def set_busy(self, busy: bool) -> None:
        self.progress.setVisible(busy)
