"""The check: a real editor process, edited, autosaved, killed with SIGKILL, restarted, recovered.

The editor runs as ``stylecomp gui`` does, started by ``tests/editor_launcher.py``, under the
test's X display with a state folder of the test's own (``STYLECOMP_STATE_DIR``) and a settings
folder of its own (``XDG_CONFIG_HOME``), so the user's files are never touched. Each run is
driven by a small script the launcher runs once its window is up: the first changes k,
ticks components, merges them, sets the direction and the amount through the widgets, and
writes down the state and the results it shows; the test waits for the autosave to hold
that state and kills the process. The second start offers the autosave; its script presses
Restore, waits for the refit and writes down what it shows; then it quits cleanly, which
must leave no autosave behind.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import app_support  # noqa: F401 - a display for the editor processes (an Xvfb when none exists)
import numpy as np
from paths import PROJECT

EDIT = """
import json
import numpy as np
from pathlib import Path

out = Path({out!r})
w = window
w.wait_for_fit()  # the bundled walk and sneak
c = w.controls
c.k_spin.setValue(4)
w.wait_for_fit()
for key, tile in w.grid.tiles.items():
    if key.kind == "component":
        tile.check.setChecked(key.ident in (0, 2))
c.merge_button.click()
c.direction_combo.setCurrentIndex(2)  # both directions
c.amount_spin.setValue(0.65)
w.session.set_frame(33)
w.wait_for_fit()
s = w.session
np.savez(out / "before.npz", **{{n: s.result_points(n) for n in s.result_names()}})
(out / "before.json").write_text(json.dumps({{
    "k": s.num_components, "ticked": list(s.ticked), "merges": [list(m) for m in s.state.merges],
    "direction": s.state.direction, "amount": s.state.amount, "frame": s.frame, "errors": w.errors,
}}))
"""

RECOVER = """
import json
import numpy as np
from pathlib import Path
from PySide6.QtWidgets import QMessageBox

out = Path({out!r})
w = window
saver = w.autosave
assert saver.box is not None and saver.box.isVisible(), "no recovery offered"
offer = saver.box.text()
saver.buttons["restore"].click()
w.wait_for_fit()
s = w.session
np.savez(out / "after.npz", **{{n: s.result_points(n) for n in s.result_names()}})
shown = {{n: w.grid.tiles[k].view._clip.tolist() for k in w.grid.tiles if k.kind == "result" for n in [k.ident]}}
(out / "after.json").write_text(json.dumps({{
    "k": s.num_components, "ticked": list(s.ticked), "merges": [list(m) for m in s.state.merges],
    "direction": s.state.direction, "amount": s.state.amount, "frame": s.frame, "errors": w.errors,
    "offer": offer, "modified": s.modified, "title": w.windowTitle(),
    "amount_spin": w.controls.amount_spin.value(),
    "merge_tiles": [list(k.ident) for k in w.grid.tiles if k.kind == "merge"],
    "state_files": sorted(p.name for p in saver.store.folder.iterdir()),
}}))
np.savez(out / "shown.npz", **{{n: np.asarray(v) for n, v in shown.items()}})
w.ask_save = lambda: QMessageBox.StandardButton.Discard
w.close()  # a clean quit
"""


def editor(tmp_path: Path, name: str, script: str) -> subprocess.Popen:
    """The editor (as ``stylecomp gui`` starts it) running ``script`` once its window is up."""
    path = tmp_path / f"{name}.py"
    path.write_text(script.format(out=str(tmp_path)))
    env = dict(
        os.environ,
        STYLECOMP_STATE_DIR=str(tmp_path / "state"),
        XDG_CONFIG_HOME=str(tmp_path / "config"),
        QT_QPA_PLATFORM="xcb",
    )
    return subprocess.Popen(
        [sys.executable, str(PROJECT / "tests" / "editor_launcher.py"), str(path)],
        cwd=PROJECT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def wait_for(condition, proc: subprocess.Popen, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if proc.poll() is not None:
            raise AssertionError(
                f"the editor exited ({proc.returncode}) before {what}:\n{proc.stdout.read()}"
            )
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"no {what} after {timeout} s:\n{proc.stdout.read()}")
        time.sleep(0.05)


def autosave_holds(folder: Path, expected: dict) -> bool:
    for path in folder.glob("session-*.stylecomp"):
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if (
            data["decomposition"]["n_components"] == expected["k"]
            and data["ticked"] == expected["ticked"]
            and data["merges"] == expected["merges"]
            and data["transfer"]["amount"] == expected["amount"]
            and data["transfer"]["direction"] == expected["direction"]
        ):
            return True
    return False


def test_an_editor_killed_with_sigkill_comes_back_with_the_same_session_and_result(tmp_path):
    first = editor(tmp_path, "edit", EDIT)
    try:
        wait_for(lambda: (tmp_path / "before.json").exists(), first, 40, "the edits")
        expected = json.loads((tmp_path / "before.json").read_text())
        assert expected["k"] == 4 and expected["merges"] == [[0, 2]] and not expected["errors"]
        wait_for(lambda: autosave_holds(tmp_path / "state", expected), first, 15, "autosave of the edits")
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(10)
        first.stdout.close()
    assert first.returncode == -signal.SIGKILL

    second = editor(tmp_path, "recover", RECOVER)
    try:
        output, _ = second.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        second.kill()
        output, _ = second.communicate()
        raise AssertionError(f"the restarted editor did not finish:\n{output}") from None
    assert second.returncode == 0, output
    after = json.loads((tmp_path / "after.json").read_text())
    for key in ("k", "ticked", "merges", "direction", "amount", "frame"):
        assert after[key] == expected[key], key
    assert "did not quit cleanly" in after["offer"] and "walk.bvh + sneak.bvh" in after["offer"]
    assert after["modified"] and after["amount_spin"] == 0.65 and after["merge_tiles"] == [[0, 2]]
    assert not after["errors"]
    # While it ran: its own autosave and lock, the dead editor's files gone.
    assert len(after["state_files"]) == 2 and str(second.pid) in after["state_files"][0]
    assert list((tmp_path / "state").iterdir()) == []  # the clean quit left nothing behind
    before, restored, shown = (np.load(tmp_path / f"{n}.npz") for n in ("before", "after", "shown"))
    assert sorted(restored.files) == sorted(before.files) == ["a_gets_b", "b_gets_a"]
    for name in before.files:
        np.testing.assert_allclose(restored[name], before[name], atol=1e-6)
        np.testing.assert_allclose(shown[name], before[name], atol=1e-4)  # and the viewports show it
