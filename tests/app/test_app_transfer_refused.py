"""A transfer setting whose result cannot be built is refused, with the previous settings back.

A warp DOF that never moves in the base (the bundled walk's neck is held still) cannot align
the clips: the transfer fails in the worker. The tiles, the controls and an export must then
show the settings of the result on screen, not a chosen DOF whose result never comes (the
result tile said "updating..." and Export refused "being recomputed" for good). Through the
real widgets (pytest-qt, Xvfb); see ``app_support``.
"""

from __future__ import annotations

from app_support import xcb  # noqa: F401
from PySide6.QtCore import Qt
from PySide6.QtTest import QTest

from stylecomp.app.presenter import ViewKey

STILL = "Neck.Xrotation"  # held still in the bundled walk


def choose_dof(window, dof) -> None:
    """Pick ``dof`` in the Warp DOF list as a user does: open the list, go to it, Enter."""
    combo = window.controls.warp_combo
    index = combo.findData(dof, Qt.ItemDataRole.UserRole)
    assert index >= 0, dof
    combo.showPopup()
    combo.view().setCurrentIndex(combo.model().index(index, 0))
    QTest.keyClick(combo.view(), Qt.Key.Key_Return)


def test_picking_a_dof_from_the_list_chooses_it(window):
    """The items are indented under their body part: picking one chose its indented text,
    which no DOF is named, and was refused ("no degree of freedom '   left hip: ...'")."""
    choose_dof(window, "LeftUpLeg.Xrotation")
    assert not window.errors and window.session.state.warp_dof == "LeftUpLeg.Xrotation"
    assert window.controls.warp_combo.currentText().strip() == "left hip: rotate X  (LeftUpLeg.Xrotation)"
    window.wait_for_fit()
    assert window.session.live("a_gets_b").settings.warp_dof == "LeftUpLeg.Xrotation"


def test_a_warp_dof_that_never_moves_is_refused_and_the_previous_one_is_back(window, tmp_path):
    s, c = window.session, window.controls
    before, shown = s.state, window.grid.tiles[ViewKey("result", "a_gets_b")].view._clip.copy()
    choose_dof(window, STILL)
    assert s.state.warp_dof == STILL and not window.errors  # chosen; its transfer is built in the worker
    window.wait_for_fit()
    message = window.errors[-1]
    assert message.startswith(f"The transfer failed: warp DOF '{STILL}' does not move in the base clip")
    assert message.endswith("The previous settings are back.") and "\n" not in message
    assert s.state == before and not s.can_redo
    assert c.warp_combo.currentData(Qt.ItemDataRole.UserRole) == before.warp_dof
    tile = window.grid.tiles[ViewKey("result", "a_gets_b")]
    assert "updating" not in tile.stats.text() and (tile.view._clip == shown).all()
    assert window.results_up_to_date() and c.export_button.isEnabled()
    assert window.export("a_gets_b", tmp_path / "x.bvh", wait=True)
    window.controls.amount_spin.setValue(0.5)  # and the editor goes on
    window.wait_for_fit()
    assert s.state.amount == 0.5 and len(window.errors) == 1
