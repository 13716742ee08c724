"""How long a decomposition takes, against a plain scikit-learn FastICA fit of the same matrix.

Target: two clips of 300 frames with k = 5 decompose in under 50 ms (forward kinematics, root
and heading removal, features, FastICA with its restarts, canonicalisation, separation).

Run from the project root::

    python benchmarks/bench_decompose.py            # every case, median of 15 runs
    python benchmarks/bench_decompose.py --repeat 5

Columns: ``D`` data columns; ``features`` the encoding of both clips (FeatureSpace.fit_encode:
forward kinematics, root and heading removal); ``FastICA`` one plain
``FastICA(k, whiten="unit-variance", random_state=0).fit_transform`` of the same matrix and its
iterations; ``fit`` the whole StyleDecomposition.fit (median and best of the runs; it makes
``n_init`` = 4 FastICA starts and keeps the best), its median CPU time, and the iterations of
the run it kept;
``fit/FastICA`` the overhead ratio of the medians. FastICA is timed with BLAS on one thread, as
the fit runs it.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from sklearn.decomposition import FastICA
from sklearn.exceptions import ConvergenceWarning
from threadpoolctl import threadpool_limits

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT))

from stylecomp.core.decompose import StyleDecomposition  # noqa: E402
from stylecomp.core.features import FeatureSpace  # noqa: E402
from stylecomp.core.resample import resample  # noqa: E402
from stylecomp.core.samples import generate  # noqa: E402
from stylecomp.io.bvh import load_motion  # noqa: E402

FRAMES = 300


def cases() -> list[tuple[str, object, object]]:
    out = [("samples walk+sneak", generate("walk"), generate("sneak"))]
    if MOCAP.is_dir():
        cmu1, cmu2 = load_motion(MOCAP / "cmu_131_01.bvh"), load_motion(MOCAP / "cmu_131_02.bvh")
        out.append(("CMU 131_01+02 at 120 fps", cmu1[:FRAMES], cmu2[:FRAMES]))
        out.append(("CMU 131_01+02 at 30 fps", resample(cmu1, 30)[:FRAMES], resample(cmu2, 30)[:FRAMES]))
        out.append(("Bandai walk proud+old", load_motion(MOCAP / "bandai1_walk_proud_001.bvh")[:FRAMES],
                    load_motion(MOCAP / "bandai1_walk_old_001.bvh")[:FRAMES]))
    return out


def timed(fn, repeat: int) -> tuple[float, float, float]:
    """(median wall, best wall, median CPU) time of ``fn`` in milliseconds, after a warm-up.

    The fit runs on one thread, so its CPU time is what it would take on an idle core; on a
    machine shared with other work the wall times are that plus waiting.
    """
    fn()  # warm caches and lazy imports
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return 1e3 * statistics.median(wall), 1e3 * min(wall), 1e3 * statistics.median(cpu)


def measure(label, a, b, representation: str, k: int, repeat: int) -> dict:
    d = StyleDecomposition(n_components=k, representation=representation).fit(a, b)
    X = np.concatenate([d.X_a_, d.X_b_])
    plain_iter = []

    def features():
        FeatureSpace(representation).fit_encode([a, b])

    def plain():
        ica = FastICA(k, whiten="unit-variance", random_state=0, max_iter=1000, tol=1e-4)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            ica.fit_transform(X)
        plain_iter.append(ica.n_iter_)

    def fit():
        StyleDecomposition(n_components=k, representation=representation).fit(a, b)

    row = {"case": label, "rep": representation, "frames": f"{a.num_frames}+{b.num_frames}",
           "D": X.shape[1], "k": d.n_components_, "n_iter": d.n_iter_}
    # Both sides with BLAS on one thread, as the fit itself runs; the features use no BLAS.
    with threadpool_limits(limits=1, user_api="blas"):
        row["features"] = timed(features, repeat)[0]
        row["fastica"] = timed(plain, repeat)[0]
    row["plain_iter"] = plain_iter[0]
    row["fit"], row["best"], row["cpu"] = timed(fit, repeat)
    row["ratio"] = row["fit"] / row["fastica"]
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("-k", type=int, default=5)
    args = parser.parse_args(argv)
    rows = []
    for label, a, b in cases():
        for rep in ("points", "quaternions", "euler"):
            rows.append(measure(label, a, b, rep, args.k, args.repeat))
    head = (f"{'case':26} {'rep':11} {'frames':>9} {'D':>4} {'k':>2} {'features':>9} {'FastICA':>8} "
            f"{'iter':>5} {'fit':>8} {'best':>8} {'CPU':>8} {'iter':>5} {'fit/FastICA':>11}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['case']:26} {r['rep']:11} {r['frames']:>9} {r['D']:>4} {r['k']:>2} "
              f"{r['features']:7.1f}ms {r['fastica']:6.1f}ms {r['plain_iter']:>5} {r['fit']:6.1f}ms "
              f"{r['best']:6.1f}ms {r['cpu']:6.1f}ms {r['n_iter']:>5} {r['ratio']:11.1f}")
    big = [r for r in rows if r["frames"].startswith(f"{FRAMES}+")]
    if big:
        worst = max(big, key=lambda r: r["cpu"])
        print(f"\nslowest ~2 x {FRAMES}-frame fit: {worst['cpu']:.1f} ms CPU, {worst['fit']:.1f} ms wall median, "
              f"{worst['best']:.1f} ms wall best ({worst['case']}, {worst['rep']}; target < 50 ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
