"""``stylecomp transfer``: give one clip the style of another and write BVH.

The result has BASE's skeleton, frame count, frame time and ground path, with STYLE's style
components (the paper's eq. 5), post-processed: bone lengths exact, the transferred change
low-pass filtered, BASE's foot contacts kept. ``--both`` also writes the reverse transfer
(STYLE with BASE's style). ``--neutral NEUTRAL`` learns the style as the change from NEUTRAL
to STYLE (two clips with the same content) and gives it to BASE, a third clip (the paper's
clumsy run from a clumsy walk). No input is ever overwritten. ``--report`` writes the quality
reports as ``{"schema": ..., "results": [...]}``, one per file written; each report's warnings
(a joint folding past the inputs, jerk, a posture moving away from the style) are printed on
stderr as ``stylecomp: warning: ...``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from stylecomp.commands._engine import (
    add_force_argument,
    add_transfer_arguments,
    check_outputs,
    decomposition_options,
    split_reference,
    transfer_settings,
    warn,
    write_texts_atomic,
)
from stylecomp.commands._retarget import add_retarget_arguments, describe, print_lines, style_onto_base
from stylecomp.core.errors import StylecompError

HELP = "transfer the style of one clip onto another and write BVH"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "base", type=Path, metavar="BASE.bvh", help="the clip whose motion and timing are kept"
    )
    parser.add_argument("style", type=Path, metavar="STYLE.bvh", help="the clip whose style is transferred")
    parser.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT.bvh", help="the BVH file to write"
    )
    add_transfer_arguments(parser)
    add_retarget_arguments(parser)
    parser.add_argument(
        "--report", type=Path, default=None, metavar="R.json", help="write the quality report as JSON"
    )
    parser.add_argument(
        "--both",
        type=Path,
        default=None,
        metavar="OUT2.bvh",
        help="also write STYLE with BASE's style to this file",
    )
    parser.add_argument(
        "--neutral",
        type=Path,
        default=None,
        metavar="NEUTRAL.bvh",
        help="learn the style as the change from NEUTRAL to STYLE (two clips with the same "
        "content, e.g. a normal and an old walk) and apply it to BASE (any clip on that "
        "rig, e.g. a run)",
    )
    add_force_argument(parser)


def run(args: argparse.Namespace) -> int:
    from stylecomp.core.decompose import StyleDecomposition
    from stylecomp.core.pipeline import LiveTransfer, TransferSettings
    from stylecomp.core.reference import describe as describe_reference
    from stylecomp.core.reference import with_reference
    from stylecomp.io.bvh import read_bvh

    inputs = [args.base, args.style] + ([args.neutral] if args.neutral is not None else [])
    if args.neutral is not None and args.both is not None:
        raise StylecompError(
            "--both and --neutral cannot be combined: with a neutral clip only BASE takes the style"
        )
    # Every output checked before any work, and all of them written at the end or none.
    check_outputs([args.output, args.both, args.report], inputs, force=args.force)
    settings = TransferSettings(**transfer_settings(args))
    options = decomposition_options(args)
    if args.neutral is not None:
        return _run_neutral(args, settings, options, read_bvh)
    base_file, style_file = read_bvh(args.base), read_bvh(args.style)
    whole_base, whole_style = base_file.to_motion(), style_file.to_motion()
    # A reference pose before the motion (a T-pose frame) is left out, and written back.
    (base, lead_base), (style, lead_style) = split_reference(whole_base), split_reference(whole_style)
    # A style clip on another skeleton (or up axis) is put onto BASE's first (issue 13).
    style, options["up"], retargeted = style_onto_base(base, style, args, args.style, args.base)
    if retargeted is not None:
        print_lines(describe(retargeted, args.style, args.base))
        joints = set(base.skeleton.names)
        settings.keep_base = [n for n in retargeted.free if n in joints] or None
        style_file = None  # the reverse result is on BASE's skeleton too
    decomp = StyleDecomposition(**options).fit(base, style)
    jobs = [("a_gets_b", args.output, base_file)]
    if args.both is not None:
        jobs.append(("b_gets_a", args.both, style_file))
    reports, texts, lines = [], [], []
    for direction, out, source in jobs:
        live = LiveTransfer(decomp, replace(settings, direction=direction))
        result = live.result()
        if direction == "a_gets_b":
            result = with_reference(result, whole_base, lead_base, args.base.name)
        elif retargeted is None:  # the reverse is STYLE's own clip (else on BASE's skeleton)
            result = with_reference(result, whole_style, lead_style, args.style.name)
        if lead_style and not (direction == "b_gets_a" and retargeted is None):
            result.report["notes"].append(describe_reference(lead_style, args.style.name))
        texts.append((out, _text(out, result.motion, source)))
        result.report["direction"] = direction
        result.report["files"] = {
            "base": str(args.base if direction == "a_gets_b" else args.style),
            "style": str(args.style if direction == "a_gets_b" else args.base),
            "output": str(out),
        }
        if retargeted is not None:
            result.report["retarget"] = {"style": str(args.style), **retargeted.report()}
        reports.append(result.report)
        lines.append(summary_line(out, result.report))
    if args.report is not None:
        texts.append((args.report, json.dumps(report_document(reports), indent=2) + "\n"))
    write_texts_atomic(texts)
    for line in lines:
        print(line)
    for note in warn(n for report in reports for n in report["notes"]):
        print(f"note: {note}")
    print_warnings(reports)
    return 0


def _run_neutral(args: argparse.Namespace, settings, options: dict, read_bvh) -> int:
    """BASE given the change from NEUTRAL to STYLE (the engine's LiveApply)."""
    from stylecomp.core.pipeline import transfer_with_neutral
    from stylecomp.core.reference import describe as describe_reference
    from stylecomp.core.reference import with_reference

    base_file = read_bvh(args.base)
    whole_base = base_file.to_motion()
    base, lead_base = split_reference(whole_base)
    # STYLE and NEUTRAL on another skeleton (or up axis) are put onto BASE's first, each
    # without a reference pose before its motion.
    free: list[str] = []
    clips = []
    leads = []
    for path in (args.style, args.neutral):
        clip, lead = split_reference(read_bvh(path).to_motion())
        if lead:
            leads.append(describe_reference(lead, path.name))
        clip, options["up"], retargeted = style_onto_base(base, clip, args, path, args.base)
        if retargeted is not None:
            print_lines(describe(retargeted, path, args.base))
            free += [n for n in retargeted.free if n in base.skeleton.names and n not in free]
        clips.append(clip)
    if free:
        settings.keep_base = free
    result = with_reference(
        transfer_with_neutral(base, clips[0], clips[1], settings, **options),
        whole_base,
        lead_base,
        args.base.name,
    )
    result.report["notes"] += leads
    result.report["files"] = {
        "base": str(args.base),
        "style": str(args.style),
        "neutral": str(args.neutral),
        "output": str(args.output),
    }
    texts = [(args.output, _text(args.output, result.motion, base_file))]
    if args.report is not None:
        texts.append((args.report, json.dumps(report_document([result.report]), indent=2) + "\n"))
    write_texts_atomic(texts)
    print(summary_line(args.output, result.report))
    for note in warn(result.report["notes"]):
        print(f"note: {note}")
    print_warnings([result.report])
    return 0


#: The JSON report's schema: ``{"schema": REPORT_SCHEMA, "results": [report, ...]}``, one
#: report per file written (the transfer, then ``--both``'s), with or without ``--both``.
REPORT_SCHEMA = "stylecomp-transfer-report/2"


def report_document(reports: list[dict]) -> dict:
    """The ``--report`` file's content: one schema whatever was written."""
    return {"schema": REPORT_SCHEMA, "results": list(reports)}


def print_warnings(reports: list[dict]) -> None:
    """Each result's warnings on stderr, ``stylecomp: warning: OUT.bvh: ...``, one line each."""
    for report in reports:
        for line in report.get("warnings", []):
            print(f"stylecomp: warning: {report['files']['output']}: {line}", file=sys.stderr)


def _text(path: Path, motion, source) -> str:
    """The BVH text; unchanged joints keep the source file's own angles where it can."""
    from stylecomp.io.bvh import format_motion

    if source is None:  # a clip retargeted onto the base's skeleton: no file of its own
        return format_motion(motion, None, name=path)
    same_timing = motion.num_frames == source.num_frames and motion.frame_time == source.frame_time
    return format_motion(motion, source.values if same_timing else None, name=path)


def summary_line(out: Path, report: dict) -> str:
    """One line: what was written and how it measures against its base."""
    comps = ", ".join(str(c["index"]) for c in report["components"]) or "none"
    skating = report.get("foot_skating")
    skate = skating.get("ratio") if skating else None
    bones = report.get("bone_length", {}).get("max_relative_error")
    parts = [
        f"wrote {out}: {report['frames']['result']} frames at {1.0 / report['frame_time']['result']:.6g} fps",
        f"components {comps}",
        f"amount {report['settings']['amount']:g}",
    ]
    selection = report.get("selection")
    if selection:
        parts.append(f"covering {100 * selection['coverage']:.0f} % of the clips' difference")
    if bones is not None:
        parts.append(f"bone lengths within {100 * bones:.2g} %")
    if skate is not None:
        parts.append(f"foot skating {skate:.2f}x the base's")
    elif skating is not None:
        parts.append("no foot contacts found in the base")
    bends = report.get("joint_bends") or {}
    if bends.get("joint") is not None:
        parts.append(f"joints within {max(bends['degrees'], 0.0):.0f} degrees of the inputs' bends")
    return "; ".join(parts)
