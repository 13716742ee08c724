"""Does the style arrive, and does the content stay? Transfers between real clips, measured.

Built on the Bandai-Namco clips in ``../shared/mocap`` (one actor: walks in five styles, runs
in three, a dash, a backward walk; 30 fps) and the CMU 131 pair (another rig, 120 fps, no
style labels). Every transfer uses the defaults (``stylecomp transfer BASE STYLE``); runs
given a walk's style are also made with ``--neutral`` (the normal walk), where the engine
has it. Run from the project root::

    python benchmarks/eval_styles.py            # the summary table
    python benchmarks/eval_styles.py --pairs    # and one row per transfer
    python benchmarks/eval_styles.py --check    # the classifiers' own leave-one-half-out check
    python benchmarks/eval_styles.py --other-actor   # style (and neutral) clips by another actor
    python benchmarks/eval_styles.py --no-feet  # the feet not kept (the transfer alone)

Groups of transfers
-------------------
walk <- walk
    every Bandai walk (normal, old, tired, proud, angry) given each other walk's style (20).
run <- walk
    each run (normal, old, tired) given each walk style other than normal and its own (10).
run <- walk, --neutral
    the same with the normal walk as NEUTRAL: the style is the change from the normal walk to
    the style walk, applied to the run.
CMU
    131_01 and 131_02, both ways: no classifier, the other measures only.

``--other-actor``
    the style clip (and the neutral) of every Bandai transfer as another actor's take on the
    same joints: legs 12 % longer, the other bones 4 % (``tests/retarget_rigs.py``,
    ``other_actor``), put onto the base's skeleton as ``stylecomp transfer`` does
    (:func:`stylecomp.retarget.solve.style_onto_base`). The classifiers are trained on the
    clips as they are.

Measures
--------
The two classifiers see a clip through features of its *posture*: the root-removed,
heading-aligned joint positions (the translation joint's subtree) divided by the body
height, over windows of one second (a clip shorter than that is one window). Per window:
the mean pose (every joint's mean x, y, z), each joint's amplitude (RMS distance from its
mean position) and the fraction of frames in flight (both ankles more than 4 % of the body
height above their own low level, the 5th percentile). Features are standardised and fed to
scikit-learn's multinomial logistic regression (C = 1). A clip's probability is the mean of
its windows'.

``P(style)``
    the style classifier: labels normal, old, tired, proud, angry, from every Bandai clip
    (walks, runs, the dash and the backward walk) by the style in its name. Trained on the
    source clips only, never on a result. ``named``: the target style has the largest P.
``P(kind)``
    the walk/run classifier: walks (and the backward walk) against runs (and the dash),
    same features; for a run base, P(run) of the result.
``foot r``
    Pearson correlation over time of each ankle's height, result against base, mean of the
    two: the result steps when the base steps.
``skate``, ``jerk``
    the quality report's ratios against the base.
``held``
    the share of base frames on which the style clip's time advances by less than 0.2 of a
    frame (the style is held still); ``-`` where there is no warp.
``bend``
    the largest bend of any joint (the angle between its bone and its longest child bone)
    in the result beyond the largest that joint has in any input clip, degrees
    (:func:`stylecomp.core.bends.bend_excess`; the translation joint, whose "bone" from a
    static ground node is the global path, is not measured).
``exact``
    root path, bone lengths (1e-9), frames and frame time kept exactly in every transfer.

Honest limits: one actor and one take per style and content, so the style classifier learns
this actor's five takes; its leave-one-half-out check (``--check``) tells halves of one take
apart from other takes, which is far easier than recognising a style in another actor. The
probabilities say whether a result moved towards the style take in the features the
classifier uses (posture and amplitudes), nothing about whether it looks natural.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from _harness import MOCAP, ROOT

from stylecomp.core.bends import bend_excess
from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.postprocess import subtree
from stylecomp.core.trajectory import body_height, find_translation_joint, remove_root_motion
from stylecomp.io.bvh import load_motion

STYLES = ("normal", "old", "tired", "proud", "angry")
WALKS = [f"walk_{s}" for s in STYLES]
RUNS = ["run_normal", "run_old", "run_tired"]
OTHER = ["dash_normal", "walk-back_normal"]
WINDOW_SECONDS = 1.0
HOP_SECONDS = 0.25
FLIGHT_HEIGHT = 0.04
HELD_RATE = 0.2


def load(name: str):
    return load_motion(MOCAP / f"bandai1_{name}_001.bvh")


# ============================================================================ features
def _body_points(motion) -> tuple[np.ndarray, float]:
    """Root-removed, heading-aligned positions of the translation joint's subtree / height."""
    joint = find_translation_joint(motion)
    local, _ = remove_root_motion(motion, joint=joint)
    inside = np.flatnonzero(subtree(motion.skeleton, joint))
    h = body_height(motion)
    return world_positions(local)[:, inside] / h, h


