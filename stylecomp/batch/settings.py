"""A batch job's settings: the options of ``stylecomp transfer`` as one flat dict of JSON types.

The same dict travels to the workers, is stored in every job's report and is hashed with the
inputs' bytes to decide whether a re-run can skip a job, so it holds only what changes the
output, each value in one canonical form (``cutoff`` ``"6"`` and ``6.0`` hash alike).

============== ========================================== =====================
key            meaning (the ``stylecomp transfer`` option) default
============== ========================================== =====================
k              number of components (``-k``)              5
exact_k        exactly k, never more (``--exact-k``)      False
variance       instead of k: variance covered (0, 1]      None
representation points, quaternions or euler               points
seed           FastICA's seed                             0
up             the clips' up axis, auto: found from each body auto
max_iter       FastICA's iteration limit                  1000
components     ``"auto"`` or a list of indices            auto
amount         how much style                             1.0
warp_dof       the DOF to time-warp on                    auto
align          auto, phase or dtw                         auto
warp_band      Sakoe-Chiba band (fraction) or None        None
cutoff         low-pass cutoff in Hz or None              6.0
keep_feet      pin the base's planted feet                True
mask           joint names / upper / lower, or None       None
============== ========================================== =====================
"""

from __future__ import annotations

import hashlib
import json
import math

from stylecomp.core.errors import StylecompError
from stylecomp.core.vocabulary import (
    ALIGNMENTS,
    UP_CHOICES,
    check_fit_params,
    finite,
    parse_components,
    parse_cutoff,
    parse_mask,
)

DEFAULTS: dict = {
    "k": 5,
    "exact_k": False,
    "variance": None,
    "representation": "points",
    "seed": 0,
    "up": "auto",
    "max_iter": 1000,
    "components": "auto",
    "amount": 1.0,
    "warp_dof": "auto",
    "align": "auto",
    "warp_band": None,
    "cutoff": 6.0,
    "keep_feet": True,
    "mask": None,
}

# Other spellings a plan's header may use for a key (the command-line option's own names).
ALIASES = {"feet": "keep_feet", "cutoff_hz": "cutoff", "n_components": "k", "max-iter": "max_iter"}

# Bumped when the same inputs and settings would give a different output, so that a re-run
# after such a change redoes the jobs instead of skipping them.
HASH_VERSION = "stylecomp-batch-2"

_TRUE, _FALSE = ("1", "true", "yes", "on", "y"), ("0", "false", "no", "off", "n")


def key_of(name: str) -> str | None:
    """The settings key a column or option name means (``keep-feet``, ``feet``, ``--amount``),
    or None when it means none."""
    key = name.strip().lower().lstrip("-").replace("-", "_")
    key = ALIASES.get(key, key)
    return key if key in DEFAULTS else None


def job_settings(base: dict | None = None, **changes) -> dict:
    """Checked, canonical settings: ``base`` (default :data:`DEFAULTS`) with ``changes``.

    Values may be given as the command line takes them (``cutoff="none"``,
    ``components="0,2"``, ``mask="upper"``) or already parsed. Setting ``k`` clears
    ``variance`` unless both are given (they are alternatives, as ``-k`` and ``--variance``).

    Raises
    ------
    StylecompError
        For an unknown key or a value out of range, saying which.
    """
    out = dict(DEFAULTS if base is None else base)
    for name, value in changes.items():
        key = key_of(name)
        if key is None:
            raise StylecompError(f"unknown setting {name!r}; settings are {', '.join(DEFAULTS)}")
        out[key] = value
    if "k" in {key_of(n) for n in changes} and "variance" not in {key_of(n) for n in changes}:
        out["variance"] = None
    return _canonical(out)


def parse_value(key: str, text: str):
    """The value of ``key`` from a plan's cell (text); see :func:`job_settings`."""
    text = text.strip()
    if key in ("k", "seed", "max_iter"):
        try:
            return int(text)
        except ValueError:
            raise StylecompError(f"{key} expects a whole number, got {text!r}") from None
    if key in ("amount", "variance", "warp_band"):
        if key != "amount" and text.lower() in ("none", ""):
            return None
        try:
            return float(text)
        except ValueError:
            raise StylecompError(f"{key} expects a number, got {text!r}") from None
    if key in ("keep_feet", "exact_k"):
        if text.lower() in _TRUE:
            return True
        if text.lower() in _FALSE:
            return False
        raise StylecompError(f"{key} expects yes or no, got {text!r}")
    return text


