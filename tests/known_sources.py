"""Known independent sources mixed into a motion, for testing the decomposition as
scikit-learn's test_fastica.py does: the true sources are known, so the recovered ones can be
compared with them."""

from __future__ import annotations

import numpy as np

from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton

SIX = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")


def known_sources(n_a: int = 300, n_b: int = 300, seed: int = 7) -> np.ndarray:
    """Four independent non-Gaussian sources over the joined frames, shape (n_a + n_b, 4).

    Like scikit-learn's test_fastica: a square wave, a heavy-tailed noise, a sawtooth, and a
    step that is low over clip A and high over clip B (the "style" that tells them apart).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n_a + n_b)
    square = np.sign(np.sin(2 * np.pi * t / 37.0))
    heavy = rng.laplace(size=len(t))
    saw = (t % 23) / 23.0
    step = np.r_[np.zeros(n_a), np.ones(n_b)] + 0.1 * rng.uniform(-1, 1, len(t))
    s = np.stack([square, heavy, saw, step], axis=1)
    return (s - s.mean(axis=0)) / s.std(axis=0)


def mixed_motion(sources: np.ndarray, mixing: np.ndarray) -> Motion:
    """A chain of six-channel joints whose local translations are ``offset + mixing @ sources``.

    Every rotation is the identity, so the world positions, and with them the ``points``
    data matrix, are linear in the sources: a motion-shaped version of ``X = S A^T``.

    Parameters
    ----------
    sources : (F, k)
    mixing : (J - 1, 3, k) what each source adds to each non-root joint's translation (cm)
    """
    n = mixing.shape[0] + 1
    names = ["Hips"] + [f"Bone{i}" for i in range(1, n)]
    parents = [-1] + list(range(n - 1))
    offsets = [(0.0, 90.0, 0.0)] + [(0.0, 10.0, 0.0)] * (n - 1)
    sk = Skeleton(names, parents, offsets, [SIX] * n, [n - 1], [(0.0, 5.0, 0.0)])
    f = len(sources)
    translations = np.broadcast_to(sk.offsets, (f, n, 3)).copy()
    translations[:, 1:] += np.einsum("jck,fk->fjc", mixing, sources)
    rotations = np.zeros((f, n, 4))
    rotations[..., 3] = 1.0
    return Motion(sk, 1.0 / 30.0, rotations, translations)


def known_mixture(n_a=300, n_b=300):
    """Clips A and B of :func:`mixed_motion`, and the true sources in canonical order.

    Each source moves the joints' world positions by the running sum of what it adds to the
    translations along the chain; sorting the sources by that size (their variance share,
    as they have unit variance) gives the order the decomposition must report.
    """
    s = known_sources(n_a, n_b)
    rng = np.random.default_rng(3)
    mixing = rng.normal(size=(8, 3, 4)) * np.array([4.0, 3.0, 2.0, 1.0])
    motion = mixed_motion(s, mixing)
    world_mixing = np.cumsum(mixing, axis=0).reshape(-1, 4)
    order = np.argsort(-np.linalg.norm(world_mixing, axis=0))
    return motion[:n_a], motion[n_a:], s[:, order]