def _flight(motion, h: float) -> np.ndarray:
    """Per frame: both ankles above their own low level (the 5th percentile) + 4 % of h."""
    from stylecomp.core.contacts import find_legs

    legs = find_legs(motion)
    y = world_positions(motion)[:, [legs[0].ankle, legs[1].ankle], 1]
    floor = np.percentile(y, 5, axis=0)
    return np.all(y - floor > FLIGHT_HEIGHT * h, axis=1)


def window_features(motion) -> np.ndarray:
    """Features of every one-second window (hop 0.25 s), shape (W, n)."""
    points, h = _body_points(motion)
    flight = _flight(motion, h)
    n = len(points)
    width = max(2, int(round(WINDOW_SECONDS * motion.fps)))
    hop = max(1, int(round(HOP_SECONDS * motion.fps)))
    starts = [0] if n <= width else list(range(0, n - width + 1, hop))
    rows = []
    for s in starts:
        p = points[s : s + width]
        mean = p.mean(axis=0)
        amp = np.sqrt(np.mean(np.sum((p - mean) ** 2, axis=-1), axis=0))
        rows.append(np.concatenate([mean.reshape(-1), amp, [flight[s : s + width].mean()]]))
    return np.array(rows)


@dataclass
class Classifier:
    """Standardised features, multinomial logistic regression; P of a clip = mean over windows."""

    labels: list[str]
    columns: slice = field(default_factory=lambda: slice(None))
    model: object = field(default=None)

    def fit(self, features: list[np.ndarray], labels: list[str]) -> Classifier:
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        X = np.concatenate(features)[:, self.columns]
        y = np.concatenate([[lab] * len(f) for f, lab in zip(features, labels)])
        # Every clip weighs the same, however many windows it has (a 24-frame run has one).
        w = np.concatenate([np.full(len(f), 1.0 / len(f)) for f in features])
        self.model = make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=5000))
        self.model.fit(X, y, logisticregression__sample_weight=w * len(features))
        return self

    def proba(self, features: np.ndarray) -> dict[str, float]:
        p = self.model.predict_proba(features[:, self.columns]).mean(axis=0)
        return {str(c): float(v) for c, v in zip(self.model.classes_, p)}


def style_of(name: str) -> str:
    return name.split("_")[1]


def kind_of(name: str) -> str:
    return "run" if name.startswith(("run", "dash")) else "walk"


def train(clips: dict[str, object]) -> tuple[Classifier, Classifier]:
    names = list(clips)
    feats = [window_features(clips[n]) for n in names]
    style = Classifier(list(STYLES)).fit(feats, [style_of(n) for n in names])
    kind = Classifier(["walk", "run"], kind_columns(clips[names[0]])).fit(feats, [kind_of(n) for n in names])
    return style, kind


def kind_columns(motion) -> slice:
    """The walk/run classifier's columns: the amplitudes and the flight share, not the mean
    pose. Whether a body walks or runs is how it moves; its carriage is the style's."""
    joints = int(subtree(motion.skeleton, find_translation_joint(motion)).sum())
    return slice(3 * joints, None)


def leave_one_half_out(clips: dict[str, object]) -> list[str]:
    """Each clip's halves classified by classifiers trained on everything else."""
    halves = {}
    for name, m in clips.items():
        mid = m.num_frames // 2
        halves[(name, 0)], halves[(name, 1)] = window_features(m[:mid]), window_features(m[mid:])
    lines, right_style, right_kind = [], 0, 0
    for key, feats in halves.items():
        rest = [k for k in halves if k != key]
        style = Classifier(list(STYLES)).fit([halves[k] for k in rest], [style_of(k[0]) for k in rest])
        kind = Classifier(["walk", "run"], kind_columns(clips[key[0]])).fit(
            [halves[k] for k in rest], [kind_of(k[0]) for k in rest]
        )
        ps, pk = style.proba(feats), kind.proba(feats)
        got = max(ps, key=ps.get)
        right_style += got == style_of(key[0])
        right_kind += max(pk, key=pk.get) == kind_of(key[0])
        lines.append(
            f"| {key[0]} half {key[1] + 1} | {style_of(key[0])} | {got} | "
            f"{ps.get(style_of(key[0]), 0.0):.2f} | {pk[kind_of(key[0])]:.2f} |"
        )
    head = ["| held-out half | style | named | P(style) | P(kind) |", "| --- | --- | --- | ---: | ---: |"]
    tail = [
        "",
        f"style named right for {right_style} of {len(halves)} halves, walk/run for "
        f"{right_kind} of {len(halves)}",
    ]
    return head + lines + tail


