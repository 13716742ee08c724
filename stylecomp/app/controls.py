"""The side panel: decomposition, component, transfer and scale controls.

Thin widgets: each control calls one session method, and each session event updates the
controls that show it with their signals blocked, so a model change never echoes back as an
edit (napari's ``QtDims`` does the same). A session method that refuses an edit raises
:class:`~stylecomp.core.errors.StylecompError`; the panel hands it to ``on_error`` and then
shows the model's state again, so the control never disagrees with the model.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor, QFont, QPainter, QStandardItem, QStandardItemModel
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QCompleter,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QProgressBar,
    QPushButton,
    QSizePolicy,
    QSlider,
    QSpinBox,
    QStyle,
    QStyleOptionSlider,
    QVBoxLayout,
    QWidget,
)

from stylecomp.core import vocabulary  # the ranges the session files and the CLI share
from stylecomp.core.errors import StylecompError
from stylecomp.render.palette import PALETTE
from stylecomp.session import EditSession
from stylecomp.session.state import MAX_COMPONENTS

from .anatomy import readable_dof
from .viewgrid import css, dropped_paths

DIRECTIONS = (
    ("a_gets_b", "A gets B's style"),
    ("b_gets_a", "B gets A's style"),
    ("both", "Both directions"),
)
UP_AXES = (
    ("auto", "auto: found from each body"),
    ("y", "Y up"),
    ("z", "Z up"),
    ("x", "X up"),
)
REPRESENTATIONS = (
    ("points", "Points (joint positions)"),
    ("quaternions", "Quaternions"),
    ("euler", "Euler angles"),
)
MASKS = (
    ("", "Whole body"),
    ("upper", "Upper body"),
    ("lower", "Lower body"),
    ("joints", "Chosen joints\u2026"),
)
# The amount slider works in hundredths: -1 .. 2 as -100 .. 200.
_AMOUNT_STEPS = 100
# The low-pass field takes what is typed (a cutoff at or above half the frame rate filters
# nothing, and the transfer's notes say so).
MAX_CUTOFF_HZ = 1000.0
AUTO_DOF_TEXT = "auto: which foot is ahead (recommended)"
AUTO_DOF_TIP = (
    "auto aligns the clips step by step on how far the left foot is ahead of the right one,"
    " so a left step never meets a right one; clips without a gait are aligned on their"
    " overall pose instead"
)
# What the report panel says while the report of the settings on screen is being made.
REPORT_UPDATING = "Updating the quality report\u2026"
DOF_GROUPS = ("Gait", "Hips", "Spine", "Head and neck", "Arms", "Legs")


class JumpSlider(QSlider):
    """A slider whose groove jumps to where it is clicked (and can be dragged on from there),
    as in Blender and Maya; Qt's default moves it a page towards the click."""

    def mousePressEvent(self, event) -> None:  # noqa: N802 - Qt override
        if event.button() == Qt.MouseButton.LeftButton:
            option = QStyleOptionSlider()
            self.initStyleOption(option)
            handle = self.style().subControlRect(
                QStyle.ComplexControl.CC_Slider, option, QStyle.SubControl.SC_SliderHandle, self
            )
            if not handle.contains(event.position().toPoint()):
                groove = self.style().subControlRect(
                    QStyle.ComplexControl.CC_Slider, option, QStyle.SubControl.SC_SliderGroove, self
                )
                span = max(groove.width() - handle.width(), 1)
                x = int(event.position().x()) - groove.x() - handle.width() // 2
                value = QStyle.sliderValueFromPosition(
                    self.minimum(), self.maximum(), x, span, option.upsideDown
                )
                self.setSliderDown(True)  # a drag from here is one edit, as the handle's is
                self.setValue(value)
                self._jumped = True
        super().mousePressEvent(event)

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().mouseReleaseEvent(event)
        if getattr(self, "_jumped", False):
            self._jumped = False
            if self.isSliderDown():
                self.setSliderDown(False)  # emits sliderReleased: the amount settles


def _compact(button: QPushButton) -> QPushButton:
    """A clip row's button only as wide as its words (and 60 px, an easy target): the style's
    80 px minimum would leave the file name beside the buttons no room in a 1280 px window."""
    button.setFixedWidth(max(button.fontMetrics().horizontalAdvance(button.text()) + 24, 60))
    return button


def blocked(widget, setter: Callable, *args) -> None:
    """Call ``setter(*args)`` with ``widget``'s signals blocked (a model-to-view update)."""
    old = widget.blockSignals(True)
    try:
        setter(*args)
    finally:
        widget.blockSignals(old)


