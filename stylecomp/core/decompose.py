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
from contextlib import contextmanager
from typing import Literal, Sequence

import numpy as np
from sklearn.decomposition import FastICA
from sklearn.exceptions import ConvergenceWarning
from threadpoolctl import ThreadpoolController

from .errors import StylecompError
from .features import FeatureSpace, Representation, Up, require_same_joints
from .motion import Motion
from .resample import resample
from .trajectory import RootMotion

Clip = Literal["a", "b", "ab"]

# The paper: "it is usually sufficient to keep enough components to cover 95% of the variance".
DEFAULT_VARIANCE = 0.95

# Singular values below this fraction of the largest are numerical noise (duplicate columns
# from zero-length bones, points that move rigidly together); ICA must not whiten them up.
RANK_RTOL = 1e-6

# Frame rates closer than this (relative) are the same rate written with different rounding
# (0.0083333 and 0.008333 are both 120 fps).
FPS_RTOL = 1e-3

# Iteration limit of the restarts after the first FastICA start. Where the sources are well
# defined FastICA converges in 6-40 iterations (the bundled samples, the CMU and Bandai-Namco
# clips); a start still going after 100 is wandering a flat region of the objective, and
# letting it run to max_iter would multiply the fit's cost for nothing.
RESTART_MAX_ITER = 100

# FastICA's "eigh" whitening warns when the data has directions of (near) zero variance, as
# data with duplicate columns (zero-length bones) always has. Harmless here: k is clipped to
# the numerical rank first, so whitening keeps only directions far above them.
_DEGENERATE_WARNING = "There are some small singular values"

# The start of the note a fit that hit max_iter leaves; the command line prints it as a warning.
NOT_CONVERGED = "FastICA did not converge"

# Suggestion rule (docs/method.md): a component must explain at least this share of the
# variance to be visible, and must separate the clips at least this well to count as style.
MIN_SHARE = 0.02
MIN_SEPARATION = 0.5

# The BLAS thread pools, found once (finding them walks the loaded libraries, ~1 ms), and how
# many fits are inside the one-thread limit: fits may run in several worker threads, and only
# the last one out may restore the pools' own sizes.
_THREADPOOLS: ThreadpoolController | None = None
_BLAS_LOCK = threading.Lock()
_BLAS_USERS = 0
_BLAS_LIMIT = None


