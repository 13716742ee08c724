"""The one schema of ``.stylecomp`` project files and autosaves, and its validator.

Files the editor reads by itself (an autosave at start-up, a session named on the command
line) may be damaged or crafted. :func:`load_document` reads one and checks all of it before
anything reaches the session or the widgets: a regular file of at most
:data:`MAX_DOCUMENT_BYTES`, UTF-8 JSON without ``NaN``/``Infinity``, nesting at most
:data:`MAX_DEPTH` deep, every entry of the right type, every number finite and within the
range the controls and the command line share (:mod:`stylecomp.core.vocabulary`), component
indices within the decomposition's k. What fails is a :class:`SessionError` naming the file
and the entry. Values a user could have typed but the editor cannot show (an amount of 5
on a slider of -1 to 2) are clamped to the controls' range, and each clamp is said in a note.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, get_args

from stylecomp import samples
from stylecomp.core import vocabulary
from stylecomp.core.decompose import GROW
from stylecomp.core.errors import StylecompError, excerpt
from stylecomp.core.features import Representation
from stylecomp.io.files import read_input

from .state import SessionDirection

PROJECT_FORMAT = "stylecomp-session"
PROJECT_VERSION = 1
# A real project is a few kilobytes; a megabyte leaves room for long masks and paths.
MAX_DOCUMENT_BYTES = 1 << 20
# The format nests three levels deep (document, "scales", one scale): 8 is generous.
MAX_DEPTH = 8
MAX_PATH = 4096
MAX_LIST = 1000
# A time in seconds since 1970 before the year 5000: later is no time a file was written.
MAX_TIME = 95_617_584_000.0


class SessionError(StylecompError):
    """A project file or autosave that fails the schema; the text names the file and entry."""


def load_document(path: str | Path, autosave: bool = False) -> tuple[dict, list[str]]:
    """Read and validate a project file (or an autosave): ``(document, notes)``.

    The document is the file's JSON with out-of-range values clamped; ``notes`` says what
    was clamped, one sentence each.

    Raises
    ------
    SessionError
        Naming ``path`` and what is wrong; nothing of the file is used.
    OSError
        When the file cannot be opened.
    """
    path = Path(path)
    data = read_input(path, MAX_DOCUMENT_BYTES, "session file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise SessionError(f"{path}: not a stylecomp session (not UTF-8 text)") from None
    try:
        document = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise SessionError(f"{path}: line {exc.lineno}: not a stylecomp session ({exc.msg})") from None
    except RecursionError:
        raise SessionError(
            f"{path}: not a stylecomp session (nested deeper than {MAX_DEPTH} levels)"
        ) from None
    except ValueError as exc:  # NaN, Infinity
        raise SessionError(f"{path}: not a stylecomp session ({exc})") from None
    notes: list[str] = []
    validate(document, str(path), notes, autosave=autosave)
    return document, notes


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number a session holds")


def _depth(value: Any) -> int:
    """Nesting depth, without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        deepest = max(deepest, depth)
        if depth > MAX_DEPTH:
            return depth
        if isinstance(item, dict):
            stack += [(v, depth + 1) for v in item.values()]
        elif isinstance(item, list):
            stack += [(v, depth + 1) for v in item]
    return deepest


