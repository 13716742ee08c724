"""``stylecomp convert``: rewrite a clip through reader, motion model and writer.

The clip keeps its skeleton, channel layout and End Sites; without ``--fps`` the channel
values are written back as they were read (Euler angles kept near the file's own), so the
joints' positions are unchanged. With ``--fps`` the motion is resampled first (rotations by
spherical interpolation).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from stylecomp.commands._engine import add_force_argument, check_outputs
from stylecomp.core.errors import StylecompError

HELP = "rewrite a BVH clip through the motion model, optionally resampled"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", type=Path, metavar="IN", help="the BVH file to read")
    parser.add_argument("output", type=Path, metavar="OUT", help="the BVH file to write")
    parser.add_argument("--fps", type=float, default=None, help="resample to this many frames per second")
    parser.add_argument(
        "--decimals",
        type=int,
        default=None,
        help="round channel values to this many decimal places (default: exact)",
    )
    add_force_argument(parser)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from stylecomp.core.resample import resample
    from stylecomp.io.bvh import BVHFile, read_bvh, save_motion, write_bvh

    if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
        raise StylecompError(f"--fps must be a positive number, got {args.fps:g}")
    if args.decimals is not None and not 0 <= args.decimals <= 17:
        raise StylecompError(f"--decimals must be between 0 and 17, got {args.decimals}")
    check_outputs([args.output], [args.input], force=args.force)
    exact = args.fps is None and args.decimals is None
    clip = read_bvh(args.input, keep_rows=exact)
    motion = clip.to_motion()
    if args.fps is not None:
        motion = resample(motion, args.fps)
        save_motion(args.output, motion, None, decimals=args.decimals)
    else:
        values = motion.to_channels(clip.values)
        # Through the motion model and back: every value that did not change (all of them,
        # unless the model could not hold one) is written as the file spelt it.
        unchanged = exact and np.array_equal(values.view(np.int64), clip.values.view(np.int64))
        write_bvh(
            args.output,
            BVHFile(clip.skeleton, clip.frame_time, values, clip.rows if unchanged else None),
            decimals=args.decimals,
        )
    print(f"wrote {args.output}: {motion.num_frames} frames at {motion.fps:.7g} fps")
    return 0
