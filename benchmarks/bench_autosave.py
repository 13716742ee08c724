"""What an autosave costs the editor, which writes it on the GUI thread.

Target: one autosave well under a frame at 30 fps (33 ms), so that writing it on the GUI
thread (2 s after the last edit) is never felt; a start-up scan of the state folder with a
few dozen dead editors' autosaves under 100 ms.

Run from the project root::

    python benchmarks/bench_autosave.py [--repeats 50]

``write`` is :meth:`AutosaveStore.write`: the session as JSON, a temporary file, ``fsync``
and the rename (the fsync dominates, and depends on the disk). An autosave holds parameters
and clip paths, never motion data, so its size does not grow with the clips. ``scan`` is
:meth:`AutosaveStore.orphans` (lock, read and check each autosave) followed by releasing
them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stylecomp import samples  # noqa: E402
from stylecomp.io import bvh  # noqa: E402
from stylecomp.session import EditSession  # noqa: E402
from stylecomp.session.autosave import AutosaveStore  # noqa: E402


def session() -> EditSession:
    s = EditSession(bvh)
    s.open_clips(samples.sample_path("walk"), samples.sample_path("sneak"))
    s.refit()
    s.set_ticked([0, 1])
    s.merge_ticked()
    s.set_direction("both")
    s.set_amount(0.7)
    s.set_scale("b", 2, 1.5)
    return s


def timed(fn, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(1000 * (time.perf_counter() - start))
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    s = session()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        store = AutosaveStore(folder)
        rows.append(("write", timed(lambda: store.write(s), args.repeats), os.path.getsize(store.path)))
        for count in (1, 30):
            dead = []
            for _ in range(count):
                other = AutosaveStore(folder)
                other.write(s)
                os.close(other._lock_fd)  # as a kill leaves it
                other._lock_fd = None
                dead.append(other)
            scan = lambda: [r.release() for r in store.orphans()]  # noqa: E731
            rows.append((f"scan, {count} dead", timed(scan, max(5, args.repeats // 5)), None))
            for other in dead:
                other.close()
        store.close()
    print(f"{'step':<16} {'median ms':>10} {'max ms':>8} {'bytes':>7}")
    for name, times, size in rows:
        print(f"{name:<16} {statistics.median(times):>10.2f} {max(times):>8.2f} {size or '':>7}")


if __name__ == "__main__":
    main()
