"""``stylecomp decompose``: split two clips into style components and print them.

For every component: its share of the joined clips' variance, how strongly it separates the
two clips (0 = not at all, 1 = never overlapping), the share of the clips' difference in
posture and movement it covers alone, whether it carries the gait cycle both clips share
(a transfer keeps the base's cycle of it) and whether it is suggested as the style; then what
share of the difference the suggested set covers together. ``--json`` prints the same as JSON for scripts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from stylecomp.commands._engine import (
    add_decomposition_arguments,
    decomposition_options,
    split_reference,
    warn,
)
from stylecomp.commands._retarget import add_retarget_arguments, style_onto_base
from stylecomp.commands._retarget import describe as describe_retarget

HELP = "split two clips into style components and print them"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("a", type=Path, metavar="A.bvh", help="clip A")
    parser.add_argument("b", type=Path, metavar="B.bvh", help="clip B (resampled to A's rate if needed)")
    add_decomposition_arguments(parser)
    add_retarget_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    from stylecomp.core.decompose import StyleDecomposition
    from stylecomp.core.reference import describe as describe_reference
    from stylecomp.io.bvh import load_motion

    options = decomposition_options(args)
    a, b = load_motion(args.a), load_motion(args.b)
    # A reference pose before the motion (a T-pose frame) is not decomposed, as in transfer.
    (a, lead_a), (b, lead_b) = split_reference(a), split_reference(b)
    # Clip B on another skeleton (or up axis) is put onto A's first (issue 13).
    b, options["up"], retargeted = style_onto_base(a, b, args, args.b, args.a)
    decomp = StyleDecomposition(**options).fit(a, b)
    summary = describe(decomp, args.a, args.b)
    summary["notes"] = [
        describe_reference(n, path.name) for n, path in ((lead_a, args.a), (lead_b, args.b)) if n
    ] + summary["notes"]
    if retargeted is not None:
        summary["retarget"] = retargeted.report()
        summary["notes"] = describe_retarget(retargeted, args.b, args.a) + summary["notes"]
    rest = warn(summary["notes"])
    print(json.dumps(summary, indent=2) if args.json else format_table({**summary, "notes": rest}))
    return 0


def describe(decomp, path_a: Path, path_b: Path) -> dict:
    """The decomposition as JSON types."""
    effect = getattr(decomp, "effect_size_", None)
    components = []
    for i in range(decomp.n_components_):
        entry = {
            "index": i,
            "variance_share": float(decomp.variance_share_[i]),
            "separation": float(decomp.separation_[i]),
            "suggested": i in decomp.suggested_,
        }
        if hasattr(decomp, "coverage_"):
            entry["covers"] = float(decomp.coverage_[i])
            entry["cyclic"] = bool(decomp.cyclic_[i])
        if effect is not None:
            entry["effect_size"] = float(effect[i])
        components.append(entry)
    clips = {}
    for label, path, motion in (("a", path_a, decomp.motion_a_), ("b", path_b, decomp.motion_b_)):
        clips[label] = {"file": str(path), "frames": motion.num_frames, "frame_time": motion.frame_time}
    return {
        **clips,
        "representation": decomp.representation,
        "n_components": int(decomp.n_components_),
        "explained_variance": float(getattr(decomp, "explained_variance_", float("nan"))),
        "converged": bool(decomp.converged_),
        "n_iter": int(decomp.n_iter_),
        "components": components,
        "suggested": [int(i) for i in decomp.suggested_],
        "suggested_coverage": float(getattr(decomp, "suggested_coverage_", float("nan"))),
        "notes": list(decomp.notes_),
    }


def format_table(summary: dict) -> str:
    """A readable table of :func:`describe`'s output."""
    a, b = summary["a"], summary["b"]
    lines = [
        f"A: {Path(a['file']).name} ({a['frames']} frames), B: {Path(b['file']).name} ({b['frames']} frames)",
        f"{summary['representation']} representation, {summary['n_components']} components explaining "
        f"{100 * summary['explained_variance']:.1f} % of the variance; FastICA "
        + ("converged" if summary["converged"] else "did NOT converge")
        + f" in {summary['n_iter']} iterations",
        "",
        "  #  variance  separation    effect    covers  cycle  suggested",
    ]
    for c in summary["components"]:
        effect = f"{c['effect_size']:+8.2f}" if "effect_size" in c else "       -"
        covers = f"{100 * c['covers']:6.0f} %" if "covers" in c else "       -"
        cycle = "yes" if c.get("cyclic") else ""
        mark = "*" if c["suggested"] else ""
        lines.append(
            f"{c['index']:3d}  {100 * c['variance_share']:6.1f} %  {c['separation']:10.2f}  {effect}  "
            f"{covers}  {cycle:^5}  {mark:^9}".rstrip()
        )
    lines.append("")
    lines.append("suggested style component(s): " + ", ".join(str(i) for i in summary["suggested"]))
    coverage = summary.get("suggested_coverage")
    if coverage is not None and coverage == coverage:
        lines.append(
            f"together they cover {100 * coverage:.0f} % of the clips' difference in posture (mean pose) "
            "and movement (amplitude per joint)"
        )
    lines += [f"note: {n}" for n in summary["notes"]]
    return "\n".join(lines)
