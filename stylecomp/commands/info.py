"""``stylecomp info``: a summary of each BVH file, for people or (``--json``) for pipelines.

Each file is read on its own: a bad file is reported as one line on stderr (and, with
``--json``, as ``{"file": ..., "error": ...}``) and the others are still summarised; the
exit status is 2 when any file failed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from stylecomp.core.errors import StylecompError, printable, printable_json

HELP = "summarise BVH files"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", type=Path, metavar="FILE", help="BVH files")
    parser.add_argument(
        "--json", action="store_true", help="one JSON object per line per file instead of text"
    )
    parser.add_argument(
        "--up",
        choices=("auto", "x", "y", "z"),
        default="auto",
        help="the clips' up axis, for the height (default auto: found from the body)",
    )


def summary(path: Path, up: str | None = None) -> dict:
    """What ``info`` reports about one file.

    Returns
    -------
    dict
        ``file``, ``joints``, ``end_sites``, ``channels``, ``frames``, ``frame_time`` (s, as
        written in the file), ``fps``, ``duration`` (s, first frame to last),
        ``translation_joint`` (name), ``up`` (the up axis: ``up`` when given, else the one
        the body shows), ``up_detected`` (whether it was found rather than given), ``height``
        (file units, along the up axis).

    Raises
    ------
    BVHError, OSError
    """
    from stylecomp.core.trajectory import body_height, find_translation_joint
    from stylecomp.io.bvh import read_bvh
    from stylecomp.retarget.up import detect_up

    clip = read_bvh(path)
    motion = clip.to_motion()
    sk = clip.skeleton
    detected = up in (None, "auto")
    if detected:
        up = detect_up(motion)[0]
    return {
        "file": str(path),
        "joints": sk.num_joints,
        "end_sites": len(sk.end_parents),
        "channels": sk.num_channels,
        "frames": clip.num_frames,
        "frame_time": clip.frame_time,
        "fps": clip.fps,
        "duration": clip.duration,
        "translation_joint": sk.names[find_translation_joint(motion)],
        "up": up,
        "up_detected": detected,
        "height": body_height(motion, up=up),
    }


def format_summary(info: dict) -> str:
    """The text form of :func:`summary`, one field per line under the file name."""
    rows = [
        ("joints", f"{info['joints']} ({info['end_sites']} End Sites)"),
        ("channels", f"{info['channels']}"),
        ("frames", f"{info['frames']}"),
        ("fps", f"{info['fps']:.7g} (frame time {info['frame_time']!r} s)"),
        ("duration", f"{info['duration']:.3f} s"),
        ("translation", printable(info["translation_joint"])),
        ("up", f"{info['up']}" + (" (detected)" if info.get("up_detected") else "")),
        ("height", f"{info['height']:.4g} file units"),
    ]
    # Joint and file names are escaped: a name holding ANSI or bidirectional control
    # characters must not drive the terminal.
    return "\n".join([printable(info["file"])] + [f"  {k:<13}{v}" for k, v in rows])


def _error_text(path: Path, exc: Exception) -> str:
    if isinstance(exc, OSError):
        return f"{path}: {exc.strerror or exc}"
    text = str(exc)
    # BVH errors already start with the file name; others get it here.
    return text if text.startswith(str(path)) else f"{path}: {text}"


def run(args: argparse.Namespace) -> int:
    failed = False
    blocks = []
    for path in args.files:
        try:
            info = summary(path, args.up)
        except (StylecompError, OSError) as exc:
            failed = True
            message = _error_text(path, exc)
            print(f"stylecomp: error: {printable(message)}", file=sys.stderr)
            if args.json:
                print(printable_json(json.dumps({"file": str(path), "error": message}, ensure_ascii=False)))
            continue
        if args.json:
            print(printable_json(json.dumps(info, ensure_ascii=False)))
        else:
            blocks.append(format_summary(info))
            print(("\n" if len(blocks) > 1 else "") + blocks[-1])
        sys.stdout.flush()
    return 2 if failed else 0