# ============================================================================ measures
def bend_past(result, inputs) -> tuple[float, str]:
    """The worst joint's bend past the largest any input has (degrees) and its name.

    :func:`stylecomp.core.bends.bend_excess`, the measure the report and
    ``bench_joints.py`` use: the translation joint is not measured (its "bone" from a
    static ground node is the global path, not a limb), nor joints above it.
    """
    ex = bend_excess(result, inputs)
    return float(ex["degrees"]), str(ex["joint"])


def foot_correlation(result, base) -> float:
    from stylecomp.core.contacts import find_legs

    legs = find_legs(base)
    idx = [legs[0].ankle, legs[1].ankle]
    yr, yb = world_positions(result)[:, idx, 1], world_positions(base)[:, idx, 1]
    return float(np.mean([np.corrcoef(yr[:, i], yb[:, i])[0, 1] for i in range(2)]))


def held_share(style_time: np.ndarray | None) -> float | None:
    if style_time is None or len(style_time) < 2:
        return None
    return float(np.mean(np.abs(np.diff(style_time)) < HELD_RATE))


@dataclass
class Row:
    group: str
    base: str
    style: str
    target: str | None
    p_style: float | None
    named: bool | None
    p_kind: float | None
    foot_r: float
    skate: float | None
    jerk: float
    held: float | None
    bend: float
    bend_joint: str
    exact: bool
    components: str
    coverage: float | None


def exact(report: dict) -> bool:
    return (
        report["frames"]["kept"]
        and report["frame_time"]["kept"]
        and report["root_path"]["max_deviation_percent_height"] < 1e-6
        and report["bone_length"]["max_relative_error"] < 1e-9
    )


def measure(group, base_name, style_name, result, inputs, style_clf, kind_clf, target_kind):
    motion, report = result.motion, result.report
    base = inputs[0]
    p_style = named = p_kind = None
    target = style_of(style_name) if style_clf is not None else None
    if style_clf is not None:
        feats = window_features(motion)
        ps = style_clf.proba(feats)
        p_style, named = ps.get(target, 0.0), max(ps, key=ps.get) == target
        if target_kind is not None:
            p_kind = kind_clf.proba(feats)[target_kind]
    bend, joint = bend_past(motion, inputs)
    warp = result.warp
    comps = ",".join(str(c["index"]) for c in report["components"])
    cov = report.get("selection", {}).get("coverage") if isinstance(report.get("selection"), dict) else None
    skate = (report.get("foot_skating") or {}).get("ratio")
    return Row(
        group,
        base_name,
        style_name,
        target,
        p_style,
        named,
        p_kind,
        foot_correlation(motion, base),
        skate,
        report["jerk"]["ratio"],
        held_share(None if warp is None else warp.style_time),
        bend,
        joint,
        exact(report),
        comps,
        cov,
    )


#: What every transfer here is made with besides the defaults (``--no-feet``: feet not kept).
SETTINGS: dict = {}


def settings(**kwargs) -> TransferSettings:
    """The defaults, with :data:`SETTINGS` and ``kwargs``."""
    return TransferSettings(**{**SETTINGS, **kwargs})


def neutral_transfer(base, style, neutral):
    """The engine's three-clip transfer, if this revision has it (else None)."""
    from stylecomp.core import pipeline

    fn = getattr(pipeline, "transfer_with_neutral", None)
    return None if fn is None else fn(base, style, neutral, settings())


def other_actors(clips) -> Callable:
    """``onto(base, name)``: the clip ``name`` as another actor's take, on ``base``'s skeleton."""
    sys.path.insert(0, str(ROOT / "tests"))
    from retarget_rigs import other_actor

    from stylecomp.retarget.solve import style_onto_base

    takes = {n: other_actor(m) for n, m in clips.items()}
    return lambda base, name: style_onto_base(base, takes[name])[0]


