"""The ranges of the user's settings, in one place: the command line, the editor's controls
and the session validator (:mod:`stylecomp.session.schema`) all take theirs from here, so a
value one of them accepts is never one another shows differently or refuses.
"""

from __future__ import annotations

# FastICA's seed. numpy's generator takes 0 to 2**32 - 1; the editor's spin box holds a C int,
# so both stop at 2**31 - 1.
SEED_RANGE = (0, 2**31 - 1)
# Style components k (the session state); the editor's spin box offers fewer, and a session
# file holds what the editor can show.
K_RANGE = (1, 64)
EDITOR_K_RANGE = (1, 10)
# The editor's variance target (its spin box is in percent, 50 to 100).
EDITOR_VARIANCE_RANGE = (0.5, 1.0)
# The amount of style (and a component's scale factor) the engine accepts: the change grows
# with it, and past a million bones leave float precision (see stylecomp.core.pipeline).
AMOUNT_LIMIT = 1e6
# The editor's amount slider and spin box, and its component scale factors. A session file
# outside them is clamped to them, with a message.
EDITOR_AMOUNT_RANGE = (-1.0, 2.0)
EDITOR_SCALE_RANGE = (-1.0, 3.0)
# The low-pass cutoff of the transferred change, Hz. Below 0.01 Hz (a 100 s period) the
# filter would remove everything a clip of any real length holds, and scipy's Butterworth
# design loses its precision; above 1000 Hz it is above the Nyquist frequency of any capture.
CUTOFF_RANGE_HZ = (0.01, 1000.0)
# The editor's cutoff spin box (one decimal; 0 is off).
EDITOR_CUTOFF_RANGE_HZ = (0.1, 30.0)
# The body height (file units, along the up axis) the engine works with: 1e-3 to 1e6 holds
# metres, centimetres, millimetres and CMU's units with room to spare either way. Outside it
# fixed tolerances of the solvers would start to tell, so such clips are refused.
HEIGHT_RANGE = (1e-3, 1e6)
# Joints a decomposition takes: 13 times the largest real rig seen (75 joints with fingers).
# Reading, converting and rendering take any number; the heading and foot analysis of a
# transfer grow with the square of a long chain's depth (a 10,000-joint chain took 34 s and
# 2.7 GB), so larger skeletons are refused at once.
MAX_JOINTS = 1000
# Warp DOF names, joint names in a mask: longer than any a BVH file holds.
MAX_NAME = 1000


def in_range(value: float, bounds: tuple[float, float]) -> bool:
    return bounds[0] <= value <= bounds[1]
