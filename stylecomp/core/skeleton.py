"""The skeleton: joint names, hierarchy, rest offsets, End Sites and channel layout.

A :class:`Skeleton` keeps the layout of the file it came from (each joint's channels in
file order, End Site offsets) so that a motion read from BVH can be written back without
loss. It is a struct of arrays: ``parents[i] < i`` for every joint, so a single forward
pass over the joints visits every parent before its children.

Glossary
--------
J
    number of joints (End Sites are not joints).
E
    number of End Sites.
channel names
    canonical BVH spelling: ``Xposition``, ``Yposition``, ``Zposition``, ``Xrotation``,
    ``Yrotation``, ``Zrotation``.
rotation order
    the order in which a joint's rotation channels appear in the file, e.g. ``"ZXY"``.
    BVH Euler angles are *intrinsic* in that order: the local rotation is
    ``R = R_first @ R_second @ R_third``, which is scipy's upper-case convention
    (``Rotation.from_euler("ZXY", angles, degrees=True)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
ALL_CHANNELS = POSITION_CHANNELS + ROTATION_CHANNELS


@dataclass(eq=False)
class Skeleton:
    """A joint hierarchy with its rest pose and channel layout.

    Parameters
    ----------
    names : list of str, length J
        Joint names, verbatim from the file (may contain spaces, colons, unicode).
    parents : ndarray of int, shape (J,)
        Index of each joint's parent, ``-1`` for a root. ``parents[i] < i``.
    offsets : ndarray of float64, shape (J, 3)
        Rest offset of each joint from its parent (file units).
    channels : list of tuple of str, length J
        Each joint's channels in file order, canonical names (see module glossary).
    end_parents : ndarray of int, shape (E,)
        The joint each End Site hangs from.
    end_offsets : ndarray of float64, shape (E, 3)
        Offset of each End Site from its joint.
    """

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    channels: list[tuple[str, ...]]
    end_parents: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    end_offsets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        self.names = list(self.names)
        self.parents = np.asarray(self.parents, dtype=np.intp).reshape(-1)
        self.offsets = np.asarray(self.offsets, dtype=np.float64).reshape(-1, 3)
        self.channels = [tuple(c) for c in self.channels]
        self.end_parents = np.asarray(self.end_parents, dtype=np.intp).reshape(-1)
        self.end_offsets = np.asarray(self.end_offsets, dtype=np.float64).reshape(-1, 3)
        n = len(self.names)
        if not (len(self.parents) == len(self.offsets) == len(self.channels) == n):
            raise ValueError("names, parents, offsets and channels must have one entry per joint")
        if len(self.end_parents) != len(self.end_offsets):
            raise ValueError("end_parents and end_offsets must have the same length")
        if np.any(self.parents >= np.arange(n)) or np.any(self.parents < -1):
            raise ValueError("parents must satisfy -1 <= parents[i] < i")
        if len(set(self.names)) != n:
            raise ValueError("joint names must be unique")
        for name, chans in zip(self.names, self.channels):
            bad = [c for c in chans if c not in ALL_CHANNELS]
            if bad or len(set(chans)) != len(chans):
                raise ValueError(f"joint {name!r}: invalid channel list {chans}")
        self._index = {name: i for i, name in enumerate(self.names)}
        starts = np.cumsum([0] + [len(c) for c in self.channels])
        self._channel_starts = starts

    # ------------------------------------------------------------------ queries
    @property
    def num_joints(self) -> int:
        return len(self.names)

    @property
    def num_channels(self) -> int:
        return int(self._channel_starts[-1])

    def index(self, name: str) -> int:
        """Index of the joint called ``name``; ``KeyError`` naming it if absent."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no joint named {name!r}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def channel_slice(self, joint: int) -> slice:
        """Columns of joint ``joint``'s channels in a ``(F, C)`` channel matrix."""
        return slice(int(self._channel_starts[joint]), int(self._channel_starts[joint + 1]))

    def channel_names(self) -> list[str]:
        """Every column of the channel matrix as ``"Joint.Xrotation"``."""
        return [f"{n}.{c}" for n, chans in zip(self.names, self.channels) for c in chans]

    def rotation_order(self, joint: int) -> str:
        """The joint's rotation channel order as scipy intrinsic axes, e.g. ``"ZXY"``.

        A joint with fewer than three rotation channels gets the missing axes appended
        in X, Y, Z order (their angles are zero, so the order of those is immaterial).
        """
        axes = [c[0] for c in self.channels[joint] if c in ROTATION_CHANNELS]
        axes += [a for a in "XYZ" if a not in axes]
        return "".join(axes)

    def has_positions(self, joint: int) -> bool:
        return any(c in POSITION_CHANNELS for c in self.channels[joint])

    def children(self, joint: int) -> np.ndarray:
        return np.flatnonzero(self.parents == joint)

    def depth(self) -> np.ndarray:
        """Depth of every joint in the hierarchy (roots have depth 0), shape (J,)."""
        d = np.zeros(self.num_joints, dtype=np.intp)
        for i, p in enumerate(self.parents):
            if p >= 0:
                d[i] = d[p] + 1
        return d

    def bone_lengths(self) -> np.ndarray:
        """Length of each joint's rest offset, shape (J,)."""
        return np.linalg.norm(self.offsets, axis=1)

    def same_joints(self, other: Skeleton) -> bool:
        """True when both skeletons have the same joint names and hierarchy."""
        return self.names == other.names and np.array_equal(self.parents, other.parents)

    def copy(self) -> Skeleton:
        return Skeleton(
            list(self.names),
            self.parents.copy(),
            self.offsets.copy(),
            list(self.channels),
            self.end_parents.copy(),
            self.end_offsets.copy(),
        )

    def __repr__(self) -> str:
        return (
            f"Skeleton({self.num_joints} joints, {self.num_channels} channels, "
            f"{len(self.end_parents)} End Sites, root {self.names[0]!r})"
        )
