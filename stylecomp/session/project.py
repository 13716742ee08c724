"""The ``.stylecomp`` project format: a JSON document of one :class:`EditState`.

Clip paths are stored relative to the project file where possible (and absolute as a
fallback), bundled samples by name, so a project travels with its clips and opens in an
installed stylecomp on another machine. Autosaves (:mod:`stylecomp.session.autosave`) are
project documents with an ``"autosave"`` entry added.
"""

from __future__ import annotations

import os
from dataclasses import asdict
from pathlib import Path
from typing import Any, get_args

from stylecomp import samples
from stylecomp.core.errors import StylecompError, printable

from .schema import PROJECT_FORMAT, PROJECT_VERSION, SessionError, load_document  # noqa: F401
from .state import EditState, FitParams, SessionDirection

PROJECT_SUFFIX = ".stylecomp"


def project_dict(state: EditState, folder: Path, frame: int) -> dict:
    """The project document of ``state`` for a file in ``folder``, at timeline ``frame``."""
    s = state
    clips = {"a": clip_ref(s.path_a, folder), "b": clip_ref(s.path_b, folder)}
    if s.path_c is not None:  # only when set: a project without it reads as before
        clips["c"] = clip_ref(s.path_c, folder)
    return {
        "format": PROJECT_FORMAT,
        "version": PROJECT_VERSION,
        "clips": clips,
        "decomposition": asdict(s.fit),
        "ticked": None if s.ticked is None else list(s.ticked),
        "merges": [list(m) for m in s.merges],
        "transfer": {
            "warp_dof": s.warp_dof,
            "direction": s.direction,
            "amount": s.amount,
            "cutoff_hz": s.cutoff_hz,
            "keep_feet": s.keep_feet,
            "mask": None if s.mask is None else list(s.mask),
        },
        "scales": [{"clip": c, "component": i, "factor": f} for c, i, f in s.scales],
        "joint_map": {a: b for a, b in s.joint_map},
        "frame": frame,
    }


def clip_ref(path: str | None, folder: Path) -> dict | None:
    """How a project file names a clip: a bundled sample by name, else a relative path."""
    if path is None:
        return None
    for name in samples.SAMPLES:
        if Path(samples.sample_path(name)).resolve() == Path(path):
            return {"sample": name}
    try:
        relative = os.path.relpath(path, folder)
    except ValueError:  # another drive on Windows: no relative path exists
        relative = path
    return {"path": Path(relative).as_posix(), "absolute": path}


def read_project(path: Path) -> dict:
    """The validated document of a project file (see :mod:`stylecomp.session.schema`); what
    was clamped to the editor's ranges is said in its ``"notes"`` entry (not written back)."""
    data, notes = load_document(path)
    data["notes"] = notes
    return data


def resolve_clip(ref: Any, folder: Path, where: str) -> str | None:
    if ref is None:
        return None
    if not isinstance(ref, dict):
        raise StylecompError(f'{where}: a clip must be an object with "path" or "sample"')
    if "sample" in ref:
        if ref["sample"] not in samples.SAMPLES:
            raise StylecompError(f"{where}: no bundled sample {ref['sample']!r}")
        return str(Path(samples.sample_path(ref["sample"])).resolve())
    candidates = [
        folder / ref[k] if k == "path" else Path(ref[k]) for k in ("path", "absolute") if ref.get(k)
    ]
    for candidate in candidates:
        if candidate.is_file():
            return str(candidate.resolve())
    shown = printable(str(ref.get("path") or ref.get("absolute")))
    raise StylecompError(f"{where}: clip {shown!r} not found next to the session or at its old place")


def state_from_project(data: dict, path: Path) -> EditState:
    """Build and validate the state a project file describes; errors name the file and key."""
    folder = path.resolve().parent
    clips = data.get("clips") or {}
    transfer = data.get("transfer") or {}
    try:
        fit = FitParams(**data.get("decomposition", {}))
        state = EditState(
            path_a=resolve_clip(clips.get("a"), folder, f"{path}: clips.a"),
            path_b=resolve_clip(clips.get("b"), folder, f"{path}: clips.b"),
            fit=fit,
            ticked=None if data.get("ticked") is None else tuple(int(i) for i in data["ticked"]),
            merges=tuple(tuple(sorted(int(i) for i in m)) for m in data.get("merges", [])),
            warp_dof=str(transfer.get("warp_dof", "auto")),
            direction=transfer.get("direction", "a_gets_b"),
            amount=float(transfer.get("amount", 1.0)),
            cutoff_hz=None if transfer.get("cutoff_hz") is None else float(transfer["cutoff_hz"]),
            keep_feet=bool(transfer.get("keep_feet", True)),
            mask=None if transfer.get("mask") is None else tuple(str(m) for m in transfer["mask"]),
            scales=tuple(
                sorted((s["clip"], int(s["component"]), float(s["factor"])) for s in data.get("scales", []))
            ),
            joint_map=tuple(
                sorted(
                    (str(a), None if b is None else str(b)) for a, b in (data.get("joint_map") or {}).items()
                )
            ),
            path_c=resolve_clip(clips.get("c"), folder, f"{path}: clips.c"),
        )
    except StylecompError as exc:
        if str(exc).startswith(str(path)):
            raise
        raise StylecompError(f"{path}: {exc}") from None
    except (TypeError, ValueError, KeyError) as exc:
        raise StylecompError(f"{path}: malformed session ({exc})") from None
    if state.direction not in get_args(SessionDirection):
        raise StylecompError(
            f"{path}: transfer.direction {state.direction!r} is not one of {get_args(SessionDirection)}"
        )
    return state
