"""The editing session: the editor's model without Qt, its project files and its autosave.

This layer sits above the engine (:mod:`stylecomp.core`) and the formats
(:mod:`stylecomp.io`) and below the editor (:mod:`stylecomp.app`) and the commands: a
script, a test or the editor drive the same :class:`EditSession`.

Modules
-------
state
    :class:`EditState` and :class:`FitParams`: everything an edit changes, immutable.
model
    :class:`EditSession`: the clips, the fit, the results, undo and redo, events.
project
    The ``.stylecomp`` project format.
autosave
    One autosave per running editor, and the recovery of editors that did not quit cleanly.
"""

from __future__ import annotations

from .model import APPLY, ClipFile, ClipIO, EditSession, Events, FitRequest
from .project import PROJECT_FORMAT, PROJECT_SUFFIX, PROJECT_VERSION
from .state import MASK_PRESETS, TRANSFERS, Clip, EditState, FitParams, ResultName, SessionDirection

__all__ = [
    "APPLY",
    "MASK_PRESETS",
    "PROJECT_FORMAT",
    "PROJECT_SUFFIX",
    "PROJECT_VERSION",
    "TRANSFERS",
    "Clip",
    "ClipFile",
    "ClipIO",
    "EditSession",
    "EditState",
    "Events",
    "FitParams",
    "FitRequest",
    "ResultName",
    "SessionDirection",
]
