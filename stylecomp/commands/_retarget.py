"""What ``transfer``, ``decompose``, ``map`` and ``retarget`` share about clips on other skeletons.

A STYLE clip on another skeleton than BASE's (other joints, other names, another up axis) is
put onto BASE's skeleton before anything else (:mod:`stylecomp.retarget`), so the
decomposition sees two clips on one skeleton and the result is BASE's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

UP_CHOICES = ("auto", "x", "y", "z")


def add_retarget_arguments(parser: argparse.ArgumentParser, style_up: bool = True) -> None:
    """``--map`` and (optionally) ``--style-up``."""
    parser.add_argument(
        "--map",
        type=Path,
        default=None,
        metavar="MAP.json",
        help="joint map from the base's joints to the style clip's, overriding the "
        "automatic one for the joints it lists (write one with 'stylecomp map')",
    )
    if style_up:
        parser.add_argument(
            "--style-up",
            choices=UP_CHOICES,
            default=None,
            help="the style clip's up axis, when it differs from --up (default: as --up)",
        )


def clip_ups(args: argparse.Namespace, base, style) -> tuple[str, str]:
    """The base's and the style clip's up axes: given, or detected from each body."""
    from stylecomp.retarget.up import resolve_up

    given = getattr(args, "up", None)
    style_given = getattr(args, "style_up", None) or given
    return resolve_up(given, base), resolve_up(style_given, style)


def joint_map(base, style, base_up: str, style_up: str, map_file: Path | None):
    """The automatic map, with a map file's pairs over it."""
    from stylecomp.retarget.mapping import auto_map, load_map

    jmap = auto_map(base, style, base_up, style_up)
    return load_map(map_file, jmap) if map_file is not None else jmap


def style_onto_base(base, style, args: argparse.Namespace, style_path: Path, base_path: Path):
    """STYLE on BASE's skeleton (or as it is when it is on it already), the base's up axis, and
    the retargeting (None when none was needed)."""
    from stylecomp.retarget.solve import style_onto_base as onto

    base_up, style_up = clip_ups(args, base, style)
    motion, result = onto(base, style, base_up, style_up, getattr(args, "map", None))
    return motion, base_up, result


def describe(result, style_path: Path, base_path: Path) -> list[str]:
    """Lines for the terminal: what was mapped, what was not, how well it follows."""
    return result.describe(style_path.name, base_path.name)


def print_lines(lines: list[str], stream=None) -> None:
    for line in lines:
        print(line, file=stream or sys.stdout)
