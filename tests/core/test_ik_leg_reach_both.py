"""Both legs' targets met in one pass give the leg-by-leg result, to rounding.

:func:`stylecomp.core.ik.reach_leg_targets` moves both legs' knee targets at once on
component-major rows. The reference here is the same rule written leg by leg on (F, 3)
arrays (the code the one-pass version replaced). Both must agree on what the decoder really
gives it: the targets of transfers on real rigs (Bandai-Namco, CMU with its zero-length hips,
the bundled samples) at several amounts, with the pins' weights and without, and where the
targets already meet the bones (a clip decoded onto itself: exactly unchanged).
"""

from __future__ import annotations

import numpy as np
import pytest
from paths import MOCAP_DIR, SAMPLE_DIR

from stylecomp.core import features, ik
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.quat import cross, unit
from stylecomp.io.bvh import load_motion

PAIRS = {
    "samples walk + sneak": (SAMPLE_DIR / "walk.bvh", SAMPLE_DIR / "sneak.bvh"),
    "Bandai proud + old": (MOCAP_DIR / "bandai1_walk_proud_001.bvh", MOCAP_DIR / "bandai1_walk_old_001.bvh"),
    "CMU 131_01 + 131_02": (MOCAP_DIR / "cmu_131_01.bvh", MOCAP_DIR / "cmu_131_02.bvh"),
}


def leg_by_leg(targets, reference, legs, below, weight=None):
    """:func:`stylecomp.core.ik.reach_leg_targets`, one leg at a time on (F, 3) arrays."""

    def off_line(v, e):
        return v - np.sum(v * e, axis=-1, keepdims=True) * e

    out = targets.copy()
    right = unit(targets[:, legs[1].hip] - targets[:, legs[0].hip]) if len(legs) == 2 else None
    for leg in legs:
        h, k, a = leg.hip, leg.knee, leg.ankle
        l1 = np.linalg.norm(reference[:, k] - reference[:, h], axis=-1)
        l2 = np.linalg.norm(reference[:, a] - reference[:, k], axis=-1)
        hip, knee, ankle = out[:, h], out[:, k], out[:, a]
        span = ankle - hip
        r = np.linalg.norm(span, axis=-1)
        e = span / np.maximum(r, 1e-12)[:, None]
        eps = 1e-6 * (l1 + l2)
        soft = ik.SOFT_REACH * (l1 + l2)  # soft reach: eased towards the limit, not clamped
        start = l1 + l2 - soft
        r_soft = np.where(r > start, start + soft * (1.0 - np.exp(-np.maximum(r - start, 0.0) / soft)), r)
        rc = np.clip(r_soft, np.abs(l1 - l2) + eps, l1 + l2 - eps)
        along = (l1**2 - l2**2 + rc**2) / (2.0 * rc)
        up = np.sqrt(np.maximum(l1**2 - along**2, 0.0))
        ref_e = reference[:, a] - reference[:, h]
        ref_e = ref_e / np.maximum(np.linalg.norm(ref_e, axis=-1), 1e-12)[:, None]
        fallback = off_line(reference[:, k] - reference[:, h], ref_e)
        meets = (np.abs(np.linalg.norm(knee - hip, axis=-1) - l1) <= ik._LENGTH_RTOL * l1) & (
            np.abs(np.linalg.norm(ankle - knee, axis=-1) - l2) <= ik._LENGTH_RTOL * l2
        )
        if right is not None:
            forward = unit(cross(right, e))
            behind = np.minimum(np.sum((knee - hip) * forward, axis=-1), 0.0)
            behind[meets] = 0.0
            out[:, k] = knee = knee - 2.0 * behind[:, None] * forward
        bend = off_line(knee - hip, e)
        bend = off_line(bend + 2.0 * fallback, e)
        if right is not None:
            bend = bend - 2.0 * np.minimum(np.sum(bend * forward, axis=-1, keepdims=True), 0.0) * forward
        bend = bend / np.maximum(np.linalg.norm(bend, axis=-1), 1e-12)[:, None]
        w = np.where(meets, 0.0, 1.0 if weight is None or a not in weight else weight[a])[:, None]
        out[:, k] = knee + w * (hip + along[:, None] * e + up[:, None] * bend - knee)
        out[:, below[a]] += (w * (rc - r)[:, None] * e)[:, None, :]
    return out


@pytest.mark.parametrize("name", list(PAIRS))
def test_both_legs_reach_as_each_on_its_own(name, monkeypatch):
    paths = PAIRS[name]
    for path in paths:
        if not path.is_file():
            pytest.skip(f"{path.name} absent")
    base, style = (load_motion(p)[:300] for p in paths)
    live = LiveTransfer(decompose_pair(base, style), TransferSettings())
    calls = []
    monkeypatch.setattr(
        features,
        "reach_leg_targets",
        lambda *args, **kwargs: calls.append((args, kwargs)) or ik.reach_leg_targets(*args, **kwargs),
    )
    for amount in (0.4, 1.0, 2.0):
        live.evaluate(amount)
    assert len(calls) == 3
    for (targets, reference, legs, below), kwargs in calls:
        scale = float(np.abs(reference).max())
        for weight in (kwargs.get("weight"), None):
            got = ik.reach_leg_targets(targets, reference, legs, below, weight=weight)
            want = leg_by_leg(targets, reference, legs, below, weight=weight)
            assert np.abs(got - targets).max() > 1e-6 * scale  # the knees did move
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
        # Targets the bones meet already stay exactly as they are.
        assert np.array_equal(ik.reach_leg_targets(reference, reference, legs, below), reference)
