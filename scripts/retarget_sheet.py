"""Contact sheet of a cross-rig transfer: source, source retargeted, base, result.

Development tool, not part of the package (Pillow is used here and nowhere in stylecomp).
Each clip gets one row of stick figures seen from the side (heading removed, walking to the
right; left side blue, right side red) at evenly spaced times of its first seconds, and a
front view; every figure is scaled to the same height so the rigs compare.

    python scripts/retarget_sheet.py BASE.bvh STYLE.bvh -o docs/retarget-bandai-cmu.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import TransferSettings, transfer
from stylecomp.core.trajectory import UP_AXES, body_height, heading
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.body import analyse
from stylecomp.retarget.mapping import auto_map
from stylecomp.retarget.solve import retarget
from stylecomp.retarget.up import detect_up

CELL = 180
FIGURES = 7
COLOURS = {"L": (40, 90, 220), "R": (220, 50, 40), "": (40, 40, 40)}


def _in_place(motion, up: str) -> np.ndarray:
    """World points with the hips' ground position and the smoothed heading removed."""
    pts = world_positions(motion, end_sites=True)
    a = UP_AXES[up]
    u, w = (a + 1) % 3, (a + 2) % 3  # forward, lateral (the heading turns u towards w)
    theta = -heading(motion, up=up)
    h = analyse(motion, up).hips
    rel = pts - pts[:, h : h + 1]
    rel[..., a] = pts[..., a]
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    out = rel.copy()
    out[..., u] = c * rel[..., u] - s * rel[..., w]
    out[..., w] = s * rel[..., u] + c * rel[..., w]
    return out


def _cell(points, parents, sides, label, up: str, height: float, side_view: bool, drawn) -> Image.Image:
    img = Image.new("RGB", (CELL, CELL), "white")
    draw = ImageDraw.Draw(img)
    draw.text((4, 2), label, fill=(110, 110, 110))
    ground = CELL - 14
    draw.line([(0, ground), (CELL, ground)], fill=(160, 160, 160))
    a = UP_AXES[up]
    horizontal = (a + 1) % 3 if side_view else (a + 2) % 3
    scale = 0.8 * CELL / height
    flip = 1.0 if side_view else -1.0

    def px(p):
        return CELL / 2 + flip * p[horizontal] * scale, ground - p[a] * scale

    order = sorted(range(len(parents)), key=lambda i: {"R": 0, "": 1, "L": 2}[sides[i]])
    if not side_view:
        order = order[::-1]
    for i in order:
        p = parents[i]
        if p >= 0 and drawn[i] and np.linalg.norm(points[i] - points[p]) > 1e-9 * height:
            draw.line([px(points[p]), px(points[i])], fill=COLOURS[sides[i] or sides[p]], width=3)
    return img


def row(motion, title: str, seconds: float) -> Image.Image:
    up = detect_up(motion)[0]
    body = analyse(motion, up)
    sides = [r.split(".")[0] if r[:2] in ("L.", "R.") else "" for r in body.region]
    # Bones below the hips only: a static ground node above them is not part of the body.
    drawn = np.zeros(len(body.parents), bool)
    for i, p in enumerate(body.parents):
        drawn[i] = p == body.hips or (p >= 0 and drawn[p])
    pts = _in_place(motion, up)
    floor = pts[..., UP_AXES[up]].min()
    pts[..., UP_AXES[up]] -= floor
    height = body_height(motion, up)
    last = min(motion.num_frames - 1, int(round(seconds / motion.frame_time)))
    frames = np.linspace(0, last, FIGURES).round().astype(int)
    cells = [
        _cell(pts[f], body.parents, sides, f"{f * motion.frame_time:.2f} s", up, height, True, drawn)
        for f in frames
    ]
    cells.append(_cell(pts[frames[0]], body.parents, sides, "front", up, height, False, drawn))
    out = Image.new("RGB", (CELL * len(cells) + 230, CELL), "white")
    draw = ImageDraw.Draw(out)
    for k, line in enumerate(title.split("\n")):
        draw.text((8, 50 + 16 * k), line, fill=(20, 20, 20))
    for k, cell in enumerate(cells):
        out.paste(cell, (230 + CELL * k, 0))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", type=Path)
    parser.add_argument("style", type=Path)
    parser.add_argument("-o", "--out", type=Path, required=True)
    parser.add_argument("--seconds", type=float, default=1.6, help="the stretch of each clip shown")
    args = parser.parse_args()
    base, style = load_motion(args.base), load_motion(args.style)
    up_b, up_s = detect_up(base)[0], detect_up(style)[0]
    moved = retarget(style, base, auto_map(base, style, up_b, up_s), up_s, up_b)
    keep = [n for n in moved.free if n in base.skeleton.names] or None
    result = transfer(base, moved.motion, TransferSettings(keep_base=keep))
    rows = [
        row(
            style, f"STYLE: {args.style.name}\n{style.skeleton.num_joints} joints, own skeleton", args.seconds
        ),
        row(
            moved.motion,
            f"STYLE retargeted onto\nBASE's skeleton ({base.skeleton.num_joints} joints)",
            args.seconds,
        ),
        row(base, f"BASE: {args.base.name}", args.seconds),
        row(result.motion, "RESULT: BASE with STYLE's\nstyle, BASE's skeleton", args.seconds),
    ]
    sheet = Image.new("RGB", (rows[0].width, sum(r.height for r in rows)), "white")
    y = 0
    for r in rows:
        sheet.paste(r, (0, y))
        y += r.height
    sheet.save(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
