"""The servo playback's transport: to the start, one back, play / pause, one forward, to the
end, the speed, a slider over the samples and where the playback is."""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QSlider, QStyle, QToolButton, QWidget

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


class Transport(QWidget):
    seekRequested = Signal(int)  # the slider moved, or "first sample" / "last sample" was pressed
    stepRequested = Signal(int)  # one sample back (-1) or forward (+1)
    toggleRequested = Signal()  # play / pause
    speedChosen = Signal(float)
    toEndRequested = Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        st = self.style()
        controls = QHBoxLayout(self)
        controls.setContentsMargins(0, 0, 0, 0)
        self.start_button = self._button(st.standardIcon(QStyle.SP_MediaSkipBackward), "To the first sample",
                                         lambda: self.seekRequested.emit(0))
        self.back_button = self._button(st.standardIcon(QStyle.SP_MediaSeekBackward), "One sample back",
                                        lambda: self.stepRequested.emit(-1))
        self.play_button = self._button(st.standardIcon(QStyle.SP_MediaPlay), "Play / pause (space)",
                                        self.toggleRequested.emit)
        self.forward_button = self._button(st.standardIcon(QStyle.SP_MediaSeekForward), "One sample forward",
                                           lambda: self.stepRequested.emit(1))
        self.end_button = self._button(st.standardIcon(QStyle.SP_MediaSkipForward), "To the last sample",
                                       self.toEndRequested.emit)
        for b in self.buttons():
            controls.addWidget(b)
        self.speed_combo = QComboBox()
        for s in SPEEDS:
            self.speed_combo.addItem(f"{s:g}×", s)
        self.speed_combo.setCurrentIndex(SPEEDS.index(1.0))
        self.speed_combo.setToolTip("playback speed (1× = the trajectory's own time, one sample per servo dt)")
        self.speed_combo.currentIndexChanged.connect(lambda i: self.speedChosen.emit(self.speed_combo.itemData(i)))
        controls.addWidget(self.speed_combo)
        self.slider = QSlider(Qt.Horizontal)
        self.slider.setMinimum(0)
        self.slider.valueChanged.connect(self.seekRequested.emit)
        controls.addWidget(self.slider, 1)
        self.position_label = QLabel()
        self.position_label.setMinimumWidth(280)
        controls.addWidget(self.position_label)

    def _button(self, icon, tip, slot):
        b = QToolButton()
        b.setIcon(icon)
        b.setToolTip(tip)
        b.setAutoRaise(True)
        b.clicked.connect(lambda _c=False: slot())
        return b

    def buttons(self) -> tuple:
        return (self.start_button, self.back_button, self.play_button, self.forward_button, self.end_button)

    def set_range(self, last: int) -> None:
        """Samples 0..last, at 0 (without seeking)."""
        self.slider.blockSignals(True)
        self.slider.setMaximum(max(0, last))
        self.slider.setValue(0)
        self.slider.blockSignals(False)

    def set_position(self, k: int) -> None:
        self.slider.blockSignals(True)
        self.slider.setValue(k)
        self.slider.blockSignals(False)

    def set_enabled(self, on: bool) -> None:
        for w in self.buttons() + (self.slider, self.speed_combo):
            w.setEnabled(on)

    def set_playing(self, playing: bool) -> None:
        icon = QStyle.SP_MediaPause if playing else QStyle.SP_MediaPlay
        self.play_button.setIcon(self.style().standardIcon(icon))

    def set_speed(self, speed: float) -> None:
        i = self.speed_combo.findData(speed)
        if i >= 0 and i != self.speed_combo.currentIndex():
            self.speed_combo.setCurrentIndex(i)
