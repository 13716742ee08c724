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
    add_decomposition_arguments, decomposition_options, finite, parse_components, parse_cutoff,
    parse_mask, refuse_overwrite, require_folders, same_file, warn, write_text_atomic,
)
from stylecomp.commands._retarget import add_retarget_arguments, describe, print_lines, style_onto_base
from stylecomp.core.errors import StylecompError

HELP = "transfer the style of one clip onto another and write BVH"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("base", type=Path, metavar="BASE.bvh", help="the clip whose motion and timing are kept")
    parser.add_argument("style", type=Path, metavar="STYLE.bvh", help="the clip whose style is transferred")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.bvh", help="the BVH file to write")
    add_decomposition_arguments(parser)
    add_retarget_arguments(parser)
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


def run(args: argparse.Namespace) -> int:
    from stylecomp.core.decompose import StyleDecomposition
    from stylecomp.core.pipeline import LiveTransfer, TransferSettings
    from stylecomp.io.bvh import read_bvh

    inputs = [args.base, args.style]
    outputs = [p for p in (args.output, args.both, args.report) if p is not None]
    for out in outputs:
        refuse_overwrite(out, inputs)
    require_folders(outputs)
    if len(outputs) != len({str(p.resolve()) for p in outputs}) or any(
            same_file(p, q) for i, p in enumerate(outputs) for q in outputs[i + 1:]):
        raise StylecompError("the output, --both and --report files must all be different")
    settings = TransferSettings(
        components=parse_components(args.components), amount=finite(args.amount, "--amount"),
        warp_dof=args.warp_dof, cutoff_hz=parse_cutoff(args.cutoff), keep_feet=args.keep_feet,
        mask=parse_mask(args.mask), warp_band=_band(args.warp_band))
    options = decomposition_options(args)
    base_file, style_file = read_bvh(args.base), read_bvh(args.style)
    base = base_file.to_motion()
    # A style clip on another skeleton (or up axis) is put onto BASE's first (issue 13).
    style, options["up"], retargeted = style_onto_base(base, style_file.to_motion(), args, args.style, args.base)
    if retargeted is not None:
        print_lines(describe(retargeted, args.style, args.base))
        joints = set(base.skeleton.names)
        settings.keep_base = [n for n in retargeted.free if n in joints] or None
        style_file = None  # the reverse result is on BASE's skeleton too
    decomp = StyleDecomposition(**options).fit(base, style)
    jobs = [("a_gets_b", args.output, base_file)]
    if args.both is not None:
        jobs.append(("b_gets_a", args.both, style_file))
    reports = {}
    for direction, out, source in jobs:
        live = LiveTransfer(decomp, replace(settings, direction=direction))
        result = live.result()
        _save(out, result.motion, source)
        result.report["files"] = {"base": str(args.base if direction == "a_gets_b" else args.style),
                                  "style": str(args.style if direction == "a_gets_b" else args.base),
                                  "output": str(out)}
        if retargeted is not None:
            result.report["retarget"] = {"style": str(args.style), **retargeted.report()}
        reports[direction] = result.report
        print(summary_line(out, result.report))
    for note in warn(n for report in reports.values() for n in report["notes"]):
        print(f"note: {note}")
    if args.report is not None:
        payload = reports["a_gets_b"] if len(reports) == 1 else reports
        write_text_atomic(args.report, json.dumps(payload, indent=2) + "\n")
    return 0


def _band(value: float | None) -> float | None:
    if value is not None and not (finite(value, "--warp-band") >= 0):
        raise StylecompError(f"--warp-band must be a fraction of at least 0, got {value:g}")
    return value


def _save(path: Path, motion, source) -> None:
    """Write atomically; unchanged joints keep the source file's own angles where it can."""
    from stylecomp.io.bvh import save_motion

    if source is None:  # a clip retargeted onto the base's skeleton: no file of its own
        save_motion(path, motion, None)
        return
    same_timing = motion.num_frames == source.num_frames and motion.frame_time == source.frame_time
    save_motion(path, motion, source.values if same_timing else None)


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
