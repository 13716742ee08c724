"""``stylecomp transfer``: give one clip the style of another and write BVH.

The result has BASE's skeleton, frame count, frame time and ground path, with STYLE's style
components (the paper's eq. 5), post-processed: bone lengths exact, the transferred change
low-pass filtered, BASE's foot contacts kept. ``--both`` also writes the reverse transfer
(STYLE with BASE's style). Neither input is ever overwritten.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from stylecomp.commands._engine import (
    add_decomposition_arguments, add_force_argument, check_outputs, decomposition_options, finite,
    parse_components, parse_cutoff, parse_mask, warn, write_texts_atomic,
)
from stylecomp.core.errors import StylecompError

HELP = "transfer the style of one clip onto another and write BVH"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("base", type=Path, metavar="BASE.bvh", help="the clip whose motion and timing are kept")
    parser.add_argument("style", type=Path, metavar="STYLE.bvh", help="the clip whose style is transferred")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.bvh", help="the BVH file to write")
    add_decomposition_arguments(parser)
    parser.add_argument("--components", default="auto", metavar="auto|I,J",
                        help="the style component(s): 'auto' (the suggestion, default) or indices such as 2,4")
    parser.add_argument("--amount", type=float, default=1.0,
                        help="how much style: 0 = BASE, 1 = full (default), >1 exaggerates, <0 pushes away")
    parser.add_argument("--warp-dof", default="auto", metavar="auto|NAME",
                        help="the DOF to time-warp on: 'auto' (left/right-aware gait phase), a channel "
                        "such as LeftUpLeg.Xrotation or a coordinate such as LeftFoot.y")
    parser.add_argument("--warp-band", type=float, default=None, metavar="FRACTION",
                        help="keep the time warp within this fraction of the longer clip of the "
                        "straight diagonal (Sakoe-Chiba band; default: free)")
    parser.add_argument("--cutoff", default="6", metavar="HZ|none",
                        help="low-pass cutoff of the transferred change in Hz, or 'none' (default 6)")
    parser.add_argument("--keep-feet", action=argparse.BooleanOptionalAction, default=True,
                        help="pin the feet where BASE has them planted (default on)")
    parser.add_argument("--mask", default=None, metavar="JOINT,...|upper|lower",
                        help="apply the style only to these joints' subtrees, or the upper or lower body")
    parser.add_argument("--report", type=Path, default=None, metavar="R.json",
                        help="write the quality report as JSON")
    parser.add_argument("--both", type=Path, default=None, metavar="OUT2.bvh",
                        help="also write STYLE with BASE's style to this file")
    add_force_argument(parser)


def run(args: argparse.Namespace) -> int:
    from stylecomp.core.decompose import StyleDecomposition
    from stylecomp.core.pipeline import LiveTransfer, TransferSettings
    from stylecomp.io.bvh import read_bvh

    # Every output checked before any work, and all of them written at the end or none.
    check_outputs([args.output, args.both, args.report], [args.base, args.style], force=args.force)
    settings = TransferSettings(
        components=parse_components(args.components), amount=finite(args.amount, "--amount"),
        warp_dof=args.warp_dof, cutoff_hz=parse_cutoff(args.cutoff), keep_feet=args.keep_feet,
        mask=parse_mask(args.mask), warp_band=_band(args.warp_band))
    options = decomposition_options(args)
    base_file, style_file = read_bvh(args.base), read_bvh(args.style)
    decomp = StyleDecomposition(**options).fit(base_file.to_motion(), style_file.to_motion())
    jobs = [("a_gets_b", args.output, base_file)]
    if args.both is not None:
        jobs.append(("b_gets_a", args.both, style_file))
    reports, texts, lines = {}, [], []
    for direction, out, source in jobs:
        live = LiveTransfer(decomp, replace(settings, direction=direction))
        result = live.result()
        texts.append((out, _text(out, result.motion, source)))
        result.report["files"] = {"base": str(args.base if direction == "a_gets_b" else args.style),
                                  "style": str(args.style if direction == "a_gets_b" else args.base),
                                  "output": str(out)}
        reports[direction] = result.report
        lines.append(summary_line(out, result.report))
    if args.report is not None:
        payload = reports["a_gets_b"] if len(reports) == 1 else reports
        texts.append((args.report, json.dumps(payload, indent=2) + "\n"))
    write_texts_atomic(texts)
    for line in lines:
        print(line)
    for note in warn(n for report in reports.values() for n in report["notes"]):
        print(f"note: {note}")
    return 0


def _band(value: float | None) -> float | None:
    if value is not None and not (finite(value, "--warp-band") >= 0):
        raise StylecompError(f"--warp-band must be a fraction of at least 0, got {value:g}")
    return value


def _text(path: Path, motion, source) -> str:
    """The BVH text; unchanged joints keep the source file's own angles where it can."""
    from stylecomp.io.bvh import format_motion

    same_timing = motion.num_frames == source.num_frames and motion.frame_time == source.frame_time
    return format_motion(motion, source.values if same_timing else None, name=path)


def summary_line(out: Path, report: dict) -> str:
    """One line: what was written and how it measures against its base."""
    comps = ", ".join(str(c["index"]) for c in report["components"]) or "none"
    skating = report.get("foot_skating")
    skate = skating.get("ratio") if skating else None
    bones = report.get("bone_length", {}).get("max_relative_error")
    parts = [f"wrote {out}: {report['frames']['result']} frames at {1.0 / report['frame_time']['result']:.6g} fps",
             f"components {comps}", f"amount {report['settings']['amount']:g}"]
    if bones is not None:
        parts.append(f"bone lengths within {100 * bones:.2g} %")
    if skate is not None:
        parts.append(f"foot skating {skate:.2f}x the base's")
    elif skating is not None:
        parts.append("no foot contacts found in the base")
    return "; ".join(parts)
