"""The timeline bar: play/pause, step, scrub, loop and speed, driving the session's frame.

Every viewport plays from the session's one frame (the joined clip's timeline), so they all
stay in sync. Playback advances by elapsed wall-clock time rather than by timer ticks, so a
slow repaint drops frames instead of slowing the animation down.
"""

from __future__ import annotations

from PySide6.QtCore import QElapsedTimer, QObject, Qt, QTimer
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QHBoxLayout,
    QLabel,
    QSlider,
    QStyle,
    QToolButton,
    QWidget,
)

from stylecomp.session import EditSession

SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0)
# Timer interval in ms: ~60 Hz; the frame shown is derived from the elapsed time.
_TICK_MS = 16


class Player:
    """Advances the session's frame while it is playing."""

    def __init__(self, session: EditSession, parent: QObject | None = None) -> None:
        self.session = session
        self.speed = 1.0
        self.loop = True
        self._timer = QTimer(parent)  # dies with its window: no tick reaches a closed one
        self._timer.setInterval(_TICK_MS)
        self._timer.timeout.connect(self._tick)
        self._clock = QElapsedTimer()
        self._start_frame = 0
        session.events.connect("playing", self._on_playing)

    def _on_playing(self, playing: bool) -> None:
        if playing:
            self._restart()
            self._timer.start()
        else:
            self._timer.stop()

    def _restart(self) -> None:
        self._start_frame = self.session.frame
        self._clock.start()

    def set_speed(self, speed: float) -> None:
        self.speed = float(speed)
        self._restart()

    def _fps(self) -> float:
        try:
            return self.session.base_motion("a").fps
        except ValueError:
            return 30.0

    def _tick(self) -> None:
        s = self.session
        n = s.num_frames
        if n == 0:
            s.set_playing(False)
            return
        elapsed = self._clock.elapsed() / 1000.0
        target = self._start_frame + int(elapsed * self._fps() * self.speed)
        if target >= n and not self.loop:
            s.set_frame(n - 1)
            s.set_playing(False)
            return
        s.set_frame(target % n)

    def stop(self) -> None:
        self._timer.stop()


class TimelineBar(QWidget):
    """Transport controls and a scrub slider over the joined clip (A then B)."""

    def __init__(self, session: EditSession, player: Player, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.session, self.player = session, player
        self._build()
        session.events.connect("frame", self._show_frame)
        session.events.connect("playing", self._show_playing)
        session.events.connect("decomposition", lambda _d: self._show_range())
        session.events.connect("clips", lambda _c: self._show_range())
        self._show_range()

    def _button(self, icon: QStyle.StandardPixmap, tip: str, slot) -> QToolButton:
        b = QToolButton(self)
        b.setIcon(self.style().standardIcon(icon))
        b.setToolTip(tip)
        b.setAutoRaise(True)
        b.clicked.connect(slot)
        return b

    def _build(self) -> None:
        s = self.session
        row = QHBoxLayout(self)
        row.setContentsMargins(6, 2, 6, 2)
        P = QStyle.StandardPixmap
        self.start_button = self._button(P.SP_MediaSkipBackward, "First frame (Home)", lambda: s.set_frame(0))
        self.back_button = self._button(P.SP_MediaSeekBackward, "Previous frame (Left)", lambda: s.step(-1))
        self.play_button = self._button(
            P.SP_MediaPlay, "Play / pause (Space)", lambda: s.set_playing(not s.playing)
        )
        self.forward_button = self._button(P.SP_MediaSeekForward, "Next frame (Right)", lambda: s.step(1))
        self.end_button = self._button(
            P.SP_MediaSkipForward, "Last frame (End)", lambda: s.set_frame(s.num_frames - 1)
        )
        for b in (
            self.start_button,
            self.back_button,
            self.play_button,
            self.forward_button,
            self.end_button,
        ):
            row.addWidget(b)
        self.slider = QSlider(Qt.Orientation.Horizontal, self)
        self.slider.setToolTip("Scrub the joined clip: clip A's frames, then clip B's")
        self.slider.valueChanged.connect(s.set_frame)
        row.addWidget(self.slider, 1)
        self.frame_label = QLabel(self)
        # A fixed size: the text changes on every frame played, and a label that may change
        # size asks its window to lay itself out again each time.
        metrics = self.frame_label.fontMetrics()
        self.frame_label.setFixedSize(
            max(190, metrics.horizontalAdvance("00000 / 00000   clip B 00000/00000") + 8),
            metrics.height() + 4,
        )
        self.frame_label.setToolTip("Frame on the joined clip, and which clip's half is playing")
        row.addWidget(self.frame_label)
        self.loop_box = QCheckBox("Loop", self)
        self.loop_box.setChecked(True)
        self.loop_box.setToolTip("Start again from the first frame at the end")
        self.loop_box.toggled.connect(lambda on: setattr(self.player, "loop", on))
        row.addWidget(self.loop_box)
        self.speed_box = QComboBox(self)
        for speed in SPEEDS:
            self.speed_box.addItem(f"{speed:g}x", speed)
        self.speed_box.setCurrentIndex(SPEEDS.index(1.0))
        self.speed_box.setToolTip("Playback speed")
        self.speed_box.currentIndexChanged.connect(lambda i: self.player.set_speed(SPEEDS[i]))
        row.addWidget(self.speed_box)

    def _show_range(self) -> None:
        self.slider.blockSignals(True)
        self.slider.setRange(0, max(self.session.num_frames - 1, 0))
        self.slider.blockSignals(False)
        self._show_frame(self.session.frame)

    def _show_frame(self, frame: int) -> None:
        self.slider.blockSignals(True)
        self.slider.setValue(frame)
        self.slider.blockSignals(False)
        s = self.session
        fa, fb = s.clip_frames
        if fa + fb == 0:
            text = "no clips"
        else:
            half = s.half(frame)
            local = s.local_frame(half, frame)
            total = fa if half == "a" else fb
            text = f"{frame + 1} / {fa + fb}   clip {half.upper()} {local + 1}/{total}"
        if text != self.frame_label.text():
            self.frame_label.setText(text)

    def _show_playing(self, playing: bool) -> None:
        icon = QStyle.StandardPixmap.SP_MediaPause if playing else QStyle.StandardPixmap.SP_MediaPlay
        self.play_button.setIcon(self.style().standardIcon(icon))
