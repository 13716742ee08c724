"""Print a Markdown table of style transfers between real motion-capture clips.

For every pair (Bandai-Namco walks and runs, CMU 131), both directions, with the default
settings (k = 5, points, auto components, auto warp DOF, 6 Hz low-pass, feet kept): what the
quality report says about the result against its base, and how much closer its posture came
to the style clip's. The clips are read from ``../shared/mocap`` beside the project.

Run from the project root::

    python scripts/real_clip_table.py > table.md

Columns: ``frames`` of the base (kept by the result); ``k*`` the style component(s) used;
``bones`` the largest relative bone-length error; ``path`` the largest deviation of the root's
ground path from the base's (% of body height); ``skate`` foot skating over the base's contact
frames, result / base; ``jerk`` mean jerk, result / base; ``posture`` RMS distance (cm, or the
file's unit) of the mean root-relative pose to the style clip's, base -> result, and the share
of it that the transfer removed; ``ms`` the time of the transfer and its report (warp, eq. 5,
filter, contacts, decode, mask, feet, measures), without the decomposition.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT))

from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair  # noqa: E402
from stylecomp.io.bvh import load_motion  # noqa: E402

PAIRS = [
    ("bandai1_walk_normal_001", "bandai1_walk_old_001"),
    ("bandai1_walk_normal_001", "bandai1_walk_tired_001"),
    ("bandai1_walk_normal_001", "bandai1_walk_proud_001"),
    ("bandai1_walk_normal_001", "bandai1_walk_angry_001"),
    ("bandai1_run_normal_001", "bandai1_run_tired_001"),
    ("cmu_131_01", "cmu_131_02"),
]


def short(name: str) -> str:
    return name.removeprefix("bandai1_").removesuffix("_001")


def rows():
    for a_name, b_name in PAIRS:
        a, b = load_motion(MOCAP / f"{a_name}.bvh"), load_motion(MOCAP / f"{b_name}.bvh")
        decomp = decompose_pair(a, b)
        for direction in ("a_gets_b", "b_gets_a"):
            base, style = (a_name, b_name) if direction == "a_gets_b" else (b_name, a_name)
            start = time.perf_counter()
            result = LiveTransfer(decomp, TransferSettings(direction=direction)).result()
            ms = 1e3 * (time.perf_counter() - start)
            yield short(base), short(style), result.report, ms


def main() -> int:
    if not MOCAP.is_dir():
        print(f"no clips: {MOCAP} is absent", file=sys.stderr)
        return 1
    print("| base | style | frames | k* | bones | path | skate | jerk | posture to style | ms |")
    print("| --- | --- | ---: | --- | ---: | ---: | ---: | ---: | --- | ---: |")
    for base, style, r, ms in rows():
        p = r["posture"]
        removed = 100.0 * (1.0 - p["result_to_style"] / p["base_to_style"])
        comps = ",".join(str(c["index"]) for c in r["components"])
        print(
            f"| {base} | {style} | {r['frames']['result']} | {comps} "
            f"| {r['bone_length']['max_relative_error']:.0e} "
            f"| {r['root_path']['max_deviation_percent_height']:.2g} % "
            f"| {r['foot_skating']['ratio']:.2f} | {r['jerk']['ratio']:.2f} "
            f"| {p['base_to_style']:.1f} -> {p['result_to_style']:.1f} ({removed:.0f} % closer) | {ms:.0f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