class _Check:
    """Type and range checks that name the file and the entry."""

    def __init__(self, where: str, notes: list[str]) -> None:
        self.where, self.notes = where, notes

    def fail(self, key: str, why: str) -> SessionError:
        return SessionError(f"{self.where}: {key} {why}")

    def object(
        self, value: Any, key: str, allowed: tuple[str, ...] | None = None, optional: bool = True
    ) -> dict:
        if value is None and optional:
            return {}
        if not isinstance(value, dict):
            raise self.fail(key, f"must be an object, not {_kind(value)}")
        if allowed is not None:
            unknown = [k for k in value if k not in allowed]
            if unknown:
                raise self.fail(key, f"has an unknown entry {excerpt(unknown[0])!r}")
        return value

    def list(self, value: Any, key: str) -> list:
        if not isinstance(value, list):
            raise self.fail(key, f"must be a list, not {_kind(value)}")
        if len(value) > MAX_LIST:
            raise self.fail(key, f"has {len(value):,} entries; at most {MAX_LIST:,}")
        return value

    def integer(self, value: Any, key: str, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be a whole number, not {_kind(value)}")
        if not low <= value <= high:
            raise self.fail(key, f"is {_short(value)}; it must lie between {low} and {high}")
        return value

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, not {_kind(value)}")
        value = float(value) if abs(value) < 1e308 else math.inf
        if not math.isfinite(value):
            raise self.fail(key, "must be a finite number")
        return value

    def within(self, value: Any, key: str, bounds: tuple[float, float]) -> float:
        value = self.number(value, key)
        if not bounds[0] <= value <= bounds[1]:
            raise self.fail(key, f"is {value:g}; it must lie between {bounds[0]:g} and {bounds[1]:g}")
        return value

    def clamped(self, value: Any, key: str, bounds: tuple[float, float], what: str) -> float:
        value = self.number(value, key)
        clamped = min(max(value, bounds[0]), bounds[1])
        if clamped != value:
            self.notes.append(
                f"{self.where}: {key} {value:g} is outside the editor's {what} range "
                f"({bounds[0]:g} to {bounds[1]:g}); it is now {clamped:g}"
            )
        return clamped

    def string(self, value: Any, key: str, limit: int = vocabulary.MAX_NAME) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be text, not {_kind(value)}")
        if len(value) > limit:
            raise self.fail(key, f"is {len(value):,} characters long; at most {limit:,}")
        if "\0" in value:
            raise self.fail(key, "holds a NUL character")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"must be true or false, not {_kind(value)}")
        return value


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    return {
        bool: "true/false",
        int: "a number",
        float: "a number",
        str: "text",
        list: "a list",
        dict: "an object",
    }.get(type(value), type(value).__name__)


def _short(value: Any) -> str:
    text = str(value)
    return text if len(text) <= 24 else text[:12] + "..." + f" ({len(text)} digits)"


_TOP = (
    "format",
    "version",
    "clips",
    "decomposition",
    "ticked",
    "merges",
    "transfer",
    "scales",
    "frame",
    "autosave",
    "joint_map",
)


