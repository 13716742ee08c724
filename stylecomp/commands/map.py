"""``stylecomp map``: the automatic joint map between two clips' skeletons, to read and to edit.

Prints, for every point (joint or End Site) of BASE's skeleton, the STYLE clip's point that
stands for it, how sure the automatic map is (0 to 1) and how it was found; ``-o`` writes it
as a JSON file to edit and give back with ``--map`` (module :mod:`stylecomp.retarget.mapping`
describes the format).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from stylecomp.commands._engine import refuse_overwrite, require_folders, write_text_atomic
from stylecomp.commands._retarget import UP_CHOICES, add_retarget_arguments, clip_ups, joint_map

HELP = "print (and write) the joint map between two clips' skeletons"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("base", type=Path, metavar="BASE.bvh", help="the clip whose skeleton is mapped onto")
    parser.add_argument("style", type=Path, metavar="STYLE.bvh", help="the clip on the other skeleton")
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        metavar="MAP.json",
        help="write the map as an editable JSON file",
    )
    parser.add_argument(
        "--up",
        choices=UP_CHOICES,
        default="auto",
        help="the clips' up axis (default auto: found from each body)",
    )
    add_retarget_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print the map as JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    from stylecomp.io.bvh import load_motion
    from stylecomp.retarget.mapping import map_text

    if args.output is not None:
        refuse_overwrite(args.output, [args.base, args.style] + ([args.map] if args.map else []))
        require_folders([args.output])
    base, style = load_motion(args.base), load_motion(args.style)
    base_up, style_up = clip_ups(args, base, style)
    jmap = joint_map(base, style, base_up, style_up, args.map)
    if args.json:
        print(json.dumps(jmap.to_dict(str(args.base), str(args.style)), indent=2, ensure_ascii=False))
    else:
        print(
            f"{args.base.name} (up {base_up}) <- {args.style.name} (up {style_up}): "
            f"{len(jmap.mapped)} of {len(jmap.base_names)} points mapped"
        )
        print(jmap.table())
        for note in jmap.notes:
            print(f"note: {note}")
    if args.output is not None:
        write_text_atomic(args.output, map_text(jmap, str(args.base), str(args.style)))
        if not args.json:
            print(f"wrote {args.output}")
    return 0