def run_all(clips, style_clf, kind_clf, onto: Callable | None = None) -> list[Row]:
    """Every transfer of the groups; ``onto(base, name)`` gives the style (and neutral) clip
    ``name`` for ``base`` (default: the clip as it is)."""
    if onto is None:
        onto = lambda base, name: clips[name]  # noqa: E731
    rows = []
    for b in WALKS:
        for s in WALKS:
            if s == b:
                continue
            style = onto(clips[b], s)
            decomp = decompose_pair(clips[b], style)
            result = LiveTransfer(decomp, settings()).result()
            rows.append(measure("walk <- walk", b, s, result, [clips[b], style], style_clf, kind_clf, None))
    for b in RUNS:
        for s in WALKS[1:]:
            if style_of(s) == style_of(b):
                continue
            style, neutral = onto(clips[b], s), onto(clips[b], "walk_normal")
            decomp = decompose_pair(clips[b], style)
            result = LiveTransfer(decomp, settings()).result()
            rows.append(measure("run <- walk", b, s, result, [clips[b], style], style_clf, kind_clf, "run"))
            result = neutral_transfer(clips[b], style, neutral)
            if result is not None:
                rows.append(
                    measure(
                        "run <- walk, --neutral walk_normal",
                        b,
                        s,
                        result,
                        [clips[b], style, neutral],
                        style_clf,
                        kind_clf,
                        "run",
                    )
                )
    cmu = [load_motion(MOCAP / f"cmu_131_0{i}.bvh") for i in (1, 2)]
    decomp = decompose_pair(*cmu)
    for direction, (b, s) in (("a_gets_b", (0, 1)), ("b_gets_a", (1, 0))):
        result = LiveTransfer(decomp, settings(direction=direction)).result()
        rows.append(
            measure("CMU 131", f"131_0{b + 1}", f"131_0{s + 1}", result, [cmu[b], cmu[s]], None, None, None)
        )
    return rows


def _fmt(v, spec=".2f", none="-"):
    return none if v is None else format(v, spec)


def summary(rows: list[Row]) -> list[str]:
    out = [
        "| transfers | n | named | mean P(style) | mean P(run) | foot r (min) | skate (max) | jerk (max) "
        "| held (max) | bend past inputs (max) | exact |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | --- |",
    ]
    for group in dict.fromkeys(r.group for r in rows):
        rs = [r for r in rows if r.group == group]
        named = [r.named for r in rs if r.named is not None]
        ps = [r.p_style for r in rs if r.p_style is not None]
        pk = [r.p_kind for r in rs if r.p_kind is not None]
        sk = [r.skate for r in rs if r.skate is not None]
        held = [r.held for r in rs if r.held is not None]
        worst = max(rs, key=lambda r: r.bend)
        out.append(
            f"| {group} | {len(rs)} | {f'{100 * np.mean(named):.0f} %' if named else '-'} "
            f"| {_fmt(np.mean(ps) if ps else None)} | {_fmt(np.mean(pk) if pk else None)} "
            f"| {np.mean([r.foot_r for r in rs]):.3f} ({min(r.foot_r for r in rs):.3f}) "
            f"| {np.mean(sk):.2f} ({max(sk):.2f}) | {np.mean([r.jerk for r in rs]):.2f} "
            f"({max(r.jerk for r in rs):.2f}) "
            f"| {_fmt(np.mean(held) if held else None, '.0%')} ({_fmt(max(held) if held else None, '.0%')}) "
            f"| {worst.bend:+.0f} deg ({worst.bend_joint}) | {'yes' if all(r.exact for r in rs) else 'NO'} |"
        )
    return out


def per_pair(rows: list[Row]) -> list[str]:
    out = [
        "| transfers | base | style | k* | covers | P(style) | named | P(run) | foot r | skate | jerk | held "
        "| bend past |",
        "| --- | --- | --- | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        out.append(
            f"| {r.group} | {r.base} | {r.style} | {r.components} | {_fmt(r.coverage, '.0%')} "
            f"| {_fmt(r.p_style)} | {'' if r.named is None else ('yes' if r.named else 'no')} "
            f"| {_fmt(r.p_kind)} | {r.foot_r:.3f} | {_fmt(r.skate)} | {r.jerk:.2f} "
            f"| {_fmt(r.held, '.0%')} | {r.bend:+.0f} {r.bend_joint} |"
        )
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", action="store_true", help="also print one row per transfer")
    parser.add_argument(
        "--check", action="store_true", help="print the classifiers' leave-one-half-out check"
    )
    parser.add_argument(
        "--other-actor",
        action="store_true",
        help="style and neutral clips as another actor's takes (bones scaled), put onto the base's",
    )
    parser.add_argument(
        "--no-feet", action="store_true", help="transfers without the feet kept (keep_feet=False)"
    )
    args = parser.parse_args(argv)
    if args.no_feet:
        SETTINGS["keep_feet"] = False
    if not MOCAP.is_dir():
        print(f"no clips: {MOCAP} is absent", file=sys.stderr)
        return 1
    clips = {n: load(n) for n in WALKS + RUNS + OTHER}
    if args.check:
        print("\n".join(leave_one_half_out(clips)))
        print()
    style_clf, kind_clf = train(clips)
    rows = run_all(clips, style_clf, kind_clf, other_actors(clips) if args.other_actor else None)
    print("\n".join(summary(rows)))
    if args.pairs:
        print()
        print("\n".join(per_pair(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
