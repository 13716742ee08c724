"""``stylecomp render``: a clip as an animated GIF (or MP4) preview, headless.

Renders on a standalone OpenGL context (EGL or GLX, Mesa's software GL is enough); no
window and no Qt. The camera follows a travelling clip from the side and fits an in-place
one whole (see :func:`stylecomp.render.framing.auto_camera`).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np

from stylecomp.commands._engine import add_force_argument, check_outputs
from stylecomp.core.errors import StylecompError

HELP = "render a clip to an animated GIF or MP4 preview"

DEFAULT_FPS = 30.0  # preview rate when --fps is not given (never above the clip's own)
MAX_SIDE = 4096


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("clip", type=Path, help="the BVH file to render")
    parser.add_argument("-o", "--output", type=Path, required=True, help="the .gif or .mp4 to write")
    parser.add_argument(
        "--fps",
        type=float,
        default=None,
        help=f"frames per second of the preview (default: the clip's, at most {DEFAULT_FPS:g}); "
        "the clip is resampled to it",
    )
    parser.add_argument(
        "--size", default="480x360", help="image size WIDTHxHEIGHT in pixels (default 480x360)"
    )
    parser.add_argument(
        "--frames",
        default=None,
        metavar="A:B",
        help="only frames A to B-1 of the clip, Python slice style (0:120, 30:, :-10)",
    )
    parser.add_argument(
        "--up",
        choices=("auto", "y", "z"),
        default="auto",
        help="the clip's up axis (default auto: found from the body)",
    )
    add_force_argument(parser)


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> ``(640, 480)``; a :class:`StylecompError` naming the value otherwise."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not match:
        raise StylecompError(f"--size expects WIDTHxHEIGHT such as 480x360, got {text!r}")
    w, h = int(match.group(1)), int(match.group(2))
    if not (16 <= w <= MAX_SIDE and 16 <= h <= MAX_SIDE):
        raise StylecompError(f"--size {w}x{h}: each side must be between 16 and {MAX_SIDE} pixels")
    return w, h


def parse_frames(text: str | None, count: int) -> slice:
    """``"A:B"`` (either end optional, negatives from the end) -> a slice of ``count`` frames."""
    if text is None:
        return slice(None)
    match = re.fullmatch(r"\s*(-?\d+)?\s*:\s*(-?\d+)?\s*", text)
    if not match:
        raise StylecompError(f"--frames expects A:B such as 0:120, got {text!r}")
    start, stop = (int(g) if g is not None else None for g in match.groups())
    frames = slice(start, stop)
    if len(range(count)[frames]) == 0:
        raise StylecompError(f"--frames {text} selects no frames of a clip of {count} frames")
    return frames


def run(args: argparse.Namespace) -> int:
    from stylecomp.core.kinematics import point_parents, world_positions
    from stylecomp.core.resample import resample
    from stylecomp.io.bvh import load_motion
    from stylecomp.io.files import replacing
    from stylecomp.render import export_animation
    from stylecomp.render.offscreen import gif_rate

    size = parse_size(args.size)
    if args.output.suffix.lower() not in (".gif", ".mp4"):
        raise StylecompError(f"{args.output}: unsupported output format; use .gif or .mp4")
    if args.output.suffix.lower() == ".mp4":
        _require_mp4(args.output)
    if args.fps is not None and not (np.isfinite(args.fps) and args.fps > 0):
        raise StylecompError(f"--fps must be a positive number, got {args.fps:g}")
    check_outputs([args.output], [args.clip], force=args.force)
    motion = load_motion(args.clip)
    if motion.num_frames == 0:
        raise StylecompError(f"{args.clip}: the clip has no frames")
    motion = motion[parse_frames(args.frames, motion.num_frames)]
    fps = args.fps if args.fps is not None else min(motion.fps, DEFAULT_FPS)
    if abs(fps - motion.fps) > 1e-6 * motion.fps and motion.num_frames > 1:
        motion = resample(motion, fps)
    up = args.up
    if up == "auto":
        from stylecomp.retarget.up import detect_up

        up = detect_up(motion)[0]
        if up not in ("y", "z"):
            raise StylecompError(
                f"{args.clip}: the body stands along {up}; the renderer draws y-up or "
                "z-up clips: pass --up y or --up z"
            )
    points = world_positions(motion, end_sites=True)
    parents = point_parents(motion.skeleton)
    # Rendered beside the target and renamed over it: a failed or killed render keeps an
    # earlier preview as it was.
    with replacing(args.output, keep_suffix=True) as tmp:
        export_animation(points, parents, tmp, fps, size, up=up)
    count, rate = len(points), fps
    if args.output.suffix.lower() == ".gif":
        step, rate = gif_rate(fps)
        count = len(range(0, count, step))
    print(f"wrote {args.output}: {count} frames at {rate:.4g} fps, {size[0]}x{size[1]}")
    return 0


def _require_mp4(path: Path) -> None:
    """Checked before any rendering, and naming the file asked for (the render itself writes
    a hidden temporary file beside it)."""
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise StylecompError(
            f"{path}: MP4 export needs the optional package imageio-ffmpeg "
            "(pip install imageio-ffmpeg); GIF export needs nothing extra"
        ) from None
