"""The ICA data matrix: a motion encoded as one row of numbers per frame, and back.

The paper (section 3.1) runs ICA on a matrix whose rows are frames and whose columns are the
motion's degrees of freedom, in one of three representations:

``points``
    World positions of the joints (and End Sites) from the translation joint down, after the
    ground path and heading are removed: the pose as seen by someone walking beside the
    character. The hips' *height* stays, so a crouch stays visible. Decoding solves inverse
    kinematics so bone lengths come back exact.
``quaternions``
    Local joint rotations as ``(x, y, z, w)``, sign-continuous over time and in one hemisphere
    across clips; renormalised on decoding. Local translations of joints that have position
    channels (the hips) come along, scaled (see below).
``euler``
    The file's own rotation channels in degrees, continuous over time and within half a turn of
    each other across clips, plus scaled position channels.

Translations are in file units (centimetres, inches, ...) while rotations are not, and ICA's
whitening step is driven by variance, so in the rotation representations translation columns
are divided by the body height and multiplied by the rotation unit of one radian (0.5 for a
quaternion component, 57.3 degrees): a crouch by a tenth of the body height counts like a
rotation of a tenth of a radian, whatever the file's unit.

Joints above the translation joint (Bandai-Namco's static ``joint_Root``) take no part, and
columns that are constant over every fitted clip are dropped before ICA and restored after
(PyMO's ``ConstantsRemover``): a constant column has no independent component and makes the
whitening step singular.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import replace
from typing import cast

import numpy as np

from .errors import StylecompError
from .ik import JointGuide, positions_to_rotations, reach_leg_targets
from .kinematics import end_site_positions, forward_kinematics, world_positions
from .motion import Motion, unroll_quaternions
from .skeleton import POSITION_CHANNELS, ROTATION_CHANNELS, Skeleton
from .trajectory import (
    RootMotion,
    body_height,
    find_translation_joint,
    in_place_points,
    measure_root_motion,
    remove_root_motion,
    restore_root_motion,
)
from .vocabulary import REPRESENTATIONS, UP_AXES, Representation, Up

# A column whose peak-to-peak range over all fitted clips is below this fraction of its
# magnitude (plus one unit) is constant: this absorbs the 1e-13 noise that forward kinematics
# leaves on "zero" coordinates without hiding a real sub-millimetre movement.
CONSTANT_RTOL = 1e-9

# What one body height of translation counts as in each rotation representation: a rotation of
# one radian changes a quaternion component by about 0.5 and an Euler angle by 57.3 degrees.
_TRANSLATION_UNIT = {"quaternions": 0.5, "euler": float(np.degrees(1.0))}
# The decoding caches below are a fitted space's, and the editor decodes with one space on two
# threads at once (the slider's preview on the GUI thread, a report or an export in a worker).
# Their look-ups, insertions and evictions hold this lock: an eviction must not pop a key
# another thread popped first, nor iterate a dict while it changes size. The work that makes
# an entry runs outside it.
_CACHE_LOCK = threading.Lock()


def require_same_joints(motions: Sequence[Motion], labels: Sequence[str] | None = None) -> None:
    """Raise :class:`StylecompError` unless every motion has the first one's joints.

    The message names the joints each clip lacks, e.g.
    ``"clips have different joints: missing in B: LeftHand; missing in A: LHipJoint"``.
    """
    labels = list(labels) if labels is not None else [str(i + 1) for i in range(len(motions))]
    for motion, label in zip(motions[1:], labels[1:]):
        check_skeletons(motions[0].skeleton, motion.skeleton, labels[0], label)


def check_skeletons(ref: Skeleton, sk: Skeleton, ref_label: str, label: str) -> None:
    """Raise :class:`StylecompError` naming the joints ``sk`` and ``ref`` do not share."""
    if sk.same_joints(ref):
        return
    missing_here = [n for n in ref.names if n not in sk]
    missing_ref = [n for n in sk.names if n not in ref]
    if not (missing_here or missing_ref):
        raise StylecompError(
            f"clips {ref_label} and {label} have the same joints in a different hierarchy or order"
        )
    parts = []
    if missing_here:
        parts.append(f"missing in {label}: {_name_list(missing_here)}")
    if missing_ref:
        parts.append(f"missing in {ref_label}: {_name_list(missing_ref)}")
    raise StylecompError("clips have different joints: " + "; ".join(parts))


def _name_list(names: list[str], most: int = 8) -> str:
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def _subtree(skeleton: Skeleton, root: int) -> np.ndarray:
    """Boolean mask (J,) of ``root`` and all its descendants (parents precede children)."""
    inside = np.zeros(skeleton.num_joints, dtype=bool)
    inside[root] = True
    for i in range(root + 1, skeleton.num_joints):
        p = skeleton.parents[i]
        inside[i] = p >= 0 and inside[p]
    return inside


def _end_site_names(skeleton: Skeleton) -> list[str]:
    """A readable name for every End Site: ``"Head (End Site)"``, numbered when a joint has several."""
    counts = np.bincount(skeleton.end_parents, minlength=skeleton.num_joints)
    seen = np.zeros(skeleton.num_joints, dtype=int)
    names = []
    for p in skeleton.end_parents:
        seen[p] += 1
        suffix = f" {seen[p]}" if counts[p] > 1 else ""
        names.append(f"{skeleton.names[p]} (End Site{suffix})")
    return names


class FeatureSpace:
    """Maps a motion to the ICA data matrix and back.

    Root motion (the translation joint's ground path and heading, via
    :func:`stylecomp.core.trajectory.remove_root_motion`) is removed before encoding; joints
    above the translation joint (a static ground root, as in Bandai-Namco) take no part;
    constant columns are dropped before ICA and restored after.

    Parameters
    ----------
    representation : {"points", "quaternions", "euler"}
        What the columns hold (see the module docstring).
    up : {"x", "y", "z"}
        The vertical axis of the clips.
    translation_joint : str or None
        The joint that carries the global translation; found automatically when None.

    Attributes
    ----------
    skeleton_ : Skeleton
        The skeleton of the first fitted motion; every encoded motion must have its joints.
    translation_joint_ : int
        Index of the translation joint.
    length_scale_ : float
        Body height (file units) used to scale translation columns in rotation representations.
    """

    def __init__(
        self,
        representation: Representation = "points",
        up: Up = "y",
        translation_joint: str | None = None,
    ) -> None:
        self.representation = representation
        self.up = up
        self.translation_joint = translation_joint

    # ------------------------------------------------------------------ fitting
    def fit(self, motions: list[Motion]) -> FeatureSpace:
        """Learn the column layout, constant columns and cross-clip sign conventions."""
        self.fit_encode(motions)
        return self

    def fit_encode(self, motions: list[Motion]) -> list[tuple[np.ndarray, RootMotion]]:
        """:meth:`fit`, returning ``encode(m)`` of every motion without encoding twice."""
        if self.representation not in REPRESENTATIONS:
            raise StylecompError(
                f"unknown representation {self.representation!r}; choose one of {', '.join(REPRESENTATIONS)}"
            )
        if self.up not in UP_AXES:
            raise StylecompError(f"unknown up axis {self.up!r}; choose x, y or z")
        if not motions:
            raise ValueError("fit needs at least one motion")
        require_same_joints(motions)
        self.__dict__.pop("_reference_cache", None)  # decoding references of an earlier fit
        self.__dict__.pop("_span_cache", None)
        self._fit_layout(motions[0])
        first_rr, full, roots, outside = None, [], [], []
        # One clip at a time, keeping only its columns, its root motion and the points of the
        # joints that take no part (drawn where they are): on long takes every clip's
        # root-removed motion and points at once would double the fit's memory.
        for i, motion in enumerate(motions):
            (m_rr, root), points = self._remove_root_points(motion, need_motion=i == 0)
            if i == 0:
                assert m_rr is not None  # need_motion for the first clip
                first_rr = m_rr
                self._fit_references(m_rr)
                if self.representation == "points":
                    # The first clip is the base of the default transfer: decoding onto it
                    # needs exactly this (on a long take a second pass costs a second or more).
                    self._reference_cache: dict[int, tuple[Motion, Motion, np.ndarray | None]] = {
                        id(motion): (motion, m_rr, points)
                    }
            full.append(self._encode_full(m_rr, points))
            roots.append(root)
            outside.append(None if points is None else points[:, self._outside])
        self._fit_constants(full)
        assert first_rr is not None  # motions is not empty
        self._fit_fill(first_rr, outside)
        return [(f[:, ~self.constant_mask_], root) for f, root in zip(full, roots)]

    def _fit_layout(self, motion: Motion) -> None:
        sk = motion.skeleton
        self.skeleton_ = sk
        self.translation_joint_ = int(find_translation_joint(motion, override=self.translation_joint))
        inside = _subtree(sk, self.translation_joint_)
        self._joints = np.flatnonzero(inside)
        self._ends = np.flatnonzero(inside[sk.end_parents]) if len(sk.end_parents) else np.zeros(0, int)
        self.length_scale_ = max(float(body_height(motion, up=self.up)), 1e-9)
        getattr(self, f"_layout_{self.representation}")(sk)

    def _layout_points(self, sk: Skeleton) -> None:
        ends = _end_site_names(sk)
        # Index into world_positions(..., end_sites=True), which appends End Sites after joints.
        self._point_index = np.concatenate([self._joints, sk.num_joints + self._ends])
        point_names = [sk.names[j] for j in self._joints] + [ends[e] for e in self._ends]
        point_joints = np.concatenate([self._joints, sk.end_parents[self._ends]])
        self._full_names = [f"{n}.{a}" for n in point_names for a in "xyz"]
        self._full_joints = np.repeat(point_joints, 3)
        self._outside = np.setdiff1d(np.arange(self._n_points()), self._point_index)

    def _layout_quaternions(self, sk: Skeleton) -> None:
        self._pos_joints = np.array([j for j in self._joints.tolist() if sk.has_positions(j)], dtype=np.intp)
        names = [f"{sk.names[j]}.q{c}" for j in self._joints for c in "xyzw"]
        names += [f"{sk.names[j]}.{c}" for j in self._pos_joints for c in POSITION_CHANNELS]
        self._full_names = names
        self._full_joints = np.concatenate([np.repeat(self._joints, 4), np.repeat(self._pos_joints, 3)])
        self._pos_col_joints = np.repeat(self._pos_joints, 3)
        self._pos_col_axes = np.tile(np.arange(3), len(self._pos_joints))

    def _layout_euler(self, sk: Skeleton) -> None:
        cols = [sk.channel_slice(j) for j in self._joints.tolist()]
        self._channel_cols = np.concatenate([np.arange(s.start, s.stop) for s in cols]).astype(np.intp)
        all_names = sk.channel_names()
        self._full_names = [all_names[c] for c in self._channel_cols]
        owner = np.repeat(np.arange(sk.num_joints), [len(c) for c in sk.channels])
        self._full_joints = owner[self._channel_cols]
        self._is_rotation = np.array([n.rsplit(".", 1)[1] in ROTATION_CHANNELS for n in self._full_names])
        self._pos_col_joints = self._full_joints[~self._is_rotation]
        self._pos_col_axes = np.array(
            [
                POSITION_CHANNELS.index(n.rsplit(".", 1)[1])
                for n, r in zip(self._full_names, self._is_rotation)
                if not r
            ],
            dtype=np.intp,
        )

    def _fit_references(self, first_rr: Motion) -> None:
        """Conventions every clip is brought to, taken from the first fitted clip."""
        if self.representation == "quaternions":
            q = unroll_quaternions(first_rr.rotations[:, self._joints])
            ref = q.mean(axis=0)
            # A joint that turns through half a turn has a mean near zero; its first frame
            # then says which hemisphere is "up".
            weak = np.linalg.norm(ref, axis=-1) < 1e-6
            ref[weak] = q[0, weak]
            self._quat_ref = ref
        elif self.representation == "euler":
            self._angle_ref = first_rr.to_channels()[:, self._channel_cols].mean(axis=0)

    def _fit_constants(self, full: list[np.ndarray]) -> None:
        """Constant columns over all clips' matrices ``full`` (each (F_i, D_full))."""
        low = np.min([f.min(axis=0) for f in full], axis=0)
        high = np.max([f.max(axis=0) for f in full], axis=0)
        scale = 1.0 + np.maximum(np.abs(low), np.abs(high))
        self.constant_mask_ = high - low <= CONSTANT_RTOL * scale
        self.constant_values_ = full[0][0, self.constant_mask_].copy()
        self._kept = np.flatnonzero(~self.constant_mask_)

    def _fit_fill(self, first_rr: Motion, outside: list[np.ndarray | None]) -> None:
        """A rest-of-body template for :meth:`points`, which gets no motion to take it from;
        ``outside`` are the root-removed points of the joints that take no part, per clip."""
        self._template = first_rr[0:1]
        if self.representation == "points":
            # Points: every clip has them (None is for the other representations).
            self._outside_points = np.concatenate(cast("list[np.ndarray]", outside)).mean(axis=0)

    def _n_points(self) -> int:
        return self.skeleton_.num_joints + len(self.skeleton_.end_parents)

    # ----------------------------------------------------------------- columns
    @property
    def column_names(self) -> list[str]:
        """Name of every column of the data matrix, e.g. ``"LeftFoot.y"``, length D."""
        return [self._full_names[c] for c in self._kept]

    @property
    def column_joints(self) -> np.ndarray:
        """Joint index of every column, shape (D,); an End Site counts as its joint."""
        return self._full_joints[self._kept]

    @property
    def dimension(self) -> int:
        """D, the number of columns ICA sees."""
        return len(self._kept)

    @property
    def joints(self) -> np.ndarray:
        """Indices of the joints that take part (the translation joint's subtree), shape (n,)."""
        return self._joints

    # ---------------------------------------------------------------- encoding
    def encode(self, motion: Motion) -> tuple[np.ndarray, RootMotion]:
        """The data matrix of ``motion`` and the root motion removed from it.

        Returns
        -------
        X : ndarray of shape (F, D)
            One row per frame; columns as :attr:`column_names`.
        root : RootMotion
            The removed ground path and heading, for :meth:`decode`.
        """
        self._check_motion(motion)
        m_rr, root = self._remove_root(motion)
        return self._encode_full(m_rr)[:, self._kept], root

    def _check_motion(self, motion: Motion) -> None:
        if not hasattr(self, "skeleton_"):
            raise RuntimeError("FeatureSpace is not fitted; call fit first")
        check_skeletons(self.skeleton_, motion.skeleton, "the fitted clips", "this clip")

    def _remove_root(self, motion: Motion, fk=None) -> tuple[Motion, RootMotion]:
        return remove_root_motion(motion, joint=self.translation_joint_, up=self.up, heading=True, fk=fk)

    def _remove_root_points(
        self, motion: Motion, need_motion: bool = True
    ) -> tuple[tuple[Motion | None, RootMotion], np.ndarray | None]:
        """``_remove_root(motion)`` and, for points, the root-removed points (F, J + E, 3) from
        the same forward kinematics pass (None for the other representations).

        For points, ``need_motion=False`` skips building the root-removed motion where the
        points do not need it (it is then None).
        """
        if self.representation != "points":
            return self._remove_root(motion), None
        fk = forward_kinematics(motion)
        points = np.concatenate([fk[0], end_site_positions(motion, *fk)], axis=1)
        if not need_motion:
            root = measure_root_motion(motion, self.translation_joint_, self.up, heading=True, fk=fk)
            try:
                return (None, root), in_place_points(motion.skeleton, root, points, overwrite=True)
            except ValueError:
                pass  # joints beside the body: they are computed on the root-removed motion
        m_rr, root = self._remove_root(motion, fk)
        return (m_rr, root), in_place_points(m_rr, root, points, overwrite=True)

    def _encode_full(self, m_rr: Motion | None, every_point: np.ndarray | None = None) -> np.ndarray:
        """All columns, constant ones included; ``every_point`` is ``world_positions`` of
        ``m_rr`` with End Sites when the caller has it already (``m_rr`` may then be None)."""
        if self.representation == "points":
            if every_point is None:
                assert m_rr is not None
                every_point = world_positions(m_rr, end_sites=True)
            return every_point[:, self._point_index].reshape(len(every_point), -1)
        assert m_rr is not None  # only points may come without the motion
        f = m_rr.num_frames
        if self.representation == "quaternions":
            q = unroll_quaternions(m_rr.rotations[:, self._joints])
            # Both clips' quaternions on the reference's side of the sphere, joint by joint.
            flip = np.sum(q.mean(axis=0) * self._quat_ref, axis=-1) < 0
            q[:, flip] *= -1.0
            t = m_rr.translations[:, self._pos_joints].reshape(f, -1) - self._rest(m_rr.skeleton)
            return np.concatenate([q.reshape(f, -1), t * self._translation_factor()], axis=1)
        ch = self._in_layout(m_rr).to_channels()[:, self._channel_cols]
        rot = self._is_rotation
        # Whole turns so each angle's mean lies within half a turn of the first clip's.
        ch[:, rot] += 360.0 * np.round((self._angle_ref[rot] - ch[:, rot].mean(axis=0)) / 360.0)
        ch[:, ~rot] = (ch[:, ~rot] - self._rest(m_rr.skeleton)) * self._translation_factor()
        return ch

    def _translation_factor(self) -> float:
        return _TRANSLATION_UNIT[self.representation] / self.length_scale_

    def _rest(self, skeleton: Skeleton) -> np.ndarray:
        """What each translation column is measured from: the clip's own offset of its joint,
        zero for the translation joint; shape (T,), file units.

        A joint below the translation joint with position channels mostly just restates its
        offset (Bandai-Namco gives every joint six channels). Taken as they are, those columns
        would carry the two performers' proportions, not their motion: the first component of
        two such clips was their bone lengths, and a transfer changed the base's bones by
        10-20 %. Measured from each clip's own offsets they are zero wherever nothing slides.
        The translation joint's translation (the hips' height and sway) is motion, kept whole.
        """
        offsets = skeleton.offsets.copy()
        offsets[self.translation_joint_] = 0.0
        return offsets[self._pos_col_joints, self._pos_col_axes]

    def _restore_constants(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.dimension:
            raise ValueError(f"data matrix has shape {X.shape}, expected (F, {self.dimension})")
        full = np.empty((len(X), len(self.constant_mask_)))
        full[:, self._kept] = X
        full[:, self.constant_mask_] = self.constant_values_
        return full

    # ---------------------------------------------------------------- decoding
    def decode(
        self,
        X: np.ndarray,
        like: Motion,
        root: RootMotion,
        frames: slice | None = None,
        guide: JointGuide | None = None,
        leg_reach: dict[int, np.ndarray] | None = None,
    ) -> Motion:
        """The motion whose data matrix is ``X``, on ``like``'s skeleton, with ``root`` re-added.

        Parameters
        ----------
        X : ndarray of shape (F, D)
            A data matrix, e.g. an edited reconstruction.
        like : Motion
            A motion of F frames on the fitted skeleton (typically the base clip): supplies the
            skeleton, frame time, bone lengths, joints above the translation joint and, for
            points, the twist about each bone that positions cannot determine.
        root : RootMotion
            The ground path and heading to give the result (the base's, from :meth:`encode`).
        frames : slice, optional
            ``X`` holds only these frames of ``like``'s timeline (and ``root``'s): the result
            is those frames of the whole decoding, for a fraction of its cost. Decoding is
            frame by frame once ``like``'s root motion is removed (memoised for the whole clip).
        guide : JointGuide, optional
            For points: the rotations short bones lean on, for those frames
            (:mod:`stylecomp.core.joints`); ignored by the other representations.
        leg_reach : dict, optional
            For points: per leg (keyed by its ankle joint), for those frames, how far in [0, 1]
            its knee is moved so the bones meet the ankle's target (:func:`stylecomp.core.ik.reach_leg_targets`);
            every leg fully where omitted. A pinned foot takes the base's footprint instead,
            so the pipeline gives the legs one minus their pin weight.
        """
        self._check_motion(like)
        full = self._restore_constants(X)
        expected = like.num_frames if frames is None else len(range(like.num_frames)[frames])
        if len(full) != expected:
            raise ValueError(f"X has {len(full)} frames but the motion it decodes onto has {expected}")
        like_rr, extra = self._decoding_reference(like)
        if frames is not None:
            assert root.ancestor_rotations is not None and root.ancestor_translations is not None
            like_rr, extra = self._decoding_span(like_rr, extra, frames)
            root = replace(
                root,
                path=root.path[frames],
                heading=root.heading[frames],
                ancestor_rotations=root.ancestor_rotations[frames],
                ancestor_translations=root.ancestor_translations[frames],
            )
        if self.representation == "points":
            decoded = self._decode_points(full, like_rr, extra, guide, leg_reach)
        else:
            decoded = getattr(self, f"_decode_{self.representation}")(full, like_rr, extra)
        return restore_root_motion(decoded, root)

    def _decoding_reference(self, like: Motion) -> tuple[Motion, np.ndarray | None]:
        """``like`` with its root motion removed, and what decoding reads from it, memoised.

        The extra array is the root-removed points (points) or channel matrix (euler). The
        editor decodes onto the same base clip on every slider move; removing its root motion
        and running forward kinematics or Euler conversion again each time is a third to a
        half of the decode. Motions are not modified in place, so the object itself is the
        key (held, so its id cannot be reused); :meth:`fit` empties the cache and, for
        points, puts the first fitted clip's in it.
        """
        cache = self.__dict__.setdefault("_reference_cache", {})
        with _CACHE_LOCK:
            hit = cache.get(id(like))
        if hit is not None and hit[0] is like:
            return hit[1], hit[2]
        (like_rr, _), extra = self._remove_root_points(like)
        assert like_rr is not None  # need_motion
        if self.representation == "euler":
            extra = self._in_layout(like_rr).to_channels()
        with _CACHE_LOCK:
            cache[id(like)] = (like, like_rr, extra)
            while len(cache) > 4:
                cache.pop(next(iter(cache)))
        return like_rr, extra

    def _decoding_span(
        self, like_rr: Motion, extra: np.ndarray | None, frames: slice
    ) -> tuple[Motion, np.ndarray | None]:
        """``like_rr[frames]`` and ``extra[frames]``, the same objects for the same frames.

        The solve remembers what it reads from its reference by the reference object
        (:func:`stylecomp.core.ik._prepared`), and while a frame is on screen the editor asks
        for the same stretch of frames on every slider move.
        """
        spans = self.__dict__.setdefault("_span_cache", {})
        key = (id(like_rr), frames.start, frames.stop, frames.step)
        with _CACHE_LOCK:
            hit = spans.get(key)
        if hit is not None and hit[0] is like_rr:
            return hit[1], hit[2]
        span = like_rr[frames], None if extra is None else extra[frames]
        with _CACHE_LOCK:
            spans[key] = (like_rr, *span)
            while len(spans) > 8:
                spans.pop(next(iter(spans)))
        return span

    def _decode_points(
        self,
        full: np.ndarray,
        like_rr: Motion,
        like_points: np.ndarray | None = None,
        guide: JointGuide | None = None,
        leg_reach: dict[int, np.ndarray] | None = None,
    ) -> Motion:
        reference = world_positions(like_rr, end_sites=True) if like_points is None else like_points
        targets = reference.copy()
        targets[:, self._point_index] = full.reshape(len(full), -1, 3)
        legs = self._legs(like_rr)
        if legs is not None:
            # The legs' bones take the lengths the ankles' targets need (ik.reach_leg_targets).
            chains, below = legs
            targets = reach_leg_targets(targets, reference, chains, below, weight=leg_reach)
        j = self.skeleton_.num_joints
        ends = targets[:, j:] if len(self.skeleton_.end_parents) else None
        return positions_to_rotations(
            targets[:, :j],
            reference=like_rr,
            end_sites=ends,
            translation_joint=self.translation_joint_,
            guide=guide,
        )

    def _legs(self, like_rr: Motion):
        """The skeleton's two legs and the points at and below each ankle, or None for a rig
        without legs (:func:`stylecomp.core.contacts.find_legs`); found once per skeleton."""
        cached = self.__dict__.get("_legs_cache")
        if cached is not None and cached[0] is like_rr.skeleton:
            return cached[1]
        from .contacts import find_legs
        from .kinematics import point_parents

        try:
            legs = find_legs(like_rr, self.up)
        except StylecompError:
            found = None
        else:
            parents = point_parents(like_rr.skeleton)
            below = {}
            for leg in legs:
                inside = np.zeros(len(parents), dtype=bool)
                inside[leg.ankle] = True
                for p in range(len(parents)):  # parents come before their children
                    inside[p] |= parents[p] >= 0 and inside[parents[p]]
                below[leg.ankle] = np.flatnonzero(inside)
            found = (legs, below)
        self.__dict__["_legs_cache"] = (like_rr.skeleton, found)
        return found

    def _decode_quaternions(self, full: np.ndarray, like_rr: Motion, extra: None = None) -> Motion:
        rotations, translations = self._quaternion_arrays(
            full, like_rr.rotations, like_rr.translations, like_rr.skeleton
        )
        return like_rr.with_arrays(rotations=rotations, translations=translations)

    def _quaternion_arrays(
        self, full, rotations, translations, skeleton: Skeleton
    ) -> tuple[np.ndarray, np.ndarray]:
        f, n = len(full), len(self._joints)
        q = full[:, : 4 * n].reshape(f, n, 4)
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
        rotations = np.broadcast_to(rotations, (f,) + rotations.shape[1:]).copy()
        # A linear edit can pull a quaternion through the origin; there it has no direction,
        # so that joint keeps the reference rotation rather than becoming NaN.
        ok = norm[..., 0] > 1e-8
        sub = rotations[:, self._joints]
        sub[ok] = q[ok] / norm[ok]
        rotations[:, self._joints] = sub
        translations = np.broadcast_to(translations, (f,) + translations.shape[1:]).copy()
        t = full[:, 4 * n :] / self._translation_factor() + self._rest(skeleton)
        translations[:, self._pos_joints] = t.reshape(f, len(self._pos_joints), 3)
        return unroll_quaternions(rotations), translations

    def _decode_euler(self, full: np.ndarray, like_rr: Motion, channels: np.ndarray | None = None) -> Motion:
        if channels is None:
            channels = self._in_layout(like_rr).to_channels()
        return self._euler_motion(full, channels, like_rr)

    def _in_layout(self, motion: Motion) -> Motion:
        """``motion`` on the fitted skeleton, so its channels come in the fitted clip's layout.

        Two files of one rig may list a joint's channels in different orders (CMU's two BVH
        releases do) or carry position channels on different joints; the Euler columns are
        angles about the fitted clip's axes in its order, so every clip is read in that layout.
        The joints are the same (checked), so rotations and translations carry over as they are.
        """
        if motion.skeleton is self.skeleton_:
            return motion
        return Motion(self.skeleton_, motion.frame_time, motion.rotations, motion.translations)

    def _euler_motion(self, full: np.ndarray, channels: np.ndarray, like: Motion) -> Motion:
        """The motion of Euler columns ``full`` over ``channels`` (F, C) in the fitted layout,
        on ``like``'s skeleton: its bone lengths and layout, whichever clip it is."""
        channels = np.broadcast_to(channels, (len(full), channels.shape[1])).copy()
        values = full.copy()
        pos = ~self._is_rotation
        values[:, pos] = values[:, pos] / self._translation_factor() + self._rest(like.skeleton)
        channels[:, self._channel_cols] = values
        decoded = Motion.from_channels(self.skeleton_, channels, like.frame_time)
        if like.skeleton is self.skeleton_:
            return decoded
        # from_channels puts the fitted skeleton's offsets where there are no position
        # channels; the other clip keeps its own bone lengths there.
        moved = [j for j in range(self.skeleton_.num_joints) if self.skeleton_.has_positions(j)]
        translations = np.broadcast_to(like.translations, decoded.translations.shape).copy()
        translations[:, moved] = decoded.translations[:, moved]
        return Motion(like.skeleton, like.frame_time, decoded.rotations, translations)

    # ----------------------------------------------------------------- drawing
    def points(self, X: np.ndarray) -> np.ndarray:
        """Root-relative world points of a data matrix, for drawing.

        Returns
        -------
        ndarray of shape (F, J + E, 3)
            Joints then End Sites, in the order of
            :func:`stylecomp.core.kinematics.point_parents`; joints that take no part stay at
            their place in the fitted clips. Cheap: a reshape for points, one forward
            kinematics pass (no inverse kinematics) otherwise.
        """
        full = self._restore_constants(X)
        f = len(full)
        if self.representation == "points":
            out = np.empty((f, self._n_points(), 3))
            out[:, self._point_index] = full.reshape(f, -1, 3)
            out[:, self._outside] = self._outside_points
            return out
        t = self._template
        if self.representation == "quaternions":
            rot, trans = self._quaternion_arrays(full, t.rotations, t.translations, t.skeleton)
            motion = Motion(self.skeleton_, t.frame_time, rot, trans)
        else:
            motion = self._euler_motion(full, t.to_channels(), t)
        return world_positions(motion, end_sites=True)