@contextmanager
def _single_blas_thread():
    """A context in which BLAS runs on one thread.

    The decomposition's matrices are a few hundred frames by ~100 columns: far below the size
    where BLAS threads pay, and when other work competes for the cores (the editor's GUI
    thread, a test run) OpenBLAS threads spin waiting for each other; measured on two busy
    cores, a fit took 100-900 ms with two BLAS threads against 40-80 ms with one.
    """
    global _THREADPOOLS, _BLAS_USERS, _BLAS_LIMIT
    with _BLAS_LOCK:
        if _THREADPOOLS is None:
            _THREADPOOLS = ThreadpoolController()
        if _BLAS_USERS == 0:
            _BLAS_LIMIT = _THREADPOOLS.limit(limits=1, user_api="blas")
        _BLAS_USERS += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS_USERS -= 1
            if _BLAS_USERS == 0:
                _BLAS_LIMIT.restore_original_limits()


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
        The suggested style component(s) (:func:`suggest_components`); never empty.
    explained_variance_ : float
        Fraction of the joined data's variance the k components explain together.
    converged_ : bool
    n_iter_ : int
    notes_ : list of str
        What the user should know: resampling, clipped ``k``, non-convergence.
    """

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
    ) -> None:
        self.n_components = n_components
        self.variance = variance
        self.representation = representation
        self.seed = seed
        self.up = up
        self.translation_joint = translation_joint
        self.max_iter = max_iter
        self.tol = tol
        self.n_init = n_init

    # ------------------------------------------------------------------ fitting
    def fit(self, a: Motion, b: Motion) -> "StyleDecomposition":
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
                raise StylecompError(f"clip {label} has {m.num_frames} frame(s); a decomposition needs at least 2")
            require_valid_arrays(m, label)
            require_body_size(m, label, self.up)
        self.motion_a_, self.motion_b_ = a, self._match_rate(a, b)
        self.features_ = FeatureSpace(self.representation, self.up, self.translation_joint)
        (self.X_a_, self.root_a_), (self.X_b_, self.root_b_) = self.features_.fit_encode(
            [self.motion_a_, self.motion_b_]
        )
        self._note_identical()
        self._fit_ica(np.concatenate([self.X_a_, self.X_b_], axis=0))
        return self

    def _note_identical(self) -> None:
        """Say so when both clips are one motion (a clip against itself, a copy)."""
        a, b = self.X_a_, self.X_b_
        scale = float(np.max(np.abs(a), initial=0.0))
        if a.shape == b.shape and np.allclose(a, b, rtol=0.0, atol=1e-9 * max(scale, 1e-300)):
            self.notes_.append("clips A and B are the same motion: no component separates them, "
                               "and a transfer between them leaves the base as it is")

    def _check_params(self) -> None:
        if self.variance is not None and not 0.0 < float(self.variance) <= 1.0:
            raise StylecompError(f"variance must lie in (0, 1], got {self.variance}")
        if self.variance is None and self.n_components is not None and int(self.n_components) < 1:
            raise StylecompError(f"the number of components must be at least 1, got {self.n_components}")

    def _match_rate(self, a: Motion, b: Motion) -> Motion:
        if abs(b.fps - a.fps) <= FPS_RTOL * a.fps:
            return b
        self.notes_.append(f"style clip resampled from {b.fps:.4g} to {a.fps:.4g} fps")
        return resample(b, a.fps)

    def _fit_ica(self, X: np.ndarray) -> None:
        n_a = len(self.X_a_)
        self.mean_ = X.mean(axis=0)
        centred = X - self.mean_
        total = float(np.einsum("ij,ij->", centred, centred))  # no squared copy of the data
        if X.shape[1] == 0 or total <= 0.0:
            raise StylecompError("neither clip moves: every column of the data is constant")
        with _single_blas_thread():
            k = self._choose_k(centred)
            sources, mixing = self._run_fastica(X, k)
        sources, mixing, share = canonicalise(sources, mixing, n_a, total / len(X))
        self.mixing_ = mixing
        self.sources_a_, self.sources_b_ = sources[:n_a], sources[n_a:]
        self.n_components_ = k
        self.variance_share_ = share
        self.explained_variance_ = self._explained(centred, sources, mixing, total)
        self.separation_ = clip_separation(self.sources_a_, self.sources_b_)
        self.effect_size_ = effect_size(self.sources_a_, self.sources_b_)
        self.suggested_ = suggest_components(self.separation_, self.variance_share_)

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
        if self.variance is not None or self.n_components is None:
            target = DEFAULT_VARIANCE if self.variance is None else float(self.variance)
            ratio = np.cumsum(var) / np.sum(var)
            k = int(np.searchsorted(ratio, target - 1e-12) + 1)
            self.notes_.append(f"{k} components cover {100 * target:.3g}% of the variance")
        else:
            k = int(self.n_components)
        if k > rank:
            self.notes_.append(
                f"{k} components asked for but the data has rank {rank}; using {rank}"
            )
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
        self.converged_, _, sources, mixing, self.n_iter_ = best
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
            n_components=k, whiten="unit-variance", whiten_solver="svd" if _wide(X) else "eigh", random_state=rng,
            max_iter=max_iter, tol=self.tol,
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sources = ica.fit_transform(X)
        converged = True
        for w in caught:
            if issubclass(w.category, ConvergenceWarning):
                converged = False
            elif not str(w.message).startswith(_DEGENERATE_WARNING):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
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
            raise StylecompError(
                f"no component {bad[0]}: the decomposition has {k} (numbered 0 to {k - 1})"
            )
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
def require_body_size(motion: Motion, label: str, up: str = "y") -> None:
    """Refuse a clip whose body height lies outside :data:`stylecomp.core.limits.HEIGHT_RANGE`.

    The thresholds are relative to the body, but the solvers' own tolerances are not all:
    scaled by 1e-7 a clip drifted 4 % silently, by 1e-30 it looked motionless, by 1e100 it
    was 0.79 body heights off, by 1e200 linear algebra failed. Inside the range the result
    is the same up to scale (``tests/test_hostile_limits.py``).
    """
    from .limits import HEIGHT_RANGE, MAX_JOINTS
    from .trajectory import body_height

    joints = motion.skeleton.num_joints
    if joints > MAX_JOINTS:
        raise StylecompError(f"clip {label} has {joints:,} joints; a decomposition takes at most {MAX_JOINTS:,} "
                             "(the largest real rigs have under 100)")
    height = body_height(motion, up=up)
    low, high = HEIGHT_RANGE
    if not low <= height <= high:
        what = "has no height (every bone of zero length?)" if height == 0 else f"is {height:.3g} units tall"
        raise StylecompError(f"clip {label} {what} along {up}; stylecomp works with bodies {low:g} to "
                             f"{high:g} units tall (rescale the clip, or give its up axis with --up)")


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