class NameLabel(QLabel):
    """A clip's file name after a dot in the clip's colour, elided in the middle where the
    row is narrower than the name (its start and its ``.bvh`` stay: a 1280 px window leaves
    clip C's name about 70 px beside its buttons). :meth:`text` and the tooltip keep the
    whole name."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._name: tuple[str, str] | None = None  # (the dot's colour, the name)
        self.setTextFormat(Qt.TextFormat.RichText)
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)

    def show_name(self, colour: str, name: str | None) -> None:
        """``name`` after a dot in ``colour`` (a CSS colour), or "none" in italics."""
        self._name = None if not name else (colour, name)
        self.setText(f"<span style='color:{colour}'>\u25cf</span> {name}" if name else "<i>none</i>")

    def shown_name(self) -> str:
        """The name as drawn now: elided to the label's width where it does not fit."""
        if self._name is None:
            return ""
        metrics = self.fontMetrics()
        room = self.contentsRect().width() - metrics.horizontalAdvance("\u25cf ")
        return metrics.elidedText(self._name[1], Qt.TextElideMode.ElideMiddle, max(room, 0))

    def paintEvent(self, event) -> None:  # noqa: N802 - Qt override
        if self._name is None:
            super().paintEvent(event)
            return
        painter = QPainter(self)
        rect = self.contentsRect()
        align = Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter
        painter.setPen(QColor(self._name[0]))
        painter.drawText(rect, align, "\u25cf")
        painter.setPen(self.palette().color(self.foregroundRole()))
        dot = self.fontMetrics().horizontalAdvance("\u25cf ")
        painter.drawText(rect.adjusted(dot, 0, 0, 0), align, self.shown_name())


class DropLabel(NameLabel):
    """A name label that takes BVH files dropped on it (clip C's row: C has no viewport of
    its own until it is chosen)."""

    files_dropped = Signal(list)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setAcceptDrops(True)

    def dragEnterEvent(self, event) -> None:  # noqa: N802 - Qt override
        if [p for p in dropped_paths(event.mimeData()) if p.lower().endswith(".bvh")]:
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802 - Qt override
        paths = [p for p in dropped_paths(event.mimeData()) if p.lower().endswith(".bvh")]
        if paths:
            event.acceptProposedAction()
            self.files_dropped.emit(paths)


class _Group(QGroupBox):
    """A titled group of rows, with a progress bar and stage line of its own (hidden)."""

    def __init__(self, title: str, parent: QWidget | None = None) -> None:
        super().__init__(title, parent)
        self.form = QFormLayout(self)
        self.form.setContentsMargins(8, 6, 8, 6)
        self.form.setVerticalSpacing(5)
        self.form.setFieldGrowthPolicy(QFormLayout.FieldGrowthPolicy.AllNonFixedFieldsGrow)
        self.form.setRowWrapPolicy(QFormLayout.RowWrapPolicy.WrapLongRows)
        self.progress = QProgressBar(self)
        self.progress.setMaximumHeight(10)
        self.progress.setTextVisible(False)
        self.progress.setToolTip("Working in the background; what is on screen stays until it is done")
        self.progress.hide()
        self.stage = QLabel(self)
        self.stage.setObjectName("Note")
        self.stage.setWordWrap(True)
        self.stage.hide()

    def add_progress(self) -> None:
        self.form.addRow(self.progress)
        self.form.addRow(self.stage)

    def set_progress(self, text: str, number: int, stages: int) -> None:
        if stages > 0:
            self.progress.setRange(0, stages)
            self.progress.setValue(max(number - 1, 0))
            text = f"{text} ({number} of {stages})"
        else:
            self.progress.setRange(0, 0)  # busy, no count
        self.stage.setText(text)
        self.progress.show()
        self.stage.show()

    def hide_progress(self) -> None:
        self.progress.hide()
        self.stage.hide()


