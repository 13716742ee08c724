"""Style components: FastICA on two joined clips (the paper's sections 2.1, 4.1-4.4).

The two clips are encoded (:mod:`stylecomp.core.features`), their rows joined (A's frames
then B's), and scikit-learn's FastICA finds ``k`` independent components, giving the model of
eq. 2::

    x = E{x} + P A u        (mean_, mixing_ = P A of shape (D, k), sources u of shape (F, k))

A component's contribution is the outer product of its source and its mixing column, so the
reconstructions of eq. 3 and 4 and every transfer are matrix products, never a refit.

ICA's order and signs are arbitrary; :class:`StyleDecomposition` fixes them after fitting
(largest variance share first; each source signed so that its mean over clip B is not below
its mean over clip A) so a refit does not reshuffle the user's ticks. It also measures how
strongly each component separates the clips and suggests the style component(s); both rules
are in ``docs/method.md``.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from typing import Any, Literal, cast

import numpy as np
from sklearn.decomposition import FastICA
from sklearn.exceptions import ConvergenceWarning

from .errors import StylecompError
from .features import FeatureSpace, Representation, Up, require_same_joints
from .motion import Motion
from .resample import FPS_RTOL, resample
from .trajectory import RootMotion
from .vocabulary import K_RANGE, check_fit_params

Clip = Literal["a", "b", "ab"]

# The paper: "it is usually sufficient to keep enough components to cover 95% of the variance".
DEFAULT_VARIANCE = 0.95

# Singular values below this fraction of the largest are numerical noise (duplicate columns
# from zero-length bones, points that move rigidly together); ICA must not whiten them up.
RANK_RTOL = 1e-6


# Iteration limit of the restarts after the first FastICA start. Where the sources are well
# defined FastICA converges in 6-40 iterations (the bundled samples, the CMU and Bandai-Namco
# clips); a start still going after 100 is wandering a flat region of the objective, and
# letting it run to max_iter would multiply the fit's cost for nothing.
RESTART_MAX_ITER = 100

# FastICA's "eigh" whitening warns when the data has directions of (near) zero variance, as
# data with duplicate columns (zero-length bones) always has. Harmless here: k is clipped to
# the numerical rank first, so whitening keeps only directions far above them.
_DEGENERATE_WARNING = "There are some small singular values"
# The module FastICA warns from (its whitening and its ConvergenceWarning).
_FASTICA_MODULE = r"sklearn\.decomposition\._fastica"

# The start of the note a fit that hit max_iter leaves; the command line prints it as a warning.
NOT_CONVERGED = "FastICA did not converge"

# The separation rule (docs/method.md, the fallback where the clips do not differ): a component
# must explain at least this share of the variance to be visible, and must separate the clips
# at least this well to count as style.
MIN_SHARE = 0.02
MIN_SEPARATION = 0.5

# The suggestion (docs/method.md, section 3): the fewest components that together carry this
# share of the two clips' difference in posture and movement ...
COVER = 0.8
# ... or, where no set reaches that, within this much of what the best set covers.
MIN_GAIN = 0.05
# Up to this many components every set of them is tried (2^k of them).
_EXHAUSTIVE = 12
# A source follows the gait cycle in a clip when the cycle's first two harmonics explain this
# share of its variance there; one that does in both clips carries the cycle they share.
CYCLIC_SHARE = 0.5
# How far the transfer may scale the spread of a cyclic source (transfer.cycle_change), and
# so how much of the clips' difference in spread such a component can carry.
SPREAD_LIMITS = (0.7, 1.4)
# Where the suggestion covers less than COVER, up to this many more components are tried
# (StyleDecomposition's ``grow``).
GROW = 3
# What a fit at one k sets (StyleDecomposition._grow keeps the best k's).
_FIT_ATTRIBUTES = (
    "mixing_",
    "unmixing_",
    "sources_a_",
    "sources_b_",
    "n_components_",
    "variance_share_",
    "explained_variance_",
    "separation_",
    "effect_size_",
    "phase_a_",
    "phase_b_",
    "cycle_share_",
    "cyclic_",
    "difference_",
    "difference_parts_",
    "coverage_",
    "suggested_",
    "suggested_coverage_",
    "converged_",
    "n_iter_",
)
# Below this (squared, in body heights) the clips do not differ in posture or movement.
_NO_DIFFERENCE = 1e-12

# FastICA says two things only as warnings: that whitening met directions of no variance
# (harmless, above) and that it did not converge. Both used to be read with
# warnings.catch_warnings(record=True), which swaps the whole process's filters and
# showwarning for its block and puts back what it found when it leaves: with the editor's
# fits in a worker and the GUI thread entering such blocks of its own (pyqtgraph does, drawing
# the curves), one thread can leave the other's recorder or filters installed for good, and a
# filter the GUI thread set for a moment ("ignore") swallowed a fit's ConvergenceWarning.
# So convergence is read from FastICA's n_iter_ instead (it stops early only when it
# converged), and the two warnings are kept off the user's screen by two filters narrowed to
# FastICA's module, put in front of the process's filters (in front of an "error", as the
# test suite has) while a fit runs and taken out by the last fit to finish: nothing else is
# swapped or recorded. Another thread's catch_warnings block that spans a fit's start or end
# can at worst keep these two filters (harmless: they match only FastICA's own two warnings)
# or drop them early (a warning line on stderr); no fit's result depends on either.
_QUIET_LOCK = threading.Lock()
_QUIET_USERS = 0
_QUIET_FILTERS: list[tuple] = []


@contextmanager
def _quiet_fastica():
    """A context in which FastICA's whitening and convergence warnings are not shown."""
    global _QUIET_USERS
    with _QUIET_LOCK:
        if _QUIET_USERS == 0:
            warnings.filterwarnings("ignore", category=ConvergenceWarning, module=_FASTICA_MODULE)
            warnings.filterwarnings(
                "ignore", message=_DEGENERATE_WARNING, category=UserWarning, module=_FASTICA_MODULE
            )
            # The entries just put in front (by identity, to take out exactly them).
            _QUIET_FILTERS[:] = [
                f
                for f in warnings.filters[:8]
                if f[0] == "ignore" and f[3] is not None and f[3].pattern == _FASTICA_MODULE
            ]
        _QUIET_USERS += 1
    try:
        yield
    finally:
        with _QUIET_LOCK:
            _QUIET_USERS -= 1
            if _QUIET_USERS == 0:
                # A list at run time (typeshed declares a Sequence); an "ignore" match leaves
                # nothing in the modules' warning registries, so no cache needs clearing.
                filters = cast(list, warnings.filters)
                for entry in _QUIET_FILTERS:
                    for i, f in enumerate(filters):
                        if f is entry:
                            del filters[i]
                            break
                _QUIET_FILTERS.clear()