def validate(document: Any, where: str, notes: list[str], autosave: bool = False) -> None:
    """Check a parsed document against the schema, clamping in place (see module docstring)."""
    if _depth(document) > MAX_DEPTH:
        raise SessionError(f"{where}: not a stylecomp session (nested deeper than {MAX_DEPTH} levels)")
    if not isinstance(document, dict) or document.get("format") != PROJECT_FORMAT:
        raise SessionError(f'{where}: not a stylecomp session (no "format": "{PROJECT_FORMAT}")')
    c = _Check(where, notes)
    version = document.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise c.fail("version", f"must be a whole number from 1, not {_short(version)}")
    if version > PROJECT_VERSION:
        raise SessionError(f"{where}: session version {version} is newer than this stylecomp")
    c.object(document, "the document", _TOP)
    clips = c.object(document.get("clips"), "clips", ("a", "b", "c"))  # c: the optional "apply to" clip
    for key in ("a", "b", "c"):
        _clip(c, clips.get(key), f"clips.{key}")
    fit = c.object(
        document.get("decomposition"),
        "decomposition",
        ("n_components", "variance", "representation", "seed", "up"),
    )
    k_max = vocabulary.K_RANGE[1]
    if fit.get("n_components") is not None:
        k = c.integer(fit["n_components"], "decomposition.n_components", *vocabulary.K_RANGE)
        # A fit may grow k by up to GROW components (StyleDecomposition's ``grow``).
        k_max = min(k + GROW, vocabulary.K_RANGE[1])
    if fit.get("variance") is not None:
        c.within(fit["variance"], "decomposition.variance", vocabulary.EDITOR_VARIANCE_RANGE)
    elif "n_components" in fit and fit["n_components"] is None:
        raise c.fail("decomposition", "needs n_components or variance")
    if "representation" in fit and fit["representation"] not in get_args(Representation):
        shown = excerpt(str(fit["representation"]))
        raise c.fail(
            "decomposition.representation",
            f"is {shown!r}; it must be one of {', '.join(get_args(Representation))}",
        )
    if "seed" in fit:
        c.integer(fit["seed"], "decomposition.seed", *vocabulary.SEED_RANGE)
    if "up" in fit and fit["up"] not in vocabulary.UP_CHOICES:
        shown = excerpt(fit["up"]) if isinstance(fit["up"], str) else _kind(fit["up"])
        raise c.fail(
            "decomposition.up", f"is {shown!r}; it must be one of {', '.join(vocabulary.UP_CHOICES)}"
        )
    if document.get("ticked") is not None:
        for i, index in enumerate(c.list(document["ticked"], "ticked")):
            _component(c, index, f"ticked[{i}]", k_max)
    for i, merge in enumerate(c.list(document.get("merges", []), "merges")):
        members = c.list(merge, f"merges[{i}]")
        for j, index in enumerate(members):
            _component(c, index, f"merges[{i}][{j}]", k_max)
        if len(set(members)) < 2:
            raise c.fail(f"merges[{i}]", "must name two or more different components")
    transfer = c.object(
        document.get("transfer"),
        "transfer",
        ("warp_dof", "direction", "amount", "cutoff_hz", "keep_feet", "mask"),
    )
    if "warp_dof" in transfer:
        c.string(transfer["warp_dof"], "transfer.warp_dof")
    if "direction" in transfer and transfer["direction"] not in get_args(SessionDirection):
        shown = (
            excerpt(transfer["direction"])
            if isinstance(transfer["direction"], str)
            else _kind(transfer["direction"])
        )
        raise c.fail(
            "transfer.direction", f"is {shown!r}; it must be one of {', '.join(get_args(SessionDirection))}"
        )
    if "amount" in transfer:
        transfer["amount"] = c.clamped(
            transfer["amount"], "transfer.amount", vocabulary.EDITOR_AMOUNT_RANGE, "amount"
        )
    if transfer.get("cutoff_hz") is not None:
        cutoff = c.number(transfer["cutoff_hz"], "transfer.cutoff_hz")
        transfer["cutoff_hz"] = (
            None
            if cutoff == 0
            else c.clamped(cutoff, "transfer.cutoff_hz", vocabulary.EDITOR_CUTOFF_RANGE_HZ, "cutoff")
        )
    if "keep_feet" in transfer:
        c.boolean(transfer["keep_feet"], "transfer.keep_feet")
    if transfer.get("mask") is not None:
        for i, name in enumerate(c.list(transfer["mask"], "transfer.mask")):
            c.string(name, f"transfer.mask[{i}]")
    seen = set()
    for i, scale in enumerate(c.list(document.get("scales", []), "scales")):
        key = f"scales[{i}]"
        scale = c.object(scale, key, ("clip", "component", "factor"), optional=False)
        if scale.get("clip") not in ("a", "b"):
            raise c.fail(f"{key}.clip", 'must be "a" or "b"')
        _component(c, scale.get("component"), f"{key}.component", k_max)
        scale["factor"] = c.clamped(
            scale.get("factor"), f"{key}.factor", vocabulary.EDITOR_SCALE_RANGE, "scale"
        )
        if (scale["clip"], scale["component"]) in seen:
            raise c.fail(key, "scales a component already scaled")
        seen.add((scale["clip"], scale["component"]))
    # The mapping table: A's point -> B's point or null (names are checked against the
    # skeletons when the fit uses them, with the closest names).
    joint_map = c.object(document.get("joint_map"), "joint_map")
    if len(joint_map) > MAX_LIST:
        raise c.fail("joint_map", f"has {len(joint_map):,} entries; at most {MAX_LIST:,}")
    for name, mate in joint_map.items():
        key = f"joint_map[{excerpt(name)!r}]"
        c.string(name, key)
        if mate is not None:
            c.string(mate, key)
    if "frame" in document:
        c.integer(document["frame"], "frame", 0, 2**53)
    if autosave or "autosave" in document:
        info = c.object(
            document.get("autosave"), "autosave", ("pid", "saved_at", "project"), optional=not autosave
        )
        if "pid" in info:
            c.integer(info["pid"], "autosave.pid", 0, 2**53)
        if "saved_at" in info:
            c.within(info["saved_at"], "autosave.saved_at", (0.0, MAX_TIME))
        if info.get("project") is not None:
            c.string(info["project"], "autosave.project", MAX_PATH)


def _clip(c: _Check, ref: Any, key: str) -> None:
    if ref is None:
        return
    ref = c.object(ref, key, ("sample", "path", "absolute"), optional=False)
    if "sample" in ref:
        if ref["sample"] not in samples.SAMPLES:
            raise c.fail(key, f"names no bundled sample ({', '.join(samples.SAMPLES)})")
        return
    if "path" not in ref and "absolute" not in ref:
        raise c.fail(key, 'must be an object with "path" or "sample"')
    for part in ("path", "absolute"):
        if part in ref:
            if not c.string(ref[part], f"{key}.{part}", MAX_PATH):
                raise c.fail(f"{key}.{part}", "is empty")


def _component(c: _Check, value: Any, key: str, k: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise c.fail(key, f"must be a component number, not {_kind(value)}")
    if not 0 <= value < k:
        raise c.fail(
            key, f"is component {_short(value)}, but the decomposition can have at most {k} (0 to {k - 1})"
        )
    return value
