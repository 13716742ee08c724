"""The editing session's state: what an edit changes, as immutable values.

:class:`EditState` holds every parameter an edit can change (undo and redo swap whole
states); :class:`FitParams` the decomposition's. The project format
(:mod:`stylecomp.session.project`) writes and reads exactly these.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from stylecomp.core.errors import StylecompError
from stylecomp.core.vocabulary import (
    DIRECTIONS,
    MASK_PRESETS,
    MAX_COMPONENTS,
    UP_CHOICES,
    Clip,
    Representation,
    SessionDirection,
    check_fit_params,
)

__all__ = [
    "MASK_PRESETS",
    "MAX_COMPONENTS",
    "TRANSFERS",
    "Clip",
    "EditState",
    "FitParams",
    "ResultName",
    "SessionDirection",
]

# A result is a transfer direction ("a_gets_b", "b_gets_a") or a scaled component,
# "scaled_<clip>_<component>" (e.g. "scaled_b_0"): see EditSession.result_names.
ResultName = str
TRANSFERS = DIRECTIONS


@dataclass(frozen=True)
class FitParams:
    """The decomposition parameters the user controls (paper section 4.2).

    Parameters
    ----------
    n_components : int or None
        Number of style components k; None lets ``variance`` decide.
    variance : float or None
        Share of the variance to keep (0, 1], e.g. 0.95; used when ``n_components`` is None.
    representation : {"points", "quaternions", "euler"}
    seed : int
        FastICA's initial guess ("try another initial guess" increments it).
    up : {"auto", "y", "z", "x"}
        The clips' up axis: "auto" finds each clip's from its body
        (:func:`stylecomp.retarget.up.resolve_up`), as the command line does without ``--up``.
    """

    n_components: int | None = 5
    variance: float | None = None
    representation: Representation = "points"
    seed: int = 0
    up: str = "auto"

    def __post_init__(self) -> None:
        # The engine's own check: a project file, a control or a script is refused alike.
        check_fit_params(self.n_components, self.variance, self.representation, self.seed)
        if self.up not in UP_CHOICES:
            raise StylecompError(f"up axis {self.up!r} is not one of {', '.join(UP_CHOICES)}")


@dataclass(frozen=True)
class EditState:
    """Every parameter an edit can change; undo and redo swap whole states.

    ``ticked`` and ``merges`` index the components of the decomposition of ``fit``;
    ``ticked`` is None until that decomposition is installed, which replaces it with the
    decomposition's suggested style components (so a new fit starts from its suggestion).
    ``scales`` holds ``(clip, component, factor)`` for factors other than 1.
    ``mask`` is a tuple of joint names (their subtrees get the style), ``("upper",)`` or
    ``("lower",)``, or None for the whole body. ``path_c`` is the optional third clip, on
    clip A's skeleton, that gets the change from A to B ("apply to"); it is no part of the fit.
    ``joint_map`` holds the mapping table's pairs ``(A's point, B's point or None)`` that
    replace the automatic map's when B is put onto A's skeleton (sorted; empty: automatic).
    """

    path_a: str | None = None
    path_b: str | None = None
    fit: FitParams = field(default_factory=FitParams)
    ticked: tuple[int, ...] | None = None
    merges: tuple[tuple[int, ...], ...] = ()
    warp_dof: str = "auto"
    direction: SessionDirection = "a_gets_b"
    amount: float = 1.0
    cutoff_hz: float | None = 6.0
    keep_feet: bool = True
    mask: tuple[str, ...] | None = None
    scales: tuple[tuple[Clip, int, float], ...] = ()
    joint_map: tuple[tuple[str, str | None], ...] = ()
    path_c: str | None = None

    def fit_key(self) -> tuple:
        return (self.path_a, self.path_b, self.fit, self.joint_map)