# Canonical sign: below this difference of clip means (sources have unit variance) the
# difference is noise and the sign follows the skewness instead, then the largest loading.
_SIGN_TOL = 1e-3


def _wide(X: np.ndarray) -> bool:
    """True when a (D, D) matrix of the data's columns would be larger than the data itself
    (more columns than rows), so whitening and the rank test work from the data instead."""
    return X.shape[1] > X.shape[0]


class StyleDecomposition:
    """Independent components of two joined clips, scikit-learn style.

    Parameters
    ----------
    n_components : int or None
        Number of components ``k``. Ignored when ``variance`` is given.
    variance : float in (0, 1] or None
        Choose ``k`` as the fewest principal components covering this fraction of the
        centred data's variance. When both are None the paper's 95 % is used.
    representation : {"points", "quaternions", "euler"}
        The columns of the data matrix (:class:`~stylecomp.core.features.FeatureSpace`).
    seed : int
        FastICA's ``random_state``: the same seed gives the same components in the same order.
    up : {"x", "y", "z"}
        The clips' vertical axis.
    translation_joint : str or None
        The joint carrying the global translation; found automatically when None.
    max_iter, tol : int, float
        FastICA's iteration limit and tolerance.
    n_init : int
        FastICA runs from successive initial guesses of the seeded generator; the one with
        the largest negentropy is kept (converged runs first).

    Attributes
    ----------
    features_ : FeatureSpace
    motion_a_, motion_b_ : Motion
        The clips as decomposed (B resampled to A's frame rate if needed).
    X_a_, X_b_ : ndarray of shape (Fa, D), (Fb, D)
        Their data matrices.
    root_a_, root_b_ : RootMotion
        The ground path and heading removed from each.
    mean_ : ndarray of shape (D,)
        E{x} over the joined frames.
    mixing_ : ndarray of shape (D, k)
        P A: column i is what one unit of source i adds to a frame.
    sources_a_, sources_b_ : ndarray of shape (Fa, k), (Fb, k)
        The sources u over each clip; unit variance over the joined frames.
    n_components_ : int
    variance_share_ : ndarray of shape (k,)
        Share of the joined data's variance each component explains (descending).
    separation_ : ndarray of shape (k,)
        How strongly each component separates the clips, in [0, 1] (:func:`clip_separation`).
    effect_size_ : ndarray of shape (k,)
        Mean of the source over B minus its mean over A, in pooled within-clip standard
        deviations (Cohen's d); never negative after canonicalisation, up to the tie rule.
    suggested_ : list of int
        The suggested style component(s) (:func:`suggest_by_difference`; where the clips do
        not differ, :func:`suggest_components`); never empty.
    phase_a_, phase_b_ : GaitPhase or None
        Each clip's gait phase (:func:`stylecomp.core.phase.gait_phase`); None without a clear cycle.
    cycle_share_ : ndarray of shape (k, 2)
        Share of each source's variance over clip A and over clip B that follows that clip's
        gait cycle (:func:`stylecomp.core.phase.cyclic_share`); zeros without a phase.
    cyclic_ : ndarray of bool, shape (k,)
        Components that carry the gait cycle both clips share (share at least 0.5 in both):
        a transfer keeps the base's own cycle of them and gives it their change of mean and
        spread (:func:`stylecomp.core.transfer.cycle_change`).
    difference_ : ndarray of shape (n,)
        The clips' difference in the body, B minus A, in body heights: every point's change
        of mean position (x, y, z), then every point's change of amplitude (RMS distance from
        its mean position).
    difference_parts_ : ndarray of shape (k, n)
        What transferring each component changes of it.
    coverage_ : ndarray of shape (k,)
        Share of the difference each component covers alone (:func:`difference_coverage`).
    suggested_coverage_ : float
        Share of the difference the suggested set covers together.
    explained_variance_ : float
        Fraction of the joined data's variance the k components explain together.
    converged_ : bool
    n_iter_ : int
    notes_ : list of str
        What the user should know: resampling, clipped ``k``, non-convergence.
    """

    # Set by whoever put clip B onto A's skeleton before the fit (the editor's session keeps
    # the retargeting here, to say what was mapped); None for two clips on one skeleton.
    retarget_: Any = None

    def __init__(
        self,
        n_components: int | None = 5,
        variance: float | None = None,
        representation: Representation = "points",
        seed: int = 0,
        up: Up = "y",
        translation_joint: str | None = None,
        max_iter: int = 1000,
        tol: float = 1e-4,
        n_init: int = 4,
        grow: bool = True,
    ) -> None:
        self.n_components = n_components
        self.grow = grow
        self.variance = variance
        self.representation = representation
        self.seed = seed
        self.up = up
        self.translation_joint = translation_joint
        self.max_iter = max_iter
        self.tol = tol
        self.n_init = n_init

    # ------------------------------------------------------------------ fitting
    def fit(self, a: Motion, b: Motion) -> StyleDecomposition:
        """Decompose clips ``a`` and ``b`` joined in time.

        Raises
        ------
        StylecompError
            When the clips' joints differ (naming them), a clip has fewer than two frames,
            nothing moves, or a parameter is out of range.
        """
        self._check_params()
        self.notes_: list[str] = []
        require_same_joints([a, b], ["A", "B"])
        for label, m in (("A", a), ("B", b)):
            if m.num_frames < 2:
                raise StylecompError(
                    f"clip {label} has {m.num_frames} frame(s); a decomposition needs at least 2"
                )
            require_valid_arrays(m, label)
            require_body_size(m, label, self.up)
        self.motion_a_, self.motion_b_ = a, self._match_rate(a, b)
        self.features_ = FeatureSpace(self.representation, self.up, self.translation_joint)
        (self.X_a_, self.root_a_), (self.X_b_, self.root_b_) = self.features_.fit_encode(
            [self.motion_a_, self.motion_b_]
        )
        self._note_identical()
        from .phase import gait_phase

        # The clips' gait phases do not depend on k: found once, not for every k tried (_grow).
        self.phase_a_ = gait_phase(self.motion_a_, self.up)
        self.phase_b_ = gait_phase(self.motion_b_, self.up)
        self._fit_ica(np.concatenate([self.X_a_, self.X_b_], axis=0))
        return self

    def _note_identical(self) -> None:
        """Say so when both clips are one motion (a clip against itself, a copy)."""
        a, b = self.X_a_, self.X_b_
        scale = float(np.max(np.abs(a), initial=0.0))
        if a.shape == b.shape and np.allclose(a, b, rtol=0.0, atol=1e-9 * max(scale, 1e-300)):
            self.notes_.append(
                "clips A and B are the same motion: no component separates them, "
                "and a transfer between them leaves the base as it is"
            )

    def _check_params(self) -> None:
        # ``variance`` decides when it is given (the spin box and -k are then ignored).
        k = None if self.variance is not None else self.n_components
        check_fit_params(k, self.variance, self.representation, self.seed, self.max_iter)

    def _match_rate(self, a: Motion, b: Motion) -> Motion:
        if abs(b.fps - a.fps) <= FPS_RTOL * a.fps:
            return b
        self.notes_.append(f"style clip resampled from {b.fps:.4g} to {a.fps:.4g} fps")
        return resample(b, a.fps)

    def _fit_ica(self, X: np.ndarray) -> None:
        self.mean_ = X.mean(axis=0)
        centred = X - self.mean_
        total = float(np.einsum("ij,ij->", centred, centred))  # no squared copy of the data
        if X.shape[1] == 0 or total <= 0.0:
            raise StylecompError("neither clip moves: every column of the data is constant")
        # BLAS runs on one thread here as everywhere in the engine (stylecomp.core.threads).
        k = self._choose_k(centred)
        self._fit_k(X, centred, total, k)
        if self.grow and self.variance is None and self.n_components is not None:
            self._grow(X, centred, total)

    def _grow(self, X: np.ndarray, centred: np.ndarray, total: float) -> None:
        """Up to :data:`GROW` more components where the suggestion covers less than
        :data:`COVER` of the clips' difference; the k whose suggestion covers most is kept.

        A style ICA spreads over more sources than k gives room for is split across
        components that each carry parts of it and of the shared motion: on the Bandai-Namco
        old and tired walks against the angry one, five components' best set covers 50 % of
        the difference, seven components' 88 %, and the default transfer named the angry
        style in neither pair (P 0.22 and 0.11) where it does with seven (0.85, 0.77;
        ``benchmarks/eval_styles.py``). A larger k is kept only where its suggestion covers
        :data:`MIN_GAIN` more, so a k that already covers the difference stays as asked.
        """
        if self.suggested_coverage_ >= COVER:
            return
        first_k, first_cover = self.n_components_, self.suggested_coverage_
        best = (first_cover, self._fitted_state())
        top = min(first_k + GROW, self._rank, K_RANGE[1])
        for k in range(first_k + 1, top + 1):
            self._fit_k(X, centred, total, k)
            if self.suggested_coverage_ > best[0] + MIN_GAIN:
                best = (self.suggested_coverage_, self._fitted_state())
            if best[0] >= COVER:
                break
        self.__dict__.update(best[1])
        if self.n_components_ != first_k:
            self.notes_.append(
                f"{self.n_components_} components instead of {first_k}: their suggestion covers "
                f"{100 * self.suggested_coverage_:.0f}% of the clips' difference, "
                f"{first_k} components' {100 * first_cover:.0f}%"
            )

    def _fitted_state(self) -> dict:
        """What :meth:`_fit_k` sets, to keep the best of several k (notes copied)."""
        state = {name: getattr(self, name) for name in _FIT_ATTRIBUTES}
        state["notes_"] = list(self.notes_)
        return state

    def _fit_k(self, X: np.ndarray, centred: np.ndarray, total: float, k: int) -> None:
        """FastICA with ``k`` components and everything measured on it."""
        n_a = len(self.X_a_)
        sources, mixing = self._run_fastica(X, k)
        sources, mixing, share = canonicalise(sources, mixing, n_a, total / len(X))
        self.mixing_ = mixing
        self.unmixing_ = np.linalg.pinv(mixing)
        self.sources_a_, self.sources_b_ = sources[:n_a], sources[n_a:]
        self.n_components_ = k
        self.variance_share_ = share
        self.explained_variance_ = self._explained(centred, sources, mixing, total)
        self.separation_ = clip_separation(self.sources_a_, self.sources_b_)
        self.effect_size_ = effect_size(self.sources_a_, self.sources_b_)
        self._fit_difference()

    def _fit_difference(self) -> None:
        """The gait cycles, the difference in the body and the suggestion (docs/method.md, 3)."""
        from .phase import cyclic_share

        k = self.n_components_
        self.cycle_share_ = np.zeros((k, 2))
        if self.phase_a_ is not None and self.phase_b_ is not None:
            self.cycle_share_[:, 0] = cyclic_share(self.sources_a_, self.phase_a_)
            self.cycle_share_[:, 1] = cyclic_share(self.sources_b_, self.phase_b_)
        self.cyclic_ = np.all(self.cycle_share_ >= CYCLIC_SHARE, axis=1)
        self.difference_, self.difference_parts_ = body_difference(self)
        self.coverage_ = np.array(
            [difference_coverage(self.difference_, self.difference_parts_, [i]) for i in range(k)]
        )
        chosen = suggest_by_difference(self.difference_, self.difference_parts_)
        if chosen is None:  # the clips do not differ: the separation rule
            chosen = suggest_components(self.separation_, self.variance_share_)
        self.suggested_ = chosen
        self.suggested_coverage_ = difference_coverage(self.difference_, self.difference_parts_, chosen)

    def coverage(self, components: Sequence[int]) -> float:
        """Share of the clips' difference in posture and movement that transferring
        ``components`` covers (:func:`difference_coverage`); 0 where the clips do not differ."""
        return difference_coverage(
            self.difference_, self.difference_parts_, self.components_index(components)
        )

    def transform(self, motion: Motion) -> tuple[np.ndarray, np.ndarray, RootMotion]:
        """The sources of a clip the decomposition was not fitted on.

        The clip is encoded with the fitted feature space (its root motion removed, the
        fitted columns) and projected with the unmixing matrix: ``u = W (x - E{x})``, the
        pseudo-inverse of ``mixing_`` (FastICA's own unmixing, in the canonical order and
        signs). For a clip the decomposition was fitted on this gives its sources back.

        Parameters
        ----------
        motion : Motion
            A clip with the fitted clips' joints, at their frame rate.

        Returns
        -------
        sources : ndarray of shape (F, k)
        X : ndarray of shape (F, D)
            The clip's data matrix.
        root : RootMotion
            The root motion removed from it.
        """
        self._check_fitted()
        require_valid_arrays(motion, "to project")
        if abs(motion.fps - self.motion_a_.fps) > FPS_RTOL * self.motion_a_.fps:
            raise StylecompError(
                f"the clip to project runs at {motion.fps:.4g} fps, the decomposition's "
                f"clips at {self.motion_a_.fps:.4g}; resample one of them first"
            )
        X, root = self.features_.encode(motion)
        return (X - self.mean_) @ self.unmixing_.T, X, root

    def _choose_k(self, centred: np.ndarray) -> int:
        """k from the parameters, clipped to the data's numerical rank (noted)."""
        # The principal variances, from the (D, D) scatter matrix: cheaper than an SVD of
        # the (F, D) data and exact enough for a rank test at RANK_RTOL (eigenvalues are
        # accurate to ~1e-16 of the largest, the test looks at 1e-12). With more columns than
        # rows (a 10,000-joint chain has 30,000) that matrix would be D x D (7.2 GB): the
        # singular values of the data itself give the same variances in F x D.
        if _wide(centred):
            var = np.linalg.svd(centred, compute_uv=False) ** 2
        else:
            var = np.linalg.eigvalsh(centred.T @ centred)[::-1].clip(min=0.0)
        rank = int(np.sum(var > var[0] * RANK_RTOL**2))
        self._rank = rank
        if self.variance is not None or self.n_components is None:
            target = DEFAULT_VARIANCE if self.variance is None else float(self.variance)
            ratio = np.cumsum(var) / np.sum(var)
            k = int(np.searchsorted(ratio, target - 1e-12) + 1)
            self.notes_.append(f"{k} components cover {100 * target:.3g}% of the variance")
        else:
            k = int(self.n_components)
        if k > rank:
            self.notes_.append(f"{k} components asked for but the data has rank {rank}; using {rank}")
            k = rank
        return k

    def _run_fastica(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Best of ``n_init`` FastICA runs: converged first, then most non-Gaussian.

        FastICA is a fixed-point iteration and can stop at a poor local optimum (the paper
        says so in 5.6); on the bundled walk and sneak about one start in four spreads the
        sneak's hunch over four components. Restarting from the next initial guesses of the
        same seeded generator and keeping the run with the largest negentropy, the objective
        FastICA itself maximises, makes that rare while a seed still gives one answer. The
        first start is plain ``FastICA(random_state=seed)`` with ``max_iter``; the others are
        insurance and stop after :data:`RESTART_MAX_ITER` iterations.
        """
        rng = np.random.RandomState(self.seed)
        best = None
        for attempt in range(max(1, int(self.n_init))):
            limit = self.max_iter if attempt == 0 else min(self.max_iter, RESTART_MAX_ITER)
            run = self._fastica_once(X, k, rng, limit)
            if best is None or run[:2] > best[:2]:
                best = run
        assert best is not None  # at least one run
        self.converged_, _, sources, mixing, self.n_iter_ = best
        self.notes_ = [n for n in self.notes_ if not n.startswith(NOT_CONVERGED)]  # an earlier k's
        if not self.converged_:
            self.notes_.append(
                f"{NOT_CONVERGED} in {self.max_iter} iterations; the components shown are "
                "its last estimate - try another seed or fewer components"
            )
        return sources, mixing

    def _fastica_once(self, X: np.ndarray, k: int, rng: np.random.RandomState, max_iter: int):
        """One FastICA fit; (converged, negentropy, sources, mixing, n_iter)."""
        # The generator instance (not the seed) so each restart draws the next initial guess;
        # the first one is the guess FastICA(random_state=seed) would make.
        # Whitening from the (D, D) scatter matrix ("eigh") rather than an SVD of the (F, D)
        # data: a few hundred frames by ~100 columns, where it is twice as fast.
        ica = FastICA(
            n_components=k,
            whiten="unit-variance",
            whiten_solver="svd" if _wide(X) else "eigh",
            random_state=rng,
            max_iter=max_iter,
            tol=self.tol,
        )
        with _quiet_fastica():
            sources = ica.fit_transform(X)
        # FastICA stops before max_iter only where it converged; a start that converges on its
        # very last iteration is taken as not converged (it is one iteration from the limit).
        converged = int(ica.n_iter_) < max_iter
        # FastICA centres with its own mean, which is ours: X = sources @ mixing.T + mean_.
        return converged, negentropy(sources), sources, ica.mixing_, int(ica.n_iter_)

    def _explained(self, centred, sources, mixing, total) -> float:
        # A block of rows at a time: on a long take the (F, D) residual would be a second
        # copy of the data, and blocks that stay in cache are three times as fast.
        square = 0.0
        for start in range(0, len(centred), 4096):
            rows = slice(start, start + 4096)
            residual = centred[rows] - sources[rows] @ mixing.T
            square += float(np.einsum("ij,ij->", residual, residual))
        return 1.0 - square / total

    # ---------------------------------------------------------- reconstruction
    def _check_fitted(self) -> None:
        if not hasattr(self, "mixing_"):
            raise RuntimeError("StyleDecomposition is not fitted; call fit first")

    def components_index(self, components: Sequence[int] | None) -> np.ndarray:
        """``components`` as an index array (all when None); StylecompError if out of range."""
        self._check_fitted()
        k = self.n_components_
        if components is None:
            return np.arange(k)
        idx = np.asarray(list(components), dtype=np.intp).reshape(-1)
        bad = [int(i) for i in idx if not 0 <= i < k]
        if bad:
            raise StylecompError(f"no component {bad[0]}: the decomposition has {k} (numbered 0 to {k - 1})")
        return idx

    def sources(self, clip: Clip = "ab") -> np.ndarray:
        """The sources over clip A, B, or both joined, shape (F, k)."""
        self._check_fitted()
        if clip == "a":
            return self.sources_a_
        if clip == "b":
            return self.sources_b_
        if clip == "ab":
            return np.concatenate([self.sources_a_, self.sources_b_], axis=0)
        raise ValueError(f"clip must be 'a', 'b' or 'ab', got {clip!r}")

    def reconstruct(self, components: Sequence[int] | None = None, clip: Clip = "ab") -> np.ndarray:
        """``E{x} + PA(sum_i u^i e^i)`` over the given components, shape (F, D).

        One component is eq. 3 of the paper; several are a merge (eq. 4); all of them the
        model's approximation of the data. Per-component reconstructions add up:
        ``sum_i (reconstruct([i]) - mean_) + mean_ == reconstruct()``.
        """
        idx = self.components_index(components)
        u = self.sources(clip)
        return self.mean_ + u[:, idx] @ self.mixing_[:, idx].T

    def component_points(self, components: Sequence[int], clip: Clip = "ab") -> np.ndarray:
        """Root-relative world points of a (merged) component's reconstruction, (F, J + E, 3)."""
        return self.features_.points(self.reconstruct(components, clip))

    def root(self, clip: Literal["a", "b"]) -> RootMotion:
        """The root motion removed from clip A or B."""
        self._check_fitted()
        return self.root_a_ if clip == "a" else self.root_b_


# ---------------------------------------------------------------------------- rules
def require_body_size(motion: Motion, label: str, up: Up = "y") -> None:
    """Refuse a clip whose body height lies outside :data:`stylecomp.core.vocabulary.HEIGHT_RANGE`.

    The thresholds are relative to the body, but the solvers' own tolerances are not all:
    scaled by 1e-7 a clip drifted 4 % silently, by 1e-30 it looked motionless, by 1e100 it
    was 0.79 body heights off, by 1e200 linear algebra failed. Inside the range the result
    is the same up to scale (``tests/core/test_hostile_limits.py``).
    """
    from .trajectory import body_height
    from .vocabulary import HEIGHT_RANGE, MAX_JOINTS

    joints = motion.skeleton.num_joints
    if joints > MAX_JOINTS:
        raise StylecompError(
            f"clip {label} has {joints:,} joints; a decomposition takes at most {MAX_JOINTS:,} "
            "(the largest real rigs have under 100)"
        )
    height = body_height(motion, up=up)
    low, high = HEIGHT_RANGE
    if not low <= height <= high:
        what = "has no height (every bone of zero length?)" if height == 0 else f"is {height:.3g} units tall"
        raise StylecompError(
            f"clip {label} {what} along {up}; stylecomp works with bodies {low:g} to "
            f"{high:g} units tall (rescale the clip, or give its up axis with --up)"
        )


def require_valid_arrays(motion: Motion, label: str) -> None:
    """StylecompError naming the first frame and joint whose rotation or translation is not
    finite, or whose quaternion has no length.

    A BVH file cannot hold such values (the reader refuses them), but a Motion built in code
    can; unchecked, a NaN spreads through the whole data matrix and whitening fails with a
    linear-algebra error that names nothing.
    """
    # The common case in one cheap pass: a NaN or infinity makes the squared length
    # non-finite, and a zero-length quaternion makes it zero.
    length2 = np.einsum("fjc,fjc->fj", motion.rotations, motion.rotations)
    if np.all(np.isfinite(length2) & (length2 > 1e-18)) and np.isfinite(motion.translations).all():
        return
    finite = np.isfinite(motion.rotations).all(axis=-1) & np.isfinite(motion.translations).all(axis=-1)
    unit = np.linalg.norm(np.where(finite[..., None], motion.rotations, 1.0), axis=-1) > 1e-9
    for bad, what in ((~finite, "a non-finite rotation or translation"), (~unit, "a zero-length quaternion")):
        if bad.any():
            f, j = np.argwhere(bad)[0]
            raise StylecompError(f"clip {label} has {what} at frame {f}, joint {motion.skeleton.names[j]}")


def canonicalise(
    sources: np.ndarray, mixing: np.ndarray, n_a: int, total_variance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fix ICA's arbitrary order and signs.

    Order: variance share descending. Sign: the mean of the source over clip B (rows from
    ``n_a`` on) is at least its mean over clip A; where the two differ by less than 1e-3
    (sources have unit variance) the skewness is made positive, and failing that the largest
    loading of the mixing column.

    Parameters
    ----------
    sources : ndarray of shape (F, k)
    mixing : ndarray of shape (D, k)
    n_a : int
        Frames of clip A (the first rows).
    total_variance : float
        Total variance of the data (sum of column variances), for the shares.

    Returns
    -------
    sources, mixing : the reordered and re-signed arrays (copies)
    share : ndarray of shape (k,), each component's share of the total variance
    """
    share = np.sum(mixing**2, axis=0) * sources.var(axis=0) / total_variance
    order = np.argsort(-share, kind="stable")
    sources, mixing, share = sources[:, order].copy(), mixing[:, order].copy(), share[order]
    for i in range(sources.shape[1]):
        if _sign(sources[:n_a, i], sources[n_a:, i], mixing[:, i]) < 0:
            sources[:, i] *= -1.0
            mixing[:, i] *= -1.0
    return sources, mixing, share


def _sign(ua: np.ndarray, ub: np.ndarray, column: np.ndarray) -> float:
    diff = ub.mean() - ua.mean()
    if abs(diff) > _SIGN_TOL:
        return float(np.sign(diff))
    u = np.concatenate([ua, ub])
    u = u - u.mean()
    skew = np.mean(u**3) / max(np.mean(u**2) ** 1.5, 1e-300)
    if abs(skew) > _SIGN_TOL:
        return float(np.sign(skew))
    return float(np.sign(column[np.argmax(np.abs(column))]) or 1.0)


# E[log cosh(v)] for a standard normal v (numerical integration), the reference point of
# FastICA's default contrast.
_LOGCOSH_GAUSS = 0.374567


def negentropy(sources: np.ndarray) -> float:
    """Total non-Gaussianity of unit-variance sources (F, k): sum_i (E log cosh u_i - E log cosh v)^2.

    Hyvarinen's negentropy approximation with FastICA's default contrast; larger is more
    independent. Used only to compare FastICA runs on the same data.
    """
    u = np.abs(sources)
    # log cosh(u) = u + log1p(exp(-2u)) - log 2, without overflow for large u.
    g = u + np.log1p(np.exp(-2.0 * u)) - np.log(2.0)
    return float(np.sum((g.mean(axis=0) - _LOGCOSH_GAUSS) ** 2))


def clip_separation(sources_a: np.ndarray, sources_b: np.ndarray) -> np.ndarray:
    """How strongly each component tells the two clips apart, in [0, 1].

    The Hellinger distance between normal distributions fitted to the source over each clip:
    0 when the source has the same mean and spread in both, 1 when the two never overlap. It
    rises with a shift of the mean (a posture held in one clip, the sneak's hunch) and with a
    change of spread (a nuance present in only one clip, the old man's shaking hands).

    Parameters
    ----------
    sources_a, sources_b : ndarray of shape (Fa, k), (Fb, k)

    Returns
    -------
    ndarray of shape (k,)
    """
    ma, mb = sources_a.mean(axis=0), sources_b.mean(axis=0)
    # A source that is flat over one clip would divide by zero; a floor of 1e-6 of the unit
    # joined variance keeps the distance finite (it is then 1 to many decimals anyway).
    va, vb = sources_a.var(axis=0) + 1e-12, sources_b.var(axis=0) + 1e-12
    bc = np.sqrt(2.0 * np.sqrt(va * vb) / (va + vb)) * np.exp(-0.25 * (ma - mb) ** 2 / (va + vb))
    return np.sqrt(np.clip(1.0 - bc, 0.0, 1.0))


def effect_size(sources_a: np.ndarray, sources_b: np.ndarray) -> np.ndarray:
    """Cohen's d of each source between the clips: (mean B - mean A) / pooled std, shape (k,)."""
    na, nb = len(sources_a), len(sources_b)
    pooled = (na * sources_a.var(axis=0) + nb * sources_b.var(axis=0)) / (na + nb)
    return (sources_b.mean(axis=0) - sources_a.mean(axis=0)) / np.sqrt(pooled + 1e-12)


def body_difference(decomp: StyleDecomposition) -> tuple[np.ndarray, np.ndarray]:
    """The clips' difference in posture and movement, and what each component carries of it.

    The posture of a clip is every point's mean position (root removed, heading aligned), its
    movement every point's amplitude, the RMS distance from that mean; both in body heights.
    The difference is B's minus A's, shape (n,) = 3 P posture entries then P amplitude ones.
    Transferring component ``i`` gives the base the style's mean of the source (a posture
    change ``m_i (mean_B u_i - mean_A u_i)``) and the style's spread of it (on the base's own
    cycle, within :data:`SPREAD_LIMITS`, where the component is
    cyclic): the amplitude change of a point, linearised about
    the two clips' pooled amplitude, is ``|m_i|^2 (var_B u_i - var_A u_i) / (2 amp)``.
    Sources are uncorrelated over the joined clips, so the parts nearly add up.

    Returns
    -------
    difference : ndarray of shape (n,)
    parts : ndarray of shape (k, n)
    """
    h = decomp.features_.length_scale_
    ua, ub = decomp.sources_a_, decomp.sources_b_
    shift = ub.mean(axis=0) - ua.mean(axis=0)
    spread = ub.var(axis=0) - ua.var(axis=0)
    # A cyclic component's spread changes only as far as the transfer lets it (cycle_change).
    ratio = np.clip(np.sqrt(ub.var(axis=0) / np.maximum(ua.var(axis=0), 1e-300)), *SPREAD_LIMITS)
    spread = np.where(decomp.cyclic_, ua.var(axis=0) * (ratio**2 - 1.0), spread)
    if decomp.representation == "points":
        # Columns are points' coordinates: everything is exact and cheap in the data matrix.
        point = np.unique(decomp.features_._kept // 3, return_inverse=True)[1]
        n = int(point.max()) + 1 if len(point) else 0
        Xa, Xb, M = decomp.X_a_, decomp.X_b_, decomp.mixing_
        posture = np.zeros((3 * n,))
        where = 3 * point + decomp.features_._kept % 3
        posture[where] = Xb.mean(axis=0) - Xa.mean(axis=0)
        va, vb = np.bincount(point, Xa.var(axis=0), n), np.bincount(point, Xb.var(axis=0), n)
        load = np.stack([np.bincount(point, M[:, i] ** 2, n) for i in range(M.shape[1])])
        parts_posture = np.zeros((M.shape[1], 3 * n))
        parts_posture[:, where] = (M * shift).T
    else:
        # Rotations: the points of the data and of each component's reconstruction.
        pa, pb = decomp.features_.points(decomp.X_a_), decomp.features_.points(decomp.X_b_)
        posture = (pb.mean(axis=0) - pa.mean(axis=0)).reshape(-1)
        va, vb = _point_variance(pa), _point_variance(pb)
        posture_rows: list[np.ndarray] = []
        load_rows: list[np.ndarray] = []
        for i in range(decomp.n_components_):
            qa = decomp.component_points([i], "a")
            qb = decomp.component_points([i], "b")
            posture_rows.append((qb.mean(axis=0) - qa.mean(axis=0)).reshape(-1))
            # |m_i|^2 per point, from the component's own spread over the joined clips.
            both = np.concatenate([qa, qb])
            load_rows.append(
                _point_variance(both) / max(float(np.concatenate([ua[:, i], ub[:, i]]).var()), 1e-300)
            )
        parts_posture, load = np.array(posture_rows), np.array(load_rows)
    amplitude = np.sqrt(np.maximum(vb, 0.0)) - np.sqrt(np.maximum(va, 0.0))
    pooled = np.sqrt(0.5 * (va + vb)) + 1e-9 * h
    parts_amplitude = load * spread[:, None] / (2.0 * pooled)
    difference = np.concatenate([posture, amplitude]) / h
    parts = np.concatenate([parts_posture, parts_amplitude], axis=1) / h
    return difference, parts


def _point_variance(points: np.ndarray) -> np.ndarray:
    """Mean squared distance of every point (F, P, 3) from its mean position, (P,)."""
    return points.var(axis=0).sum(axis=-1)


def difference_coverage(
    difference: np.ndarray, parts: np.ndarray, components: Sequence[int] | np.ndarray
) -> float:
    """Share of ``difference`` covered by the sum of ``parts[components]``.

    ``1 - |d - sum_i p_i|^2 / |d|^2``: 1 when the components carry all of it, 0 when they
    carry nothing (or as much away as towards it), negative when they overshoot. 0 for clips
    that do not differ.
    """
    total = float(difference @ difference)
    if total <= _NO_DIFFERENCE:
        return 0.0
    rest = difference - parts[list(components)].sum(axis=0)
    return float(1.0 - rest @ rest / total)


def suggest_by_difference(
    difference: np.ndarray, parts: np.ndarray, cover: float = COVER, min_gain: float = MIN_GAIN
) -> list[int] | None:
    """The fewest components that cover most of the clips' difference; None where there is none.

    ICA often splits one change of posture over several components whose parts partly cancel
    (each alone overshoots, together they carry it), so components are judged as sets, not one
    by one: of every set of components, the best of each size is found
    (:func:`difference_coverage`), and the suggestion is the smallest set that covers
    ``cover`` of the difference, or, where no set does, within ``min_gain`` of the best any set
    covers. A larger k splits the same difference more finely, so what the best set covers
    does not fall, and neither does the suggestion's share (up to ``min_gain``). Up to
    :data:`_EXHAUSTIVE` components every set is tried (2^k, a few matrix products); beyond,
    sets grow greedily from the best pair.

    Parameters
    ----------
    difference : ndarray of shape (n,)
    parts : ndarray of shape (k, n)

    Returns
    -------
    list of int, ascending, never empty; or None when ``difference`` is (numerically) zero.
    """
    total = float(difference @ difference)
    if total <= _NO_DIFFERENCE:
        return None
    k = len(parts)
    gram, along = parts @ parts.T, parts @ difference
    if k <= _EXHAUSTIVE:
        sets = (np.arange(1, 2**k)[:, None] >> np.arange(k)) & 1
    else:
        sets = _greedy_sets(gram, along)
    sets = sets.astype(np.float64)
    # |d - sum_S p_i|^2 = |d|^2 - 2 sum_S d.p_i + sum_{i,j in S} p_i.p_j, for every set at once.
    covered = (2.0 * sets @ along - np.einsum("si,ij,sj->s", sets, gram, sets)) / total
    size = sets.sum(axis=1)
    target = min(cover, float(covered.max()) - min_gain)
    smallest = size[covered >= target].min()
    pick = np.flatnonzero(size == smallest)
    best = pick[np.argmax(covered[pick])]
    return [int(i) for i in np.flatnonzero(sets[best])]


def _greedy_sets(gram: np.ndarray, along: np.ndarray) -> np.ndarray:
    """Nested sets of every size (k, k) as 0/1 rows, each the last plus the component that
    covers most with it; for k beyond :data:`_EXHAUSTIVE`."""
    k = len(along)
    rows, chosen = [], np.zeros(k)
    for _ in range(k):
        trial = chosen[None, :] + np.eye(k) * (chosen == 0)[None, :]
        score = 2.0 * trial @ along - np.einsum("si,ij,sj->s", trial, gram, trial)
        score[chosen == 1] = -np.inf
        chosen = trial[int(np.argmax(score))]
        rows.append(chosen.copy())
    return np.array(rows)


def suggest_components(separation: np.ndarray, share: np.ndarray) -> list[int]:
    """The component(s) most likely to carry the style difference; never empty.

    1. Visible: components with at least 2 % of the variance (all of them if none has).
    2. Standing out: sort the visible ones by separation, descending, and cut at the largest
       drop between consecutive values (counting a drop to 0 after the last), so a group of
       clearly separating components is kept together and the rest left out.
    3. Separating: of those, keep the ones with separation at least 0.5; if none, the single
       most separating visible component.
    4. A style is part of a motion, not all of it: at most half the components (at least
       one), the most separating first.

    Parameters
    ----------
    separation, share : ndarray of shape (k,)

    Returns
    -------
    list of int, ascending component indices
    """
    separation, share = np.asarray(separation, float), np.asarray(share, float)
    visible = np.flatnonzero(share >= MIN_SHARE)
    if len(visible) == 0:
        visible = np.arange(len(separation))
    ranked = visible[np.argsort(-separation[visible], kind="stable")]
    values = np.append(separation[ranked], 0.0)
    cut = int(np.argmax(values[:-1] - values[1:])) + 1
    chosen = [int(i) for i in ranked[:cut] if separation[i] >= MIN_SEPARATION]
    if not chosen:
        chosen = [int(ranked[0])]
    return sorted(chosen[: max(1, len(separation) // 2)])
