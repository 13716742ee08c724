"""The branching joints' best-fit rotation is scipy's, frame by frame.

The solve fits a rotation to several bones at once (hips, chest) for every frame in one
batch (:func:`stylecomp.core.ik._kabsch`, a polar iteration with the SVD for what it does not
suit). scipy's ``Rotation.align_vectors`` is the same least-squares problem solved one frame
at a time: both must agree wherever the answer is unique, including the sets a hip's bones
make (three in one plane, as Bandai-Namco's) and fits a reflection would serve better.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stylecomp.core.ik import _kabsch
from stylecomp.core.quat import qbetween


def scipy_fit(current: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Per frame, the rotation that best turns ``current`` onto ``goal`` (F, K, 3), (F, 4)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # poorly defined sets are left out of the comparison
        return np.array([Rotation.align_vectors(g, c)[0].as_quat() for c, g in zip(current, goal)])


def same_rotation(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Largest difference of each pair of rotations (F,), whatever the quaternions' signs."""
    return np.minimum(np.abs(p - q).max(axis=-1), np.abs(p + q).max(axis=-1))


def sets(kind: str, frames: int = 400, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Vectors (F, K, 3) and their noisy rotated images."""
    rng = np.random.default_rng(seed)
    current = rng.normal(size=(frames, 3, 3))
    if kind == "plane":  # a hip's three bones in one plane
        current[:, :, 2] = 0.0
        tilt = Rotation.random(frames, random_state=seed).as_matrix()
        current = np.einsum("fij,fkj->fki", tilt, current)
    if kind == "two":
        current = current[:, :2]
    turn = Rotation.random(frames, random_state=seed + 1).as_matrix()
    noise = {"close": 0.05, "plane": 0.2, "two": 0.2, "loose": 2.0}[kind]
    goal = np.einsum("fij,fkj->fki", turn, current) + noise * rng.normal(size=current.shape)
    return current, goal


@pytest.mark.parametrize("kind", ["close", "plane", "two", "loose"])
def test_the_fit_is_scipys_align_vectors(kind):
    current, goal = sets(kind)
    if kind == "loose":  # the noise is as large as the vectors: many frames fit a reflection best
        h = goal.transpose(0, 2, 1) @ current
        assert np.mean(np.linalg.det(h) < 0) > 0.2
    assert same_rotation(_kabsch(current, goal), scipy_fit(current, goal)).max() < 1e-9


def test_collinear_vectors_swing():
    """Bones along one line leave the twist about it undetermined: the fit swings the line."""
    rng = np.random.default_rng(3)
    line = rng.normal(size=(50, 1, 3))
    current = line * np.array([1.0, 2.0, 0.5])[:, None]
    goal = Rotation.random(50, random_state=4).apply(line[:, 0])[:, None] * np.array([1.0, 2.0, 0.5])[:, None]
    swing = qbetween(current.sum(axis=1), goal.sum(axis=1))
    assert same_rotation(_kabsch(current, goal), swing).max() < 1e-12


def test_a_batch_mixing_every_kind_matches_frame_by_frame():
    """Frames the polar iteration takes and frames left for the SVD, in one batch."""
    parts = [sets(kind, 60, seed=5) for kind in ("close", "plane", "loose")]
    current = np.concatenate([c for c, _ in parts])
    goal = np.concatenate([g for _, g in parts])
    current[::7] = current[::7, :1] * np.array([1.0, -1.0, 3.0])[:, None]  # collinear frames
    fit = _kabsch(current, goal)
    for f in range(len(current)):
        assert same_rotation(fit[f : f + 1], _kabsch(current[f : f + 1], goal[f : f + 1])).max() < 1e-12
    unique = np.ones(len(current), dtype=bool)
    unique[::7] = False
    assert same_rotation(fit[unique], scipy_fit(current[unique], goal[unique])).max() < 1e-9
