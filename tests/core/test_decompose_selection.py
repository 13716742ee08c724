"""The suggestion: the fewest components that cover most of the clips' difference in posture
and movement (docs/method.md, section 3)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic_gait import gait

from stylecomp.core.decompose import (
    COVER,
    MIN_GAIN,
    StyleDecomposition,
    difference_coverage,
    suggest_by_difference,
)


@pytest.fixture(scope="module")
def walk_sneak():
    return gait(0.0, frames=150), gait(1.0, frames=120, phase0=0.3)


@pytest.mark.parametrize("k", range(2, 9))
def test_the_suggestion_covers_the_style_at_every_k(walk_sneak, k):
    """The sneak's style (hips, spine, knees, arms) is one source at small k and spread over
    several at larger k; the suggestion follows it and keeps covering it."""
    d = StyleDecomposition(n_components=k).fit(*walk_sneak)
    assert d.suggested_coverage_ == pytest.approx(d.coverage(d.suggested_))
    assert d.suggested_coverage_ >= COVER
    # The fewest: no smaller set of components reaches the share.
    if len(d.suggested_) > 1:
        assert max(d.coverage_) < COVER


def test_a_style_spread_over_several_sources_is_taken_whole(walk_sneak):
    d = StyleDecomposition(n_components=6).fit(*walk_sneak)
    assert len(d.suggested_) >= 2
    single = max(d.coverage_)
    assert single < 0.6 and d.suggested_coverage_ >= COVER
    # The separation rule alone would have taken too little of it.
    assert d.suggested_coverage_ > single + 0.3


def test_raising_k_does_not_make_the_suggestion_worse(walk_sneak):
    covered = [StyleDecomposition(n_components=k).fit(*walk_sneak).suggested_coverage_ for k in range(2, 9)]
    best = np.maximum.accumulate(covered)
    assert np.all(np.array(covered) >= np.minimum(best, COVER) - MIN_GAIN)


def test_components_that_cancel_alone_are_chosen_together():
    """Two parts that each overshoot the difference (coverage below zero alone) but carry it
    exactly together: a rule that looks at components one at a time misses them."""
    d = np.array([1.0, 0.0, 0.0, 0.0])
    parts = np.array(
        [[1.5, 1.0, 0.0, 0.0], [-0.5, -1.0, 0.0, 0.0], [0.1, 0.0, 0.0, 0.0], [0.0, 0.0, 0.2, 0.0]]
    )
    assert difference_coverage(d, parts, [0]) < 0 and difference_coverage(d, parts, [1]) < 0
    assert suggest_by_difference(d, parts) == [0, 1]
    assert difference_coverage(d, parts, [0, 1]) == pytest.approx(1.0)


def test_the_fewest_that_reach_the_share_and_nothing_when_there_is_no_difference():
    d = np.array([1.0, 1.0, 0.0])
    parts = np.array([[0.95, 0.95, 0.0], [0.05, 0.05, 0.0], [0.0, 0.0, 0.3]])
    assert suggest_by_difference(d, parts) == [0]
    assert suggest_by_difference(np.zeros(3), parts) is None
    # Where nothing reaches the share: the smallest set within MIN_GAIN of the best.
    weak = np.array([[0.3, 0.0, 0.0], [0.0, 0.3, 0.0], [0.01, 0.0, 0.0]])
    assert suggest_by_difference(d, weak) == [0, 1]


def test_the_difference_is_the_clips_posture_and_amplitude(walk_sneak):
    d = StyleDecomposition(n_components=5).fit(*walk_sneak)
    n = len(d.difference_) // 4
    column = d.features_.column_names.index("Hips.y")
    h = d.features_.length_scale_
    # The hips are the first point: its x, y, z come first (x and z are zero: root removed).
    assert d.difference_[1] == pytest.approx((d.X_b_[:, column].mean() - d.X_a_[:, column].mean()) / h)
    assert d.difference_[1] < -0.05  # the sneak carries its hips lower
    assert d.difference_[0] == 0.0 and d.difference_[2] == 0.0
    # All k components together nearly reproduce the difference (k = 5 explains most of the data).
    assert d.coverage(range(5)) > 0.9
    assert d.difference_parts_.shape == (5, 4 * n)


def test_clips_that_do_not_differ_fall_back_to_the_separation_rule():
    walk = gait(0.0, frames=90)
    d = StyleDecomposition(n_components=3).fit(walk, walk)
    assert d.suggested_ and d.suggested_coverage_ == 0.0


# ------------------------------------------------------------------ growing k
@pytest.mark.parametrize("base, style", [("walk_old", "walk_angry"), ("walk_tired", "walk_angry")])
def test_k_grows_where_the_suggestion_covers_too_little(mocap_dir, base, style):
    """On the Bandai-Namco walks against the angry one five components' best set covers half
    of the difference; the fit tries up to GROW more and keeps the k that covers most."""
    from stylecomp.core.decompose import GROW
    from stylecomp.io.bvh import load_motion

    clips = [load_motion(mocap_dir / f"bandai1_{name}_001.bvh") for name in (base, style)]
    exact = StyleDecomposition(n_components=5, grow=False).fit(*clips)
    grown = StyleDecomposition(n_components=5).fit(*clips)
    assert exact.n_components_ == 5 and exact.suggested_coverage_ < COVER
    assert 5 < grown.n_components_ <= 5 + GROW
    assert grown.suggested_coverage_ >= exact.suggested_coverage_ + MIN_GAIN
    assert any(f"{grown.n_components_} components instead of 5" in n for n in grown.notes_)
    # Every fitted array has the grown k.
    assert grown.mixing_.shape[1] == grown.sources_a_.shape[1] == len(grown.coverage_) == grown.n_components_
    # The same fit again gives the same arrays (the growth depends on the data and the seed).
    again = StyleDecomposition(n_components=5).fit(*clips)
    assert np.array_equal(again.mixing_, grown.mixing_) and again.suggested_ == grown.suggested_


def test_k_stays_as_asked_where_the_suggestion_covers_the_difference(walk_sneak):
    d = StyleDecomposition(n_components=3).fit(*walk_sneak)
    assert d.n_components_ == 3 and d.suggested_coverage_ >= COVER
    assert not any("components instead of" in n for n in d.notes_)


def test_the_command_line_grows_k_unless_told_exactly(mocap_dir, capsys):
    from stylecomp.cli import main

    pair = [str(mocap_dir / f"bandai1_{n}_001.bvh") for n in ("walk_old", "walk_angry")]
    assert main(["decompose", *pair, "--json"]) == 0
    grown = json.loads(capsys.readouterr().out)
    assert main(["decompose", *pair, "--json", "--exact-k"]) == 0
    exact = json.loads(capsys.readouterr().out)
    assert exact["n_components"] == 5 < grown["n_components"]
