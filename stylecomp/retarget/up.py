"""Which axis is up in a clip: found from the body, not assumed.

BVH is Y-up by convention, but clips exported from Z-up tools (3ds Max, Blender without the
axis conversion, some game pipelines) keep Z up. A body's height along the wrong axis is its
depth or width, so every measure that works in the ground plane (the root path, the heading,
foot contacts, the height) goes wrong.

The body says where up is: its legs hang below the translation joint and its spine rises
above it. :func:`detect_up` takes the mean, over the clip, of the vector from the leg ends
to the rest of the body and reports the coordinate axis it lies along. Only numpy and
forward kinematics are used, so ``stylecomp info`` stays free of scipy.
"""

from __future__ import annotations

import numpy as np

from stylecomp.core.kinematics import point_parents, world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.trajectory import find_translation_joint

AXES = "xyz"

# Below this share of the body vector along its axis the clip does not say (a body lying
# diagonally, a skeleton without legs): the BVH convention, Y, is used and the caller told.
MIN_CONFIDENCE = 0.6

# Frames looked at: the mean direction settles long before, and a long take stays cheap.
_SAMPLE_FRAMES = 120


def _sample(motion: Motion) -> Motion:
    if motion.num_frames <= _SAMPLE_FRAMES:
        return motion
    return motion[np.linspace(0, motion.num_frames - 1, _SAMPLE_FRAMES).round().astype(int)]


def detect_up(motion: Motion) -> tuple[str, float]:
    """The clip's up axis and how clearly the body shows it.

    The points below the translation joint are split into the branch that holds most of them
    (the spine, arms and head) and the rest (the legs); on each frame the body's up vector
    runs from the mean of the legs' ends to the mean of that main branch, and each frame
    votes for the coordinate axis it lies nearest. A skeleton whose translation
    joint does not branch is measured from its lowest end to its other points.

    Parameters
    ----------
    motion : Motion

    Returns
    -------
    axis : {"x", "y", "z"}
        The coordinate axis the body's up direction lies nearest; ``"y"`` when the clip has
        no frames or the confidence is below :data:`MIN_CONFIDENCE`.
    confidence : float
        0 to 1: the fraction of frames whose body vector lies nearest that axis, times the
        vector's mean share along it (1 for a body upright along the axis on every frame).
    """
    if motion.num_frames == 0:
        return "y", 0.0
    sample = _sample(motion)
    sk = sample.skeleton
    points = world_positions(sample, end_sites=True)
    parents = point_parents(sk)
    n = len(parents)
    h = find_translation_joint(sample)
    # Which child branch of the translation joint each point lies in (-1: not below it).
    branch = np.full(n, -1)
    for p in range(n):
        q = parents[p]
        if q == h:
            branch[p] = p
        elif q >= 0 and branch[q] >= 0:
            branch[p] = branch[q]
    has_child = np.zeros(n, bool)
    has_child[parents[parents >= 0]] = True
    below = branch >= 0
    if not below.any():
        return "y", 0.0
    counts = np.bincount(branch[below], minlength=n)
    main = int(np.argmax(counts))
    upper = below & (branch == main)
    ends = below & (branch != main) & ~has_child
    rel = points - points[:, h : h + 1]
    if ends.any():
        v = rel[:, upper].mean(axis=1) - rel[:, ends].mean(axis=1)  # (S, 3)
    else:
        v = rel[:, below].mean(axis=1)
    # Each frame votes for the axis its body vector lies along; the most votes win, so a
    # stretch of lying down or a cartwheel does not turn a standing clip on its side.
    norm = np.linalg.norm(v, axis=-1)
    moving = norm > 0
    if not moving.any():
        return "y", 0.0
    share = np.abs(v[moving]) / norm[moving, None]
    votes = np.bincount(np.argmax(share, axis=1), minlength=3)
    axis = int(np.argmax(votes))
    confidence = float(votes[axis] / moving.sum() * share[:, axis].mean())
    if confidence < MIN_CONFIDENCE:
        return "y", confidence
    return AXES[axis], confidence


def resolve_up(given: str | None, motion: Motion) -> str:
    """``given`` if it names an axis, else the detected one (``None`` or ``"auto"``)."""
    if given not in (None, "auto"):
        return given
    return detect_up(motion)[0]
