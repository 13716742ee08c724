"""What a clip B on another skeleton costs the editor: the fit with the retargeting, and the
mapping table's map, against a pair on one skeleton.

Run from the project root (no display needed: the session has no Qt)::

    python benchmarks/bench_rigs.py
    python benchmarks/bench_rigs.py --base walk.bvh --style other_rig.bvh --same same_rig.bvh

By default the Bandai-Namco normal walk is A, CMU 131_02 B (another rig: 31 joints against 22,
120 fps against 30) and the Bandai-Namco old walk the same-rig B, from ``../shared/mocap``.
The fit is what the editor's worker runs (``EditSession.compute_decomposition``: the up axes
found, B put onto A's skeleton, the decomposition); the map is what Clips > Joint mapping
computes when it opens (``EditSession.joint_mapping``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from _harness import MOCAP, measure, print_table, sectioned

from stylecomp.io import bvh
from stylecomp.session import EditSession


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", type=Path, default=MOCAP / "bandai1_walk_normal_001.bvh")
    parser.add_argument("--style", type=Path, default=MOCAP / "cmu_131_02.bvh")
    parser.add_argument("--same", type=Path, default=MOCAP / "bandai1_walk_old_001.bvh")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    for path in (args.base, args.style, args.same):
        if not path.is_file():
            sys.exit(f"bench_rigs: {path} not found (give --base, --style and --same)")

    def body(table) -> None:
        for label, b in (("B on another rig", args.style), ("B on A's rig", args.same)):
            s = EditSession(bvh)
            s.open_clips(args.base, b)
            request = s.fit_request()
            fit = measure(lambda: EditSession.compute_decomposition(request), args.repeat)
            table_map = measure(s.joint_mapping, args.repeat)
            table.rows.append(
                [label, f"{args.base.name} <- {b.name}", fit.wall.ms(0), fit.cpu.ms(0), table_map.wall.ms(1)]
            )

    table = sectioned(
        "rigs",
        "Editor: fit and mapping table, another rig against the same rig",
        ["pair", "clips", "fit wall ms", "fit CPU ms", "mapping table ms"],
        body,
    )
    table.notes.append("Median [fastest-slowest] of the repeats after one untimed run.")
    print_table(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
