"""Tiny hand-checkable BVH texts shared by the BVH tests.

``SMALL`` is a four-joint body whose world positions can be worked out by hand (see
``SMALL_POSITIONS``): a root with six channels, a spine and head in ZXY order and a leg in
XYZ order, two End Sites.
"""

from __future__ import annotations

import numpy as np

SMALL = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT Head
\t\t{
\t\t\tOFFSET 0 5 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 2 0
\t\t\t}
\t\t}
\t}
\tJOINT LeftLeg
\t{
\t\tOFFSET 3 0 0
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -8 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 0 0 0 0 0 0 0 0 0
0 0 0 0 0 0 90 0 0 0 0 0 0 0 90
"""

# World positions of Hips, Spine, Head, LeftLeg, then the End Sites (Head's, LeftLeg's),
# worked out by hand: frame 1 turns the whole body 90 degrees about Z and moves it to
# (1, 2, 3); frame 2 bends the spine 90 degrees about Z and turns the leg 90 degrees about Z.
SMALL_POSITIONS = np.array(
    [
        [[0, 0, 0], [0, 10, 0], [0, 15, 0], [3, 0, 0], [0, 17, 0], [3, -8, 0]],
        [[1, 2, 3], [-9, 2, 3], [-14, 2, 3], [1, 5, 3], [-16, 2, 3], [9, 5, 3]],
        [[0, 0, 0], [0, 10, 0], [-5, 10, 0], [3, 0, 0], [-7, 10, 0], [11, 0, 0]],
    ],
    dtype=float,
)

SMALL_VALUES = np.array([[float(v) for v in line.split()] for line in SMALL.strip().splitlines()[-3:]])


def deep_chain(depth: int, frames: int = 2) -> str:
    """A valid BVH text of one chain ``depth`` joints deep (each joint one Z rotation).

    Lines are not indented: indenting a 5,000-deep chain would make a 50 MB file.
    """
    lines = ["HIERARCHY"]
    for d in range(depth):
        lines += [f"{'ROOT' if d == 0 else 'JOINT'} j{d}", "{", "OFFSET 0 1 0", "CHANNELS 1 Zrotation"]
    lines += ["}"] * depth
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.04"]
    lines += [" ".join(["0.5"] * depth)] * frames
    return "\n".join(lines) + "\n"