# The decomposition's parameters as a plan's columns name them, for the engine's messages.
_COLUMN_NAMES = {
    "n_components": "k",
    "variance": "variance",
    "representation": "representation",
    "seed": "seed",
    "max_iter": "max_iter",
}


def _canonical(s: dict) -> dict:
    k = DEFAULTS["k"] if s["k"] is None else s["k"]
    variance = _opt_float(s["variance"], "variance")
    options = {
        "n_components": None if variance is not None else k,
        "variance": variance,
        "representation": s["representation"],
        "seed": s["seed"],
        "up": s["up"],
        "max_iter": s["max_iter"],
    }
    for flag in ("keep_feet", "exact_k"):
        if isinstance(s[flag], str):
            s[flag] = parse_value(flag, s[flag])
        if not isinstance(s[flag], bool):
            raise StylecompError(f"{flag} must be true or false, got {s[flag]!r}")
    check_fit_params(
        options["n_components"],
        variance,
        options["representation"],
        options["seed"],
        options["max_iter"],
        names=_COLUMN_NAMES,
    )
    if options["up"] not in UP_CHOICES:
        raise StylecompError(f"up must be one of {', '.join(UP_CHOICES)}, got {s['up']!r}")
    components = s["components"]
    components = parse_components(components) if isinstance(components, str) else [int(c) for c in components]
    cutoff = s["cutoff"]
    if isinstance(cutoff, str):
        cutoff = parse_cutoff(cutoff)
    elif cutoff is not None:
        cutoff = parse_cutoff(repr(float(cutoff)))
    mask = s["mask"]
    mask = (
        parse_mask(mask)
        if isinstance(mask, str)
        else (None if mask is None else [str(m) for m in mask] or None)
    )
    if s["align"] not in ALIGNMENTS:
        raise StylecompError(f"align must be one of {', '.join(ALIGNMENTS)}, got {s['align']!r}")
    band = _opt_float(s["warp_band"], "warp_band")
    if band is not None and band < 0:
        raise StylecompError(f"warp_band must be a fraction of at least 0, got {band:g}")
    return {
        "k": options["n_components"],
        "exact_k": s["exact_k"],
        "variance": options["variance"],
        "representation": options["representation"],
        "seed": options["seed"],
        "up": options["up"],
        "max_iter": options["max_iter"],
        "components": components,
        "amount": finite(float(s["amount"]), "amount"),
        "warp_dof": str(s["warp_dof"]),
        "align": s["align"],
        "warp_band": band,
        "cutoff": cutoff,
        "keep_feet": s["keep_feet"],
        "mask": mask,
    }


def _opt_float(value, name: str) -> float | None:
    if value is None:
        return None
    value = float(value)
    if not math.isfinite(value):
        raise StylecompError(f"{name} must be a finite number, got {value}")
    return value


def decomposition_kwargs(settings: dict) -> dict:
    """Keyword arguments of :class:`~stylecomp.core.decompose.StyleDecomposition`."""
    return {
        "n_components": None if settings["variance"] is not None else settings["k"],
        "variance": settings["variance"],
        "representation": settings["representation"],
        "seed": settings["seed"],
        "up": settings["up"],
        "max_iter": settings["max_iter"],
        "grow": not settings["exact_k"],
    }


def transfer_kwargs(settings: dict) -> dict:
    """Keyword arguments of :class:`~stylecomp.core.pipeline.TransferSettings`."""
    return {
        "components": settings["components"],
        "amount": settings["amount"],
        "warp_dof": settings["warp_dof"],
        "cutoff_hz": settings["cutoff"],
        "keep_feet": settings["keep_feet"],
        "mask": settings["mask"],
        "warp_band": settings["warp_band"],
        "align": settings["align"],
    }


def job_hash(base_digest: str, style_digest: str, settings: dict) -> str:
    """The hash a re-run compares: both inputs' SHA-256 and the canonical settings."""
    text = json.dumps(
        {"version": HASH_VERSION, "base": base_digest, "style": style_digest, "settings": settings},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
