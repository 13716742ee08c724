"""The feet pinned both legs in one pass give the leg-by-leg pinning's result, to rounding.

:func:`stylecomp.core.contacts.pin_feet` gathers both legs' pinned frames once per foot plan
(``FootPlan.pinned_rows``) and solves them together on component-major rows. The reference
here is the pinning as the module defines it, written the plain way: each leg on its own, its
frames and offsets found afresh on every call, its vectors (n, 3) arrays (the code the
one-pass pinning replaced, its two-bone solve included). Both must agree on real rigs
(Bandai-Namco's six channels per joint, CMU's zero-length hips, the bundled samples), on what
the slider really pins (the decoded, bend-eased result at several amounts), with the hips
lowered where a leg cannot reach, with footprints moved towards the base's (``keep``), and on
the stretch of a plan the editor's one-frame path pins.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from paths import MOCAP_DIR, SAMPLE_DIR
from scipy import ndimage

from stylecomp.core.contacts import _PLANE_TRUST, _REACH, UP_AXES, _legs_kinematics, _lower, pin_feet
from stylecomp.core.motion import unroll_quaternions
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, _plan_slice, decompose_pair
from stylecomp.core.quat import cross, qbetween, qconj, qfrom_axis_angle, qmul, qnormalize, qrot, unit
from stylecomp.io.bvh import load_motion

PAIRS = {
    "samples walk + sneak": (SAMPLE_DIR / "walk.bvh", SAMPLE_DIR / "sneak.bvh"),
    "Bandai proud + old": (MOCAP_DIR / "bandai1_walk_proud_001.bvh", MOCAP_DIR / "bandai1_walk_old_001.bvh"),
    # Its feet land under the body: hips lowered, footprints moved at amount 2.
    "Bandai tired + dash": (
        MOCAP_DIR / "bandai1_walk_tired_001.bvh",
        MOCAP_DIR / "bandai1_dash_normal_001.bvh",
    ),
    "CMU 131_01 + 131_02": (MOCAP_DIR / "cmu_131_01.bvh", MOCAP_DIR / "cmu_131_02.bvh"),
}


@functools.cache
def pinned_inputs(name: str):
    """The motions the slider's pinning is given at amounts 0.4, 1 and 2, the foot plan and
    the transfer."""
    paths = PAIRS[name]
    for path in paths:
        if not path.is_file():
            pytest.skip(f"{path.name} absent")
    base, style = (load_motion(p)[:300] for p in paths)
    live = LiveTransfer(decompose_pair(base, style), TransferSettings())
    seen = []
    apply = live.planted_legs.apply

    def capture(motion, plan, *args, **kwargs):
        seen.append(motion)
        return apply(motion, plan, *args, **kwargs)

    live.planted_legs.apply = capture
    for amount in (0.4, 1.0, 2.0):
        live.evaluate(amount)
    return seen, live.plan, live


# ------------------------------------------------------------------ the leg-by-leg reference
def reference_pin_feet(motion, plan, keep=None):
    c = plan.contacts
    if plan.n_intervals == 0 or not np.any(plan.weight > 0):
        return motion
    pos, rot = _legs_kinematics(motion, c.legs)
    goals = [ankle_goal(pos, plan, i, leg, keep) for i, leg in enumerate(c.legs)]
    translations = motion.translations
    if plan.root is not None:
        drop = root_drop(pos, plan, goals)
        if drop is not None:
            translations = _lower(motion, rot, plan.root, drop, UP_AXES[c.up])
            pos = pos - drop[:, None, None] * np.eye(3)[UP_AXES[c.up]]
    rotations = motion.rotations.copy()
    lateral = pos[:, c.legs[0].hip] - pos[:, c.legs[1].hip]
    for i, leg in enumerate(c.legs):
        pin_leg(rotations, pos, rot, motion.skeleton.parents, leg, plan, i, goals[i], lateral)
    changed = [j for leg in c.legs for j in (leg.hip, leg.knee, leg.ankle)]
    rotations[:, changed] = unroll_quaternions(rotations[:, changed])
    return motion.with_arrays(rotations=rotations, translations=translations)


def ankle_goal(pos, plan, index, leg, keep):
    c = plan.contacts
    frames = np.flatnonzero(plan.weight[:, index] > 0)
    base_ankle = c.positions[:, c.points.tolist().index(leg.ankle)]
    return frames, offsets(pos[:, leg.ankle], base_ankle, plan, index, keep)[frames]


def offsets(current, base, plan, foot, keep):
    on = plan.planted[:, foot]
    ids = plan.interval[on, foot]
    sums = np.zeros((plan.n_intervals, 3))
    np.add.at(sums, ids, (current - base)[on])
    counts = np.bincount(ids, minlength=plan.n_intervals)[:, None]
    means = sums / np.maximum(counts, 1)
    if keep is not None:
        means = means * keep[:, None]
    out = means[np.maximum(plan.interval[:, foot], 0)]
    if plan.other is not None:
        between = plan.other[:, foot] >= 0
        m = plan.mix[between, foot, None]
        out[between] = (1.0 - m) * out[between] + m * means[plan.other[between, foot]]
    return out


def root_drop(pos, plan, goals):
    c = plan.contacts
    u = UP_AXES[c.up]
    drop = np.zeros(len(pos))
    for i, (leg, (frames, offset)) in enumerate(zip(c.legs, goals)):
        w = plan.weight[frames, i]
        base_ankle = c.positions[frames, c.points.tolist().index(leg.ankle)]
        goal = pos[frames, leg.ankle] + w[:, None] * (base_ankle + offset - pos[frames, leg.ankle])
        reach = _REACH * (
            np.linalg.norm(pos[frames, leg.knee] - pos[frames, leg.hip], axis=-1)
            + np.linalg.norm(pos[frames, leg.ankle] - pos[frames, leg.knee], axis=-1)
        )
        v = goal - pos[frames, leg.hip]
        vu = v[:, u]
        disc = vu**2 - (np.sum(v * v, axis=-1) - reach**2)
        need = np.where(disc >= 0, -vu - np.sqrt(np.maximum(disc, 0.0)), -vu)
        too_far = np.sum(v * v, axis=-1) > reach**2
        drop[frames] = np.maximum(drop[frames], np.where(too_far, np.maximum(need, 0.0), 0.0))
    if not np.any(drop > 0):
        return None
    r = plan.ramp
    wide = ndimage.maximum_filter1d(drop, 2 * r + 1, mode="nearest")
    return ndimage.gaussian_filter1d(wide, max(r / 2.0, 0.5), mode="nearest")


def pin_leg(rotations, pos, rot, parents, leg, plan, index, goal, lateral):
    c = plan.contacts
    frames, offset = goal
    points = c.points.tolist()
    w = plan.weight[frames, index, None]
    a, b, ankle = pos[frames, leg.hip], pos[frames, leg.knee], pos[frames, leg.ankle]
    target = ankle + w * (c.positions[frames, points.index(leg.ankle)] + offset - ankle)
    r_hip, r_knee = two_bone(a, b, ankle, target, knee_hinge(pos, leg, frames, lateral, c.up))
    ankle_w = rot[frames, leg.ankle]
    if leg.toe is not None and leg.toe in points:
        foot = pos[frames, leg.toe] - ankle
        new_ankle = a + qrot(r_hip, b - a) + qrot(r_knee, ankle - b)
        pin_toe = c.positions[frames, points.index(leg.toe)] + offset
        toe_goal = new_ankle + foot + w * (pin_toe - new_ankle - foot)
        ankle_w = qmul(qbetween(foot, toe_goal - new_ankle), ankle_w)
    for joint, world, r_parent in (
        (leg.hip, qmul(r_hip, rot[frames, leg.hip]), None),
        (leg.knee, qmul(r_knee, rot[frames, leg.knee]), r_hip),
        (leg.ankle, ankle_w, r_knee),
    ):
        parent_w = rot[frames, parents[joint]]
        if r_parent is not None:
            parent_w = qmul(r_parent, parent_w)
        rotations[frames, joint] = qnormalize(qmul(qconj(parent_w), world))


def two_bone(a, b, c, target, hinge):
    """:func:`stylecomp.core.contacts.two_bone_ik` with a hinge, as the pins call it."""
    ab, bc, ac, at = b - a, c - b, c - a, target - a
    l1, l2 = np.linalg.norm(ab, axis=-1), np.linalg.norm(bc, axis=-1)
    eps = 1e-6 * (l1 + l2)
    reach = np.clip(np.linalg.norm(at, axis=-1), np.abs(l1 - l2) + eps, l1 + l2 - eps)
    return two_bone_hinged(ab, bc, ac, at, l1, l2, reach, hinge)


def two_bone_hinged(ab, bc, ac, at, l1, l2, reach, hinge) -> tuple[np.ndarray, np.ndarray]:
    """:func:`two_bone_ik` about a known knee hinge (its parameters; ``reach`` clipped).

    The knee bends in the chain's own plane where the chain is bent forwards about the
    hinge; where it is about straight its plane says nothing, and where it is bent backwards
    (past straight) the wrong thing: the hinge (across the thigh) takes over, continuously.
    Where the shin then lies too far off the hinge's plane to reach (seldom), the chain's own
    plane, turned forwards."""
    h = hinge - np.einsum("nc,nc->n", hinge, ab)[:, None] * ab / np.maximum(l1 * l1, 1e-300)[:, None]
    h /= np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
    # The chain's flexion axis, sized by the sine of its bend, less any backward part.
    own = cross(ab, bc) / np.maximum(l1 * l2, 1e-300)[:, None]
    along = np.einsum("nc,nc->n", own, h)
    axis = unit(own - np.minimum(along, 0.0)[:, None] * h + _PLANE_TRUST * h)
    delta, ok = knee_turn(ab, bc, axis, l1, l2, reach)
    own *= np.where(along < 0.0, -1.0, 1.0)[:, None]  # forwards, for the fallback below
    # Out of the blended axis's range (a shin off the hinge's plane at full reach): the
    # chain's own plane, where every reach is within range.
    if not np.all(ok):
        plane = np.linalg.norm(own, axis=-1) > 1e-9
        swap = ~ok & plane
        axis[swap] = unit(own[swap])
        delta[swap] = knee_turn(ab[swap], bc[swap], axis[swap], l1[swap], l2[swap], reach[swap])[0]
    r1 = qfrom_axis_angle(axis, delta)
    c1 = ab + qrot(r1, bc)
    # The hip turns about the axis so the ankle comes onto the old hip-ankle line (the leg's
    # plane kept), then swings onto the target.
    u = c1 - np.einsum("nc,nc->n", c1, axis)[:, None] * axis
    v = ac - np.einsum("nc,nc->n", ac, axis)[:, None] * axis
    turn = np.arctan2(np.einsum("nc,nc->n", cross(u, v), axis), np.einsum("nc,nc->n", u, v))
    r0 = qfrom_axis_angle(axis, turn)
    swing = qbetween(qrot(r0, c1), at)
    r_hip = qmul(swing, r0)
    return r_hip, qmul(r_hip, r1)


def knee_turn(ab, bc, axis, l1, l2, reach) -> tuple[np.ndarray, np.ndarray]:
    """The turn of the shin about ``axis`` that puts the ankle ``reach`` from the hip, the
    knee then bent forwards about the axis; and where that reach was within range.

    ``|ab + R(delta) bc|^2 = reach^2`` is ``ab . R(delta) bc = (reach^2 - l1^2 - l2^2) / 2``,
    with ``ab . R(delta) bc = p + rho cos(delta - psi)`` (bc split along and across the axis)."""
    par = np.einsum("nc,nc->n", bc, axis)[:, None] * axis
    perp = bc - par
    p = np.einsum("nc,nc->n", ab, par)
    x, y = np.einsum("nc,nc->n", ab, perp), np.einsum("nc,nc->n", ab, cross(axis, perp))
    rho, psi = np.hypot(x, y), np.arctan2(y, x)
    ratio = (0.5 * (reach**2 - l1**2 - l2**2) - p) / np.maximum(rho, 1e-300)
    gap = np.arccos(np.clip(ratio, -1.0, 1.0))
    # Of the two solutions psi +- gap, the one that leaves the knee bent forwards about the
    # axis (in (0, pi)); where both do, the smaller turn.
    bent = np.arctan2(np.einsum("nc,nc->n", cross(ab, bc), axis), np.einsum("nc,nc->n", ab, bc))
    options = (np.stack([psi + gap, psi - gap]) + np.pi) % (2.0 * np.pi) - np.pi
    after = (bent + options + np.pi) % (2.0 * np.pi) - np.pi
    pick = np.argmax(np.where(after >= 0.0, 10.0, 0.0) - np.abs(options), axis=0)
    delta = np.take_along_axis(options, pick[None], axis=0)[0]
    return delta, np.abs(ratio) <= 1.0 + 1e-12


def knee_hinge(pos, leg, frames, lateral, up):
    line = unit(pos[frames, leg.ankle] - pos[frames, leg.hip])
    forward = unit(cross(lateral[frames], np.broadcast_to(np.eye(3)[UP_AXES[up]], line.shape)))
    if leg.toe is not None:
        forward = forward + unit(pos[frames, leg.toe] - pos[frames, leg.ankle])
    across = forward - np.einsum("nc,nc->n", forward, line)[:, None] * line
    return cross(unit(across), line)


# ------------------------------------------------------------------ the comparisons
def assert_same(got, want):
    """The same local rotations (either sign of a quaternion) and translations, to rounding."""
    dot = np.abs(np.einsum("fjc,fjc->fj", got.rotations, want.rotations))
    assert np.abs(dot - 1.0).max() < 1e-12
    np.testing.assert_allclose(got.rotations, want.rotations, rtol=0, atol=1e-12)
    scale = max(1.0, float(np.abs(want.translations).max()))
    np.testing.assert_allclose(got.translations, want.translations, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("name", list(PAIRS))
def test_both_legs_in_one_pass_pin_as_each_on_its_own(name):
    motions, plan, _ = pinned_inputs(name)
    rng = np.random.default_rng(3)
    for motion in motions:
        for keep in (None, np.zeros(plan.n_intervals), rng.uniform(0.0, 1.0, plan.n_intervals)):
            got, want = pin_feet(motion, plan, keep), reference_pin_feet(motion, plan, keep)
            assert got is not motion  # something was pinned
            assert_same(got, want)


def test_the_hips_are_lowered_the_same_where_a_leg_cannot_reach():
    motions, plan, _ = pinned_inputs("Bandai tired + dash")
    # Lifted a tenth of the body's height, the legs cannot reach their footprints: the hips drop.
    assert plan.root is not None
    motion = motions[-1]
    lifted = motion.translations.copy()
    lifted[:, plan.root, UP_AXES[plan.contacts.up]] += 0.1 * plan.contacts.body_height
    motion = motion.with_arrays(translations=lifted)
    got, want = pin_feet(motion, plan), reference_pin_feet(motion, plan)
    assert not np.allclose(got.translations[:, plan.root], lifted[:, plan.root])
    assert_same(got, want)


@pytest.mark.parametrize("name", ["Bandai proud + old", "CMU 131_01 + 131_02"])
def test_a_stretch_of_the_plan_pins_as_the_reference_does(name):
    """The editor's one-frame path pins a stretch of the clip with the plan's stretch."""
    motions, plan, _ = pinned_inputs(name)
    for frames in (slice(0, 40), slice(37, 161), slice(250, 300)):
        stretch = _plan_slice(plan, frames)
        for motion in motions:
            assert_same(pin_feet(motion[frames], stretch), reference_pin_feet(motion[frames], stretch))


@pytest.mark.parametrize("name", ["Bandai proud + old", "Bandai tired + dash"])
def test_the_legs_guard_reports_the_bends_of_what_it_returns(name):
    """The planted legs check every pinning they try by the bends the guard leaves: measured
    only where it eased a joint, they are the eased motion's bends as measured afresh."""
    motions, plan, live = pinned_inputs(name)
    guard, fade = live.leg_guard, 1.0 - plan.weight[:, live.planted_legs.columns] ** 3
    for motion in motions:
        pinned = live.leg_swivel.apply(pin_feet(motion, plan), 8.0, plan.weight)
        eased, bends = guard.apply_measured(pinned, 8.0, fade)
        assert eased is not pinned  # some joint was eased
        np.testing.assert_array_equal(eased.rotations, guard.apply(pinned, 8.0, fade).rotations)
        np.testing.assert_allclose(bends, guard.bends(eased), rtol=0, atol=1e-12)
