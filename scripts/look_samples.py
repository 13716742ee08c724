"""Render the sample clips to a PNG contact sheet so a person can look at them.

Development tool, not part of the package (Pillow is used here and nowhere in stylecomp).
Each clip gets one row: side views (walking to the right) at evenly spaced phases of one
gait cycle, two front views, and a plot of both feet's ToeBase height against distance
over the whole clip, where a planted foot shows as a flat run at the bottom.

    python scripts/look_samples.py                 # clips built in memory -> docs/samples.png
    python scripts/look_samples.py --files         # the committed data/samples/*.bvh instead
    python scripts/look_samples.py --out /tmp/x.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from stylecomp import samples
from stylecomp.core.kinematics import point_parents, world_positions

ROOT = Path(__file__).resolve().parents[1]
CELL = 200  # pixels per figure cell (--cell)
SCALE = CELL / 210.0  # pixels per cm: a 170 cm figure fills most of a cell
SIDE_FRAMES = 6
COLOURS = {"Left": (40, 90, 220), "Right": (220, 50, 40), "": (30, 30, 30)}


def load(name: str, from_files: bool):
    if not from_files:
        return samples.generate(name)
    from stylecomp.io.bvh import load_motion

    return load_motion(samples.sample_path(name))


def side_of(name: str) -> str:
    return "Left" if name.startswith("Left") else "Right" if name.startswith("Right") else ""


def draw_figure(draw, points, parents, names, origin, axis) -> None:
    """Stick figure of one frame; ``axis`` picks the horizontal world axis (2 = Z, 0 = X)."""
    ox, oy = origin
    flip = -1.0 if axis == 0 else 1.0  # front view: the character's left on the image right

    def px(p):
        return ox + flip * p[axis] * SCALE, oy - p[1] * SCALE

    order = np.argsort([0 if side_of(n) == "Right" else 1 for n in names], kind="stable")
    if axis == 0:  # from the front, the right side is nearer the viewer: draw it last
        order = order[::-1]
    for i in order:
        p = parents[i]
        if p < 0:
            continue
        colour = COLOURS[side_of(names[i]) or side_of(names[p])]
        draw.line([px(points[p]), px(points[i])], fill=colour, width=3)
    head = points[names.index("Head")]
    hx, hy = px(head + np.array([0.0, 9.0, 0.0]))
    r = 9.0 * SCALE
    draw.ellipse([hx - r, hy - r, hx + r, hy + r], outline=(30, 30, 30), width=2)


def figure_cell(points, parents, names, centre, axis, label) -> Image.Image:
    img = Image.new("RGB", (CELL, CELL), "white")
    draw = ImageDraw.Draw(img)
    draw.text((4, 2), label, fill=(120, 120, 120))
    ground = CELL - 12
    draw.line([(0, ground), (CELL, ground)], fill=(150, 150, 150), width=1)
    shifted = points.copy()
    shifted[:, axis] -= centre
    draw_figure(draw, shifted, parents, names, (CELL / 2, ground), axis)
    return img


def feet_cell(positions, names, width) -> Image.Image:
    """Height (thick) and forward speed (thin) of both ToeBase joints against time.

    A planted foot is a run where both lines lie on the baseline together.
    """
    img = Image.new("RGB", (width, CELL), (248, 248, 248))
    draw = ImageDraw.Draw(img)
    ground = CELL - 20
    draw.line([(0, ground), (width, ground)], fill=(150, 150, 150))
    frames = len(positions)
    xs = 8 + np.arange(frames) / max(frames - 1, 1) * (width - 16)
    for side in ("Left", "Right"):
        toe = positions[:, names.index(side + "ToeBase")]
        height = toe[:, 1] - toe[:, 1].min()
        speed = np.abs(np.gradient(toe[:, 2]))  # cm per frame
        draw.line(list(zip(xs, ground - 3.0 * height)), fill=COLOURS[side], width=3)
        draw.line(list(zip(xs, ground - 3.0 * speed)), fill=COLOURS[side], width=1)
    # The left index fingertip relative to the hips, above 3 Hz: flat unless the hand trembles.
    hand = positions[:, names.index("LeftHandIndex2End")] - positions[:, names.index("Hips")]
    spectrum = np.fft.rfft(hand - hand.mean(axis=0), axis=0)
    spectrum[np.fft.rfftfreq(frames, 1.0 / 30.0) <= 3.0] = 0.0
    shake = np.fft.irfft(spectrum, n=frames, axis=0)[:, 0]  # sideways: where a wrist tremor shows
    draw.line(list(zip(xs, CELL * 0.35 - 6.0 * shake)), fill=(0, 150, 0), width=1)
    draw.text(
        (6, 4), "ToeBase: height (thick, x3 cm), forward speed (thin, cm/frame) vs time", fill=(60, 60, 60)
    )
    draw.text((6, 18), "green: left fingertip sideways, above 3 Hz (x6 cm)", fill=(0, 120, 0))
    return img


def clip_row(name: str, from_files: bool) -> Image.Image:
    motion = load(name, from_files)
    names = motion.skeleton.names
    parents = point_parents(motion.skeleton)
    pos = world_positions(motion, end_sites=True)
    all_names = names + [f"{names[p]}End" for p in motion.skeleton.end_parents]
    cycle = samples.GAITS[name].cycle_frames
    frames = [round(k * cycle / SIDE_FRAMES) for k in range(SIDE_FRAMES)]
    cells = [
        figure_cell(pos[f], parents, all_names, pos[f, 0, 2], 2, f"side, phase {f / cycle:.2f}")
        for f in frames
    ]
    cells += [
        figure_cell(pos[f], parents, all_names, 0.0, 0, f"front, phase {f / cycle:.2f}")
        for f in (0, cycle // 4)
    ]
    row = Image.new("RGB", (CELL * (len(cells) + 3) + 110, CELL), "white")
    draw = ImageDraw.Draw(row)
    draw.text((6, CELL // 2 - 14), name, fill=(0, 0, 0))
    draw.text((6, CELL // 2), f"{motion.num_frames} frames", fill=(90, 90, 90))
    draw.text((6, CELL // 2 + 14), f"{motion.fps:g} fps", fill=(90, 90, 90))
    for k, cell in enumerate(cells):
        row.paste(cell, (110 + k * CELL, 0))
    row.paste(feet_cell(pos, all_names, 3 * CELL), (110 + len(cells) * CELL, 0))
    return row


def main() -> None:
    global CELL, SCALE
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--files", action="store_true", help="read the committed BVH files")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "samples.png")
    parser.add_argument("--only", choices=samples.SAMPLES, action="append")
    parser.add_argument("--cell", type=int, default=200, help="pixels per figure cell")
    args = parser.parse_args()
    CELL, SCALE = args.cell, args.cell / 210.0
    rows = [clip_row(n, args.files) for n in (args.only or samples.SAMPLES)]
    height = sum(r.height for r in rows) + 4 * len(rows)
    sheet = Image.new("RGB", (rows[0].width, height), (200, 200, 200))
    y = 0
    for row in rows:
        sheet.paste(row, (0, y))
        y += row.height + 4
    args.out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(args.out)
    print(args.out)


if __name__ == "__main__":
    main()
