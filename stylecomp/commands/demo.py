"""``stylecomp demo``: the paper's Figure 1 on the bundled samples.

Decomposes the bundled walk and sneak, takes the suggested style component and transfers it
both ways: the sneaky walk (the walk with the sneak's hunched posture) and the walk-like
sneak (the sneak with the walk's upright stance). For each it writes the BVH, the quality
report (JSON) and a PNG of a few frames beside its two sources. The image needs OpenGL (a
software renderer is enough); without it the demo says so and writes the rest.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from stylecomp.commands._engine import add_force_argument, check_outputs, write_text_atomic
from stylecomp.core.errors import StylecompError

HELP = "run the paper's walk/sneak transfer on the bundled samples"

# (file stem, label, base sample, style sample, direction)
RESULTS = (
    ("sneaky_walk", "sneaky walk", "walk", "sneak", "a_gets_b"),
    ("walklike_sneak", "walk-like sneak", "sneak", "walk", "b_gets_a"),
)
SHEET_FRAMES = 6


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("stylecomp-demo"),
        metavar="DIR",
        help="folder for the results (default ./stylecomp-demo)",
    )
    parser.add_argument("-k", type=int, default=5, metavar="K", help="number of style components (default 5)")
    parser.add_argument("--no-images", action="store_true", help="skip the PNG contact sheets")
    add_force_argument(parser)


def run(args: argparse.Namespace) -> int:
    from stylecomp.commands.transfer import print_warnings, report_document
    from stylecomp.core.decompose import StyleDecomposition
    from stylecomp.core.pipeline import LiveTransfer, TransferSettings
    from stylecomp.io.bvh import load_motion, save_motion
    from stylecomp.samples import sample_path

    out = args.out
    if out.exists() and not out.is_dir():
        raise StylecompError(f"{out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    outputs = [
        out / f"{stem}{ext}"
        for stem, *_ in RESULTS
        for ext in (".bvh", ".json") + (() if args.no_images else (".png",))
    ]
    check_outputs(outputs, [sample_path(n) for n in ("walk", "sneak")], force=args.force)
    walk, sneak = load_motion(sample_path("walk")), load_motion(sample_path("sneak"))
    decomp = StyleDecomposition(n_components=args.k).fit(walk, sneak)
    clips = {"walk": decomp.motion_a_, "sneak": decomp.motion_b_}
    print(
        f"decomposed walk ({walk.num_frames} frames) and sneak ({sneak.num_frames} frames) into "
        f"{decomp.n_components_} components; suggested style component(s): "
        + ", ".join(str(i) for i in decomp.suggested_)
    )
    for stem, label, base, style, direction in RESULTS:
        result = LiveTransfer(decomp, TransferSettings(direction=direction)).result()
        save_motion(out / f"{stem}.bvh", result.motion)
        result.report["direction"] = direction
        result.report["files"] = {"base": base, "style": style, "output": f"{stem}.bvh"}
        # The same document as ``stylecomp transfer --report`` writes.
        write_text_atomic(out / f"{stem}.json", json.dumps(report_document([result.report]), indent=2) + "\n")
        print_warnings([result.report])
        posture = result.report["posture"]
        print(
            f"wrote {out / stem}.bvh ({label}): posture distance to the {style} "
            f"{posture['base_to_style']:.1f} -> {posture['result_to_style']:.1f} cm, "
            f"foot skating {result.report['foot_skating']['ratio']:.2f}x the {base}'s"
        )
        if not args.no_images:
            # Each clip keeps its colour on both sheets: the walk is clip A, the sneak clip B.
            colours = {"walk": "a", "sneak": "b"}
            _sheet(
                out / f"{stem}.png",
                [
                    (base, clips[base], colours[base]),
                    (style, clips[style], colours[style]),
                    (label, result.motion, "result"),
                ],
            )
    return 0


def _sheet(path: Path, rows) -> None:
    """A contact sheet of the rows, or a note on stderr when there is no OpenGL."""
    from stylecomp.core.kinematics import point_parents, world_positions

    try:
        from stylecomp.render import contact_sheet
    except ImportError as exc:  # moderngl or Pillow missing: the rest of the demo stands
        print(f"note: {path.name} skipped: the renderer is not available ({exc})", file=sys.stderr)
        return
    from stylecomp.render.palette import PALETTE

    points = [(label, world_positions(motion, end_sites=True)) for label, motion, _ in rows]
    colours = [PALETTE.role(role) for _, _, role in rows]
    from stylecomp.io.files import replacing

    try:
        with replacing(path) as tmp:  # an earlier sheet stays whole if this one fails
            contact_sheet(
                points, point_parents(rows[0][1].skeleton), tmp, frames=SHEET_FRAMES, colours=colours
            )
    except StylecompError as exc:  # GLUnavailableError: no OpenGL context on this machine
        print(f"note: {path.name} skipped: {exc}", file=sys.stderr)
        return
    print(f"wrote {path}")
