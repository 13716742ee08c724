"""How long a decomposition takes, against a plain scikit-learn FastICA fit of the same matrix.

Target: two clips of 300 frames with k = 5 decompose in under 50 ms (forward kinematics, root
and heading removal, features, FastICA with its restarts, canonicalisation, separation). The
paper's own figure (section 5, on 2006 hardware) is "decomposed with the ICA algorithm in less
than 5 seconds", for clips of a length it does not give.

Run from the project root::

    python benchmarks/bench_decompose.py            # every table, median of 9 runs
    python benchmarks/bench_decompose.py --repeat 5 --quick

Tables:

``representations``
    Each shared pair (or the bundled samples) cut to 300 frames, in each representation.
``by k``
    The Bandai-Namco walk pair (proud, old; 300 + 285 frames), points, k = 2 to 10.
``by length``
    Two CMU 131 takes of 300 to 12,000 frames at 120 fps (``tests/long_takes.py``), k = 5.

Columns: ``D`` data columns; ``features`` the encoding of both clips
(``FeatureSpace.fit_encode``: forward kinematics, root and heading removal); ``FastICA`` one
plain ``FastICA(k, whiten="unit-variance", random_state=0).fit_transform`` of the same matrix
with BLAS on one thread, as the fit runs it, and its iterations; ``fit`` the whole
``StyleDecomposition.fit`` (it makes ``n_init`` = 4 FastICA starts and keeps the best) and its
median CPU time; ``fit / FastICA`` the overhead ratio of the medians. Times are medians
[fastest-slowest] in ms.
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np
from _harness import MOCAP, ROOT, Table, measure, print_table, ratio, sectioned
from sklearn.decomposition import FastICA
from sklearn.exceptions import ConvergenceWarning
from threadpoolctl import threadpool_limits

from stylecomp.core.decompose import StyleDecomposition
from stylecomp.core.features import FeatureSpace
from stylecomp.core.resample import resample
from stylecomp.io.bvh import load_motion
from stylecomp.samples import generate

sys.path.insert(0, str(ROOT / "tests"))
from long_takes import long_take

FRAMES = 300
COLUMNS = [
    "case",
    "rep",
    "frames",
    "D",
    "k",
    "features ms",
    "FastICA ms (iter)",
    "fit ms",
    "fit CPU ms",
    "fit / FastICA",
    "target",
]


def pairs() -> list[tuple[str, object, object]]:
    out = [("samples walk+sneak", generate("walk"), generate("sneak"))]
    if MOCAP.is_dir():
        cmu1, cmu2 = load_motion(MOCAP / "cmu_131_01.bvh"), load_motion(MOCAP / "cmu_131_02.bvh")
        out.append(("CMU 131_01+02 at 120 fps", cmu1[:FRAMES], cmu2[:FRAMES]))
        out.append(("CMU 131_01+02 at 30 fps", resample(cmu1, 30)[:FRAMES], resample(cmu2, 30)[:FRAMES]))
        out.append(bandai_pair())
    return out


def bandai_pair() -> tuple[str, object, object]:
    return (
        "Bandai walk proud+old",
        load_motion(MOCAP / "bandai1_walk_proud_001.bvh")[:FRAMES],
        load_motion(MOCAP / "bandai1_walk_old_001.bvh")[:FRAMES],
    )


def plain_fastica(X: np.ndarray, k: int) -> int:
    """One plain scikit-learn fit of ``X``; its iteration count."""
    ica = FastICA(k, whiten="unit-variance", random_state=0, max_iter=1000, tol=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ica.fit_transform(X)
    return int(ica.n_iter_)


def measure_row(
    label: str, a, b, representation: str, k: int, repeat: int, target: str = ""
) -> tuple[list, float]:
    """A table row for one fit, and the fit's median wall time in seconds."""
    d = StyleDecomposition(n_components=k, representation=representation).fit(a, b)
    X = np.concatenate([d.X_a_, d.X_b_])
    iters = plain_fastica(X, d.n_components_)
    # Both sides with BLAS on one thread, as the fit itself runs; the features use no BLAS.
    with threadpool_limits(limits=1, user_api="blas"):
        features = measure(lambda: FeatureSpace(representation).fit_encode([a, b]), repeat)
        plain = measure(lambda: plain_fastica(X, d.n_components_), repeat)
    fit = measure(lambda: StyleDecomposition(n_components=k, representation=representation).fit(a, b), repeat)
    row = [
        label,
        representation,
        f"{a.num_frames}+{b.num_frames}",
        X.shape[1],
        d.n_components_,
        features.wall.ms(),
        f"{plain.wall.ms()} ({iters})",
        fit.wall.ms(),
        f"{fit.cpu.median * 1e3:.1f}",
        ratio(fit.wall.median, plain.wall.median),
        target,
    ]
    return row, fit.wall.median


def representations(repeat: int) -> Table:
    def body(t: Table) -> None:
        worst = 0.0
        for label, a, b in pairs():
            for rep in ("points", "quaternions", "euler"):
                row, wall = measure_row(label, a, b, rep, 5, repeat, "< 50 ms" if rep == "points" else "")
                t.rows.append(row)
                if rep == "points":
                    worst = max(worst, wall)
        t.notes.append(
            f"Target 2 x 300 frames, k = 5 (points) < 50 ms: slowest median {worst * 1e3:.1f} ms, "
            + ("met." if worst < 0.05 else "missed.")
        )
        t.notes.append("The paper (section 5, 2006 hardware): decomposition in less than 5 s.")

    return sectioned("decompose", "Decomposition by representation (2 x 300 frames, k = 5)", COLUMNS, body)


def by_k(repeat: int) -> Table:
    def body(t: Table) -> None:
        if not MOCAP.is_dir():
            t.notes.append("not measured: no shared clips")
            return
        label, a, b = bandai_pair()
        for k in range(2, 11):
            t.rows.append(measure_row(label, a, b, "points", k, repeat)[0])

    return sectioned(
        "decompose_k", "Decomposition by number of components (Bandai walk proud + old)", COLUMNS, body
    )


def by_length(repeat: int, lengths: tuple[int, ...]) -> Table:
    def body(t: Table) -> None:
        if not MOCAP.is_dir():
            t.notes.append("not measured: no shared clips")
            return
        one, two = load_motion(MOCAP / "cmu_131_01.bvh"), load_motion(MOCAP / "cmu_131_02.bvh")
        for n in lengths:
            a, b = long_take(one, n, seed=1), long_take(two, n, seed=2)
            runs = repeat if n <= 3000 else max(3, repeat // 3)
            t.rows.append(measure_row(f"CMU 131 takes, {n:,} frames", a, b, "points", 5, runs)[0])
        t.notes.append(
            "The takes repeat each clip with tempo, amplitude and heading perturbed "
            "(tests/long_takes.py); fewer runs above 3,000 frames."
        )

    return sectioned(
        "decompose_len", "Decomposition by clip length (CMU 131 takes at 120 fps, k = 5)", COLUMNS, body
    )


def tables(repeat: int = 9, quick: bool = False) -> list[Table]:
    lengths = (300, 3000) if quick else (300, 1000, 3000, 12_000)
    return [representations(repeat), by_k(repeat), by_length(repeat, lengths)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--quick", action="store_true", help="shorter lengths")
    args = parser.parse_args(argv)
    for table in tables(args.repeat, args.quick):
        print_table(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