class ControlPanel(QWidget):
    """Every editing control of the session, in four groups."""

    open_requested = Signal(str)  # "a", "b", "c"
    clip_c_dropped = Signal(list)  # BVH files dropped on clip C's row
    export_requested = Signal(bool)  # every result at once
    save_requested = Signal()
    mapping_requested = Signal()  # the joint mapping table

    def __init__(
        self, session: EditSession, on_error: Callable[[str], None], parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.session = session
        self.on_error = on_error
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.setSpacing(6)
        self.groups: dict[str, _Group] = {}
        for name, make in (
            ("clips", self._clips_group),
            ("decomposition", self._decomposition_group),
            ("components", self._components_group),
            ("transfer", self._transfer_group),
            ("scale", self._scale_group),
            ("output", self._output_group),
        ):
            group = self.groups[name] = make()
            if name in ("clips", "decomposition", "transfer", "output"):
                group.add_progress()
            layout.addWidget(group)
        layout.addStretch(1)
        ev = session.events
        ev.connect("fit", lambda _f: self.show_fit())
        ev.connect(
            "decomposition",
            lambda _d: (
                self.show_decomposition(),
                self.show_mapping(),
                self.show_transfer(),
                self._show_up(),
            ),
        )
        ev.connect("ticked", lambda _t: self.show_components())
        ev.connect("merges", lambda _m: self.show_components())
        ev.connect("transfer", lambda _s: self.show_transfer())
        ev.connect("clips", lambda _c: self.show_clips())
        ev.connect("apply_to", lambda _c: self.show_clip_c())
        ev.connect("amount", self.show_amount)
        ev.connect("scales", lambda _s: self.show_scale())
        self.show_all()

    def _guard(self, fn: Callable, *args, **kwargs) -> None:
        """Run an edit; a refusal reaches the user and the controls show the model again."""
        try:
            fn(*args, **kwargs)
        except StylecompError as exc:
            self.on_error(str(exc))
            self.show_all()

    # ------------------------------------------------------------------ clips and output
    def _clips_group(self) -> QGroupBox:
        g = _Group("Clips")
        self.clip_labels = {}
        for clip in ("a", "b"):
            label = NameLabel()
            button = _compact(QPushButton("Open\u2026"))
            button.setToolTip(
                f"Replace clip {clip.upper()} with another BVH file (or drop one on its viewport)"
            )
            button.clicked.connect(lambda _c=False, c=clip: self.open_requested.emit(c))
            row = QHBoxLayout()
            row.addWidget(label, 1)
            row.addWidget(button)
            g.form.addRow(f"Clip {clip.upper()}", row)
            self.clip_labels[clip] = label
        self.clip_c_label = label = DropLabel()
        label.files_dropped.connect(self.clip_c_dropped.emit)
        self.clip_c_button = _compact(QPushButton("Open\u2026"))
        self.clip_c_button.setToolTip(
            "Give a third clip on clip A's skeleton (a run) the change from A to B"
            " (a walk to an old walk): the paper's clumsy run. Or drop one here"
        )
        self.clip_c_button.clicked.connect(lambda: self.open_requested.emit("c"))
        self.clear_c_button = _compact(QPushButton("Clear"))
        self.clear_c_button.setToolTip("Remove clip C and its result")
        self.clear_c_button.clicked.connect(lambda: self._guard(self.session.set_clip_c, None))
        row = QHBoxLayout()
        row.addWidget(label, 1)
        row.addWidget(self.clip_c_button)
        row.addWidget(self.clear_c_button)
        g.form.addRow("Apply to", row)
        self.swap_button = QPushButton("Swap A and B")
        self.swap_button.setToolTip("Make clip A clip B and the other way round (a new decomposition)")
        self.swap_button.clicked.connect(lambda: self._guard(self.session.swap_clips))
        self.mapping_button = QPushButton("Joint mapping\u2026")
        self.mapping_button.setToolTip(
            "Which of B's joints stands for which of A's when B is put onto A's"
            " skeleton: the automatic map, with a confidence per joint, to edit"
        )
        self.mapping_button.clicked.connect(self.mapping_requested.emit)
        row = QHBoxLayout()
        row.addWidget(self.swap_button)
        row.addWidget(self.mapping_button)
        g.form.addRow(row)
        self.mapping_label = QLabel()
        self.mapping_label.setObjectName("Note")
        self.mapping_label.setWordWrap(True)
        self.mapping_label.setTextFormat(Qt.TextFormat.RichText)
        self.mapping_label.hide()
        g.form.addRow(self.mapping_label)
        return g

    def show_mapping(self) -> None:
        """Say how clip B was put onto A's skeleton (hidden when B is on A's skeleton)."""
        s = self.session
        r = s.retargeted
        if r is None or s.fit_pending:
            self.mapping_label.hide()
            return
        jmap = r.mapping
        text = (
            f"B is on another skeleton and is put onto A's ({r.source_up.upper()} up \u2192"
            f" {r.target_up.upper()} up, scale {r.scale:.3g}): <b>{len(jmap.mapped)} of"
            f" {len(jmap.base_names)}</b> of A's points mapped"
        )
        for names, what in ((r.shared, "turn with their chain"), (r.free, "keep A's motion")):
            if names:
                text += f"; {', '.join(names[:4])}" + (" \u2026" if len(names) > 4 else "") + f" {what}"
        low = r.low_confidence()
        if low:
            text += (
                "; <span style='color:#ffb454'>check: "
                + ", ".join(f"{n} \u2192 {jmap.pairs[n]}" for n in low[:4])
                + "</span>"
            )
        errors = [f"{chain} {stats['mean']:.0f}\u00b0" for chain, stats in r.errors.items()]
        if errors:
            text += "<br>Direction error per chain: " + ", ".join(errors)
            rig = [stats["proportions"]["mean"] for stats in r.errors.values() if "proportions" in stats]
            if rig:
                text += f" (bones the rigs' proportions fix: up to {max(rig):.0f}\u00b0)"
        self.mapping_label.setText(text)
        self.mapping_label.setToolTip("\n".join(s.retarget_lines()))
        self.mapping_label.show()

    def set_progress(self, group: str, text: str, number: int = 0, stages: int = 0) -> None:
        """Show work under way in ``group``'s own box: a bar (``number`` of ``stages``, or busy
        when ``stages`` is 0) and a line saying what it is doing."""
        self.groups[group].set_progress(text, number, stages)
        if group == "decomposition":
            self.show_decomposition()

    def hide_progress(self, group: str) -> None:
        self.groups[group].hide_progress()

    @property
    def progress(self) -> QProgressBar:
        """The decomposition's progress bar."""
        return self.groups["decomposition"].progress

    def _output_group(self) -> QGroupBox:
        g = _Group("Output")
        self.export_choice = QComboBox()
        self.export_choice.setToolTip(
            "The result Export BVH writes (Export all writes every one, both directions)"
        )
        self.export_choice.setSizeAdjustPolicy(
            QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon
        )
        self.export_choice.setMinimumContentsLength(12)
        g.form.addRow("Result", self.export_choice)
        row = QHBoxLayout()
        self.export_button = QPushButton("Export BVH\u2026")
        self.export_button.setToolTip(
            "Write the chosen result as BVH, to exactly the name you type (Ctrl+E);"
            " never over a source clip without asking"
        )
        self.export_button.clicked.connect(lambda: self.export_requested.emit(False))
        self.export_all_button = QPushButton("Export all\u2026")
        self.export_all_button.setToolTip(
            "Write every result at once: both directions (whatever Direction"
            " shows) and the scaled components, each named for what it is"
        )
        self.export_all_button.clicked.connect(lambda: self.export_requested.emit(True))
        self.save_button = QPushButton("Save\u2026")
        self.save_button.setToolTip("Save clips, parameters and selections as a .stylecomp project (Ctrl+S)")
        self.save_button.clicked.connect(self.save_requested.emit)
        for b in (self.export_button, self.export_all_button, self.save_button):
            row.addWidget(b)
        g.form.addRow(row)
        return g

    # ------------------------------------------------------------------ decomposition
    def _decomposition_group(self) -> QGroupBox:
        g = _Group("Decomposition")
        self.k_spin = QSpinBox()
        self.k_spin.setRange(*vocabulary.K_RANGE)
        # Refit when the typing is done (Enter, leaving the field, an arrow), not on every
        # keystroke: typing 12 must not fit 1 component first.
        self.k_spin.setKeyboardTracking(False)
        self.k_spin.setToolTip(
            f"How many components to split the motion into, 1 to {MAX_COMPONENTS}"
            " (3 to 5 usually find the style; never more than the clips' motion holds)."
            " Where the suggested ones carry less than 80 % of the clips' difference, up to"
            " 3 more are tried and the fit that carries most is kept (the note says so)"
        )
        self.k_spin.valueChanged.connect(lambda k: self._guard(self.session.set_fit_params, n_components=k))
        self.variance_box = QCheckBox("by variance")
        self.variance_box.setToolTip(
            "Let the share of the motion decide how many components: the fewest that"
            " cover it (the greyed count is the number in use)"
        )
        self.variance_box.toggled.connect(self._variance_toggled)
        self.variance_spin = QDoubleSpinBox()
        self.variance_spin.setRange(50.0, 100.0)
        self.variance_spin.setDecimals(1)
        self.variance_spin.setSuffix(" %")
        self.variance_spin.setKeyboardTracking(False)
        self.variance_spin.setToolTip("Share of the motion the components must cover (95 % is usual)")
        self.variance_spin.valueChanged.connect(
            lambda v: self._guard(self.session.set_fit_params, variance=v / 100.0)
        )
        row = QHBoxLayout()
        row.addWidget(self.k_spin)
        row.addWidget(self.variance_box)
        row.addWidget(self.variance_spin)
        g.form.addRow("Components", row)
        self.representation_combo = QComboBox()
        for value, text in REPRESENTATIONS:
            self.representation_combo.addItem(text, value)
        self.representation_combo.setToolTip(
            "What is split into components: joint positions (best for most clips; bone lengths are"
            " restored after), joint rotations as quaternions, or Euler angles"
        )
        self.representation_combo.currentIndexChanged.connect(
            lambda i: self._guard(self.session.set_fit_params, representation=REPRESENTATIONS[i][0])
        )
        self.representation_combo.setSizeAdjustPolicy(
            QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon
        )
        self.representation_combo.setMinimumContentsLength(12)
        g.form.addRow("Representation", self.representation_combo)
        self.up_combo = QComboBox()
        for value, text in UP_AXES:
            self.up_combo.addItem(text, value)
        self.up_combo.setToolTip(
            "Which axis is up in the clips: auto finds each clip's from its body (a Z-up export of 3ds Max"
            " or Blender stands up as well); a clip B on another up axis than A's is turned onto A's"
        )
        self.up_combo.currentIndexChanged.connect(
            lambda i: self._guard(self.session.set_fit_params, up=UP_AXES[i][0])
        )
        self.up_combo.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.up_combo.setMinimumContentsLength(12)
        g.form.addRow("Up axis", self.up_combo)
        self.seed_spin = QSpinBox()
        self.seed_spin.setRange(*vocabulary.SEED_RANGE)
        self.seed_spin.setKeyboardTracking(False)
        self.seed_spin.setToolTip(
            "The starting guess of the split; the same number gives the same components"
        )
        self.seed_spin.valueChanged.connect(lambda s: self._guard(self.session.set_fit_params, seed=s))
        self.seed_button = QPushButton("Try another guess")
        self.seed_button.setToolTip("Rerun the decomposition from another initial guess (next seed)")
        self.seed_button.clicked.connect(lambda: self._guard(self.session.next_seed))
        row = QHBoxLayout()
        row.addWidget(self.seed_spin, 1)
        row.addWidget(self.seed_button)
        g.form.addRow("Seed", row)
        self.fit_label = QLabel()
        self.fit_label.setWordWrap(True)
        self.fit_label.setObjectName("Note")
        self.fit_label.setToolTip("The decomposition on screen: how much of the motion it covers, and notes")
        g.form.addRow(self.fit_label)
        return g

    def _variance_toggled(self, on: bool) -> None:
        if on:
            self._guard(
                self.session.set_fit_params, n_components=None, variance=self.variance_spin.value() / 100
            )
        else:
            self._guard(self.session.set_fit_params, n_components=self.k_spin.value(), variance=None)

    def set_busy(self, busy: bool) -> None:
        self._busy = busy
        self.show_decomposition()

    def show_fit(self) -> None:
        fit = self.session.state.fit
        by_variance = fit.n_components is None
        blocked(self.variance_box, self.variance_box.setChecked, by_variance)
        # By variance the greyed count is the one in use: the installed decomposition's
        # (show_decomposition sets it again when a new one lands).
        in_use = self.session.num_components if not self.session.fit_pending else 0
        blocked(self.k_spin, self.k_spin.setValue, fit.n_components or in_use or self.k_spin.value())
        self.k_spin.setEnabled(not by_variance)
        self.variance_spin.setEnabled(by_variance)
        blocked(self.variance_spin, self.variance_spin.setValue, 100.0 * (fit.variance or 0.95))
        index = [v for v, _ in REPRESENTATIONS].index(fit.representation)
        blocked(self.representation_combo, self.representation_combo.setCurrentIndex, index)
        self._show_up()
        blocked(self.seed_spin, self.seed_spin.setValue, fit.seed)

    def _show_up(self) -> None:
        """The up-axis choice, and with auto what was found (A's, and B's when it differs)."""
        s = self.session
        up = s.state.fit.up
        blocked(self.up_combo, self.up_combo.setCurrentIndex, [v for v, _ in UP_AXES].index(up))
        text = UP_AXES[0][1]
        if up == "auto" and s.has_clips:
            a, b = s.clip_up("a").upper(), s.clip_up("b").upper()
            text = f"auto: {a} up" if a == b else f"auto: A {a} up, B {b} up"
        self.up_combo.setItemText(0, text)

    def show_decomposition(self) -> None:
        s, d = self.session, self.session.decomposition
        if s.fit_pending:
            text = (
                "Decomposing\u2026 the components on screen stay until it is done"
                if self.progress.isVisible()
                else "Waiting for the decomposition"
            )
        elif d is None:
            text = "Open two clips to decompose them"
        else:
            text = f"{d.n_components_} components cover {100 * d.explained_variance_:.1f} % of the motion"
            # One iteration count: the note of a split that did not settle gives the limit.
            text += (
                f", found in {d.n_iter_} iterations."
                if d.converged_
                else "; the split did not settle (try another guess or fewer components)."
            )
            if d.notes_:
                text += "<br><i>" + "<br>".join(d.notes_) + "</i>"
            if s.state.fit.n_components is None:
                blocked(self.k_spin, self.k_spin.setValue, d.n_components_)
        self.fit_label.setText(text)
        self.show_components()
        self.show_scale()

    # ------------------------------------------------------------------ components
    def _components_group(self) -> QGroupBox:
        g = _Group("Style components")
        self.ticked_label = QLabel()
        self.ticked_label.setWordWrap(True)
        self.ticked_label.setToolTip("Tick components in their viewports; the ticked ones are transferred")
        g.form.addRow(self.ticked_label)
        row = QHBoxLayout()
        self.suggest_button = QPushButton("Tick suggested")
        self.suggest_button.setToolTip(
            "Tick the components marked \u2605, which tell the two clips apart most"
        )
        self.suggest_button.clicked.connect(self._tick_suggested)
        self.merge_button = QPushButton("Merge ticked")
        self.merge_button.setToolTip("Show the ticked components together in a new viewport")
        self.merge_button.clicked.connect(lambda: self._guard(self.session.merge_ticked))
        row.addWidget(self.suggest_button)
        row.addWidget(self.merge_button)
        g.form.addRow(row)
        return g

    def _tick_suggested(self) -> None:
        d = self.session.decomposition
        if d is not None:
            self._guard(self.session.set_ticked, d.suggested_)

    def show_components(self) -> None:
        s = self.session
        ready = s.decomposition is not None and not s.fit_pending
        ticked = s.ticked
        if not ready:
            self.ticked_label.setText("\u2014")
        elif ticked:
            names = ", ".join(str(i + 1) for i in ticked)
            self.ticked_label.setText(
                f"Transferring component{'s' if len(ticked) > 1 else ''} <b>{names}</b>"
            )
        else:
            self.ticked_label.setText("Nothing ticked: the results are the clips unchanged")
        self.suggest_button.setEnabled(ready)
        self.merge_button.setEnabled(ready and len(ticked) >= 2)

    # ------------------------------------------------------------------ transfer
    def _transfer_group(self) -> QGroupBox:
        g = _Group("Transfer")
        self.direction_combo = QComboBox()
        for value, text in DIRECTIONS:
            self.direction_combo.addItem(text, value)
        self.direction_combo.setToolTip(
            "Which clip receives the other's style; the result keeps its base's timing"
        )
        self.direction_combo.currentIndexChanged.connect(
            lambda i: self._guard(self.session.set_direction, DIRECTIONS[i][0])
        )
        g.form.addRow("Direction", self.direction_combo)
        self.warp_combo = QComboBox()
        self.warp_combo.setEditable(True)
        self.warp_combo.setInsertPolicy(QComboBox.InsertPolicy.NoInsert)
        self.warp_combo.setToolTip(
            "What the two clips are lined up on in time, step by step. "
            + AUTO_DOF_TIP
            + ". Or pick a joint's channel, grouped by body part; type to search."
        )
        self.warp_combo.setModel(QStandardItemModel(self.warp_combo))
        # The combos size to a few words, not their longest entry: the panel fits 1024 px.
        for combo in (self.warp_combo, self.direction_combo):
            combo.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
            combo.setMinimumContentsLength(12)
        self.warp_combo.activated.connect(lambda _i: self._warp_chosen())
        self.warp_combo.lineEdit().editingFinished.connect(self._warp_chosen)
        g.form.addRow("Warp DOF", self.warp_combo)
        g.form.addRow("Amount", self._amount_row())
        self.cutoff_spin = QDoubleSpinBox()
        self.cutoff_spin.setRange(0.0, MAX_CUTOFF_HZ)
        self.cutoff_spin.setSingleStep(0.5)
        self.cutoff_spin.setDecimals(1)
        self.cutoff_spin.setSuffix(" Hz")
        self.cutoff_spin.setSpecialValueText("off")
        self.cutoff_spin.setKeyboardTracking(False)
        self.cutoff_spin.setToolTip(
            "Smooths the transferred style: changes faster than this are removed"
            " (the jitter of the time warp); 0 = off"
        )
        self.cutoff_spin.valueChanged.connect(lambda v: self._guard(self.session.set_cutoff, v or None))
        self.feet_box = QCheckBox("Keep foot contacts")
        self.feet_box.setToolTip("Pin the base's planted feet so the result does not slide (yellow pins)")
        self.feet_box.toggled.connect(lambda on: self._guard(self.session.set_keep_feet, on))
        row = QHBoxLayout()
        row.addWidget(self.cutoff_spin)
        row.addWidget(self.feet_box)
        g.form.addRow("Low-pass", row)
        self.mask_combo = QComboBox()
        for value, text in MASKS:
            self.mask_combo.addItem(text, value)
        self.mask_combo.setToolTip(
            "Apply the style to the whole body, the upper or lower body, or chosen joints"
        )
        self.mask_combo.activated.connect(self._mask_chosen)
        g.form.addRow("Body", self.mask_combo)
        self.report_label = QLabel()
        self.report_label.setWordWrap(True)
        # At the top: while it is updating it keeps the height of the report it replaces.
        self.report_label.setAlignment(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop)
        self.report_label.setObjectName("Note")
        self.report_label.setToolTip("How the result compares with its base and the style clip")
        g.form.addRow(self.report_label)
        return g

    def _amount_row(self) -> QWidget:
        w = QWidget()
        row = QHBoxLayout(w)
        row.setContentsMargins(0, 0, 0, 0)
        self.amount_slider = JumpSlider(Qt.Orientation.Horizontal)
        self.amount_slider.setRange(*(int(round(v * _AMOUNT_STEPS)) for v in vocabulary.EDITOR_AMOUNT_RANGE))
        self.amount_slider.setTickPosition(QSlider.TickPosition.TicksBelow)
        self.amount_slider.setTickInterval(_AMOUNT_STEPS // 2)
        self.amount_slider.setToolTip(
            "How much style: 0 = the base unchanged, 1 = full transfer, above 1 exaggerates,"
            " below 0 moves away from the style"
        )
        self.amount_slider.valueChanged.connect(self._slider_moved)
        self.amount_slider.sliderReleased.connect(
            lambda: self._guard(self.session.set_amount, self.amount_slider.value() / _AMOUNT_STEPS)
        )
        self.amount_spin = QDoubleSpinBox()
        self.amount_spin.setRange(*vocabulary.EDITOR_AMOUNT_RANGE)
        self.amount_spin.setSingleStep(0.05)
        self.amount_spin.setDecimals(2)
        self.amount_spin.setKeyboardTracking(False)
        self.amount_spin.setToolTip("Amount of style, -1 to 2")
        self.amount_spin.valueChanged.connect(lambda v: self._guard(self.session.set_amount, v))
        row.addWidget(self.amount_slider, 1)
        row.addWidget(self.amount_spin)
        return w

    def _slider_moved(self, value: int) -> None:
        amount = value / _AMOUNT_STEPS
        if self.amount_slider.isSliderDown():
            self._guard(self.session.preview_amount, amount)  # one undo entry per drag
        else:
            self._guard(self.session.set_amount, amount)

    def _warp_chosen(self) -> None:
        text = self.warp_combo.currentText().strip()
        dof = self._dof_for(text)
        if dof != self.session.state.warp_dof:
            self._guard(self.session.set_warp_dof, dof)
            if self.session.state.warp_dof != dof:
                self.show_transfer()

    def _dof_for(self, text: str) -> str:
        """The DOF an entry of the chooser names: its item's, or a DOF name typed as is."""
        model = self.warp_combo.model()
        lowered = text.lower()
        for row in range(model.rowCount()):
            item = model.item(row)
            dof = item.data(Qt.ItemDataRole.UserRole)
            # The items are indented under their body part's heading: compare without it.
            if dof and (item.text().strip() == text or dof.lower() == lowered):
                return dof
        return text or "auto"

    def _fill_warp_dofs(self) -> None:
        """ "auto" explained, then every DOF both clips have, grouped by body part, readable."""
        model = QStandardItemModel(self.warp_combo)
        auto = QStandardItem(AUTO_DOF_TEXT)
        auto.setData("auto", Qt.ItemDataRole.UserRole)
        auto.setToolTip(AUTO_DOF_TIP)
        model.appendRow(auto)
        groups: dict[str, list[tuple[str, str]]] = {}
        for dof in self.session.warp_dof_names():
            group, text = readable_dof(dof)
            groups.setdefault(group, []).append((text, dof))
        header_font = QFont(self.font())
        header_font.setBold(True)
        for group in sorted(groups, key=lambda g: DOF_GROUPS.index(g) if g in DOF_GROUPS else 99):
            header = QStandardItem(group)
            header.setFlags(Qt.ItemFlag.NoItemFlags)  # a heading, not a choice
            header.setFont(header_font)
            model.appendRow(header)
            for text, dof in groups[group]:
                item = QStandardItem(f"   {text}  ({dof})")
                item.setData(dof, Qt.ItemDataRole.UserRole)
                item.setToolTip(dof)
                model.appendRow(item)
        self.warp_combo.setModel(model)
        names = [
            model.item(r).text()
            for r in range(model.rowCount())
            if model.item(r).data(Qt.ItemDataRole.UserRole)
        ]
        completer = QCompleter(names, self.warp_combo)
        completer.setCaseSensitivity(Qt.CaseSensitivity.CaseInsensitive)
        completer.setFilterMode(Qt.MatchFlag.MatchContains)
        self.warp_combo.setCompleter(completer)

    def _show_warp_dof(self, dof: str) -> None:
        index = self.warp_combo.findData(dof, Qt.ItemDataRole.UserRole)
        if index >= 0:
            blocked(self.warp_combo, self.warp_combo.setCurrentIndex, index)
            text = self.warp_combo.itemText(index).strip()
        else:
            text = dof
        blocked(self.warp_combo, self.warp_combo.setEditText, text)
        self.warp_combo.lineEdit().setCursorPosition(0)  # the start of the name shows, not its end

    def _mask_chosen(self, index: int) -> None:
        value = MASKS[index][0]
        if value == "joints":
            self._pick_joints()
        else:
            self._guard(self.session.set_mask, [value] if value else None)

    def _pick_joints(self) -> None:
        motion = self.session.motion("a")
        if motion is None:
            return
        current = self.session.state.mask or ()
        dialog = JointPicker(motion.skeleton.names, current, self)
        dialog.accepted.connect(lambda: self._guard(self.session.set_mask, dialog.chosen()))
        dialog.rejected.connect(self.show_transfer)
        dialog.open()
        self.joint_picker = dialog

    def show_amount(self, amount: float) -> None:
        blocked(self.amount_slider, self.amount_slider.setValue, int(round(amount * _AMOUNT_STEPS)))
        blocked(self.amount_spin, self.amount_spin.setValue, amount)

    def show_clips(self) -> None:
        for clip, label in self.clip_labels.items():
            path = self.session.state.path_a if clip == "a" else self.session.state.path_b
            label.show_name(css(PALETTE.a if clip == "a" else PALETTE.b), Path(path).name if path else None)
            label.setToolTip(path or "No clip open")
        self.show_clip_c()
        ready = self.session.has_clips
        for w in (self.swap_button, self.save_button, self.mapping_button):
            w.setEnabled(ready)
        self.warp_combo.blockSignals(True)
        self._fill_warp_dofs()
        self.warp_combo.blockSignals(False)
        self.show_transfer()

    def show_clip_c(self) -> None:
        path = self.session.state.path_c
        self.clip_c_label.show_name(css(PALETTE.result), Path(path).name if path else None)
        self.clip_c_label.setToolTip(
            f"Clip C: {path}. It gets the change from clip A to clip B"
            if path
            else "Drop a BVH clip on clip A's skeleton here (a run) to give it the change"
            " from clip A to clip B"
        )
        self.clip_c_button.setEnabled(self.session.has_clips)
        self.clear_c_button.setEnabled(path is not None)

    def show_transfer(self) -> None:
        st = self.session.state
        index = [v for v, _ in DIRECTIONS].index(st.direction)
        blocked(self.direction_combo, self.direction_combo.setCurrentIndex, index)
        # B on another skeleton: its side of the transfer is B's copy on A's skeleton.
        on_a = self.session.retargeted is not None
        self.direction_combo.setItemText(1, "B (on A's rig) gets A's style" if on_a else DIRECTIONS[1][1])
        self.direction_combo.setItemData(
            1,
            "Clip B put onto A's skeleton, with A's style: the result is on A's skeleton" if on_a else None,
            Qt.ItemDataRole.ToolTipRole,
        )
        self._show_warp_dof(st.warp_dof)
        blocked(self.cutoff_spin, self.cutoff_spin.setValue, st.cutoff_hz or 0.0)
        blocked(self.feet_box, self.feet_box.setChecked, st.keep_feet)
        if st.mask is None:
            mask_index = 0
        elif st.mask in (("upper",), ("lower",)):
            mask_index = 1 if st.mask == ("upper",) else 2
        else:
            mask_index = 3
        blocked(self.mask_combo, self.mask_combo.setCurrentIndex, mask_index)
        tip = "Joints: " + ", ".join(st.mask) if mask_index == 3 else MASKS[mask_index][1]
        self.mask_combo.setToolTip(
            f"{tip}. Apply the style to the whole body, the upper or lower body, or chosen joints"
        )

    def show_report(self, text: str) -> None:
        """The quality report of the results on screen (rich text; "" for none)."""
        self.report_label.setMinimumHeight(0)
        self.report_label.setText(text)

    def show_report_updating(self) -> None:
        """The report on screen is of settings the user has left: say so until the new one
        lands, keeping the panel's height (the controls below do not jump on every move)."""
        self.report_label.setMinimumHeight(self.report_label.height() if self.report_label.text() else 0)
        self.report_label.setText(f"<i>{REPORT_UPDATING}</i>")

    def show_exports(self, results: list[tuple[str, str]], ready: bool = True) -> None:
        """The results Export BVH can write (name, title), and whether they are up to date."""
        current = self.export_choice.currentData()
        if [
            (self.export_choice.itemData(i), self.export_choice.itemText(i))
            for i in range(self.export_choice.count())
        ] != results:
            self.export_choice.blockSignals(True)
            self.export_choice.clear()
            for name, title in results:
                self.export_choice.addItem(title, name)
            index = self.export_choice.findData(current)
            self.export_choice.setCurrentIndex(max(index, 0))
            self.export_choice.blockSignals(False)
        has = self.session.has_clips and bool(results)
        for w in (self.export_button, self.export_all_button, self.export_choice):
            w.setEnabled(has and ready)

    # ------------------------------------------------------------------ scale
    def _scale_group(self) -> QGroupBox:
        g = _Group("Scale a component within its clip")
        row = QHBoxLayout()
        self.scale_component = QComboBox()
        self.scale_component.setToolTip("The component to scale")
        self.scale_clip = QComboBox()
        self.scale_clip.addItem("in A", "a")
        self.scale_clip.addItem("in B", "b")
        self.scale_clip.setToolTip(
            "The clip whose own component is scaled; the result appears as a new viewport"
        )
        self.scale_spin = QDoubleSpinBox()
        self.scale_spin.setRange(*vocabulary.EDITOR_SCALE_RANGE)
        self.scale_spin.setSingleStep(0.1)
        self.scale_spin.setDecimals(2)
        self.scale_spin.setPrefix("\u00d7 ")
        self.scale_spin.setKeyboardTracking(False)
        self.scale_spin.setKeyboardTracking(False)
        self.scale_spin.setToolTip("1 = unchanged, 0 = the component removed, 2 = doubled")
        self.scale_spin.valueChanged.connect(self._scale_changed)
        self.scale_component.currentIndexChanged.connect(lambda _i: self.show_scale())
        self.scale_clip.currentIndexChanged.connect(lambda _i: self.show_scale())
        for w in (self.scale_component, self.scale_clip, self.scale_spin):
            row.addWidget(w)
        g.form.addRow(row)
        self.scale_label = QLabel()
        self.scale_label.setObjectName("Note")
        self.scale_label.setWordWrap(True)
        g.form.addRow(self.scale_label)
        return g

    def _scale_changed(self, factor: float) -> None:
        i = self.scale_component.currentIndex()
        if i >= 0:
            self._guard(self.session.set_scale, self.scale_clip.currentData(), i, factor)

    def show_scale(self) -> None:
        s = self.session
        k = 0 if s.fit_pending else s.num_components
        if self.scale_component.count() != k:
            self.scale_component.blockSignals(True)
            self.scale_component.clear()
            self.scale_component.addItems([f"Component {i + 1}" for i in range(k)])
            self.scale_component.blockSignals(False)
        for w in (self.scale_component, self.scale_clip, self.scale_spin):
            w.setEnabled(k > 0)
        factor = s.scales.get((self.scale_clip.currentData(), self.scale_component.currentIndex()), 1.0)
        blocked(self.scale_spin, self.scale_spin.setValue, factor)
        active = [f"{i + 1} in {c.upper()} \u00d7{f:g}" for (c, i), f in sorted(s.scales.items())]
        self.scale_label.setText("Scaled: " + ", ".join(active) if active else "No component scaled")

    def show_all(self) -> None:
        self.show_fit()
        self.show_clips()
        self.show_amount(self.session.state.amount)
        self.show_decomposition()
        self.show_mapping()


class JointPicker(QDialog):
    """Tick the joints whose subtrees receive the style."""

    def __init__(self, names: list[str], chosen: tuple[str, ...], parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Joints that get the style")
        layout = QVBoxLayout(self)
        layout.addWidget(QLabel("Each ticked joint's whole subtree gets the style:"))
        self.list = QListWidget(self)
        for name in names:
            item = QListWidgetItem(name, self.list)
            item.setFlags(item.flags() | Qt.ItemFlag.ItemIsUserCheckable)
            item.setCheckState(Qt.CheckState.Checked if name in chosen else Qt.CheckState.Unchecked)
        layout.addWidget(self.list)
        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout.addWidget(buttons)

    def chosen(self) -> list[str]:
        items = (self.list.item(i) for i in range(self.list.count()))
        return [it.text() for it in items if it.checkState() == Qt.CheckState.Checked]
