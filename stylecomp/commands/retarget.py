"""``stylecomp retarget``: put a clip onto another clip's skeleton and write it as BVH.

The result has RIG's skeleton (joints, bone lengths, rotation orders, End Sites) and CLIP's
frames and frame time; each mapped bone points where CLIP's does, the root path and height
are scaled by the legs' lengths, and RIG's joints with no counterpart keep RIG's first frame's
pose. ``--report`` writes what was mapped and how well the result follows CLIP.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from stylecomp.commands._engine import refuse_overwrite, require_folders, same_file, write_text_atomic
from stylecomp.commands._retarget import (
    UP_CHOICES,
    add_retarget_arguments,
    clip_ups,
    describe,
    joint_map,
    print_lines,
)
from stylecomp.core.errors import StylecompError

HELP = "put a clip onto another clip's skeleton and write BVH"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("clip", type=Path, metavar="CLIP.bvh", help="the motion to retarget")
    parser.add_argument(
        "--onto",
        type=Path,
        required=True,
        metavar="RIG.bvh",
        help="a clip on the skeleton to put it onto (its first frame is the reference pose)",
    )
    parser.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT.bvh", help="the BVH file to write"
    )
    parser.add_argument(
        "--up", choices=UP_CHOICES, default="auto", help="RIG's up axis (default auto: found from the body)"
    )
    parser.add_argument(
        "--clip-up",
        dest="style_up",
        choices=UP_CHOICES,
        default=None,
        help="CLIP's up axis (default: as --up; auto finds it from the body)",
    )
    add_retarget_arguments(parser, style_up=False)
    parser.add_argument(
        "--report",
        type=Path,
        default=None,
        metavar="R.json",
        help="write what was mapped and the joint-direction error as JSON",
    )


def run(args: argparse.Namespace) -> int:
    from stylecomp.io.bvh import load_motion, save_motion
    from stylecomp.retarget.solve import retarget

    inputs = [args.clip, args.onto] + ([args.map] if args.map else [])
    outputs = [p for p in (args.output, args.report) if p is not None]
    for out in outputs:
        refuse_overwrite(out, inputs)
    require_folders(outputs)
    if args.report is not None and same_file(args.output, args.report):
        raise StylecompError("the output and --report files must be different")
    clip, rig = load_motion(args.clip), load_motion(args.onto)
    rig_up, clip_up = clip_ups(args, rig, clip)
    jmap = joint_map(rig, clip, rig_up, clip_up, args.map)
    result = retarget(clip, rig, jmap, clip_up, rig_up)
    save_motion(args.output, result.motion)
    print_lines(describe(result, args.clip, args.onto))
    print(
        f"wrote {args.output}: {result.motion.num_frames} frames at {result.motion.fps:.6g} fps "
        f"on {args.onto.name}'s skeleton"
    )
    if args.report is not None:
        payload = {
            "clip": str(args.clip),
            "rig": str(args.onto),
            "output": str(args.output),
            **result.report(),
        }
        write_text_atomic(args.report, json.dumps(payload, indent=2, ensure_ascii=False) + "\n")
    return 0
