"""``stylecomp samples``: regenerate the bundled sample clips (walk, sneak, run, oldwalk).

Without ``--out`` it rewrites ``data/samples`` of the source tree the package was loaded from,
and refuses when that folder is not there (an installed copy has no source tree to write
into). ``--check`` writes nothing and exits 1 when a committed file differs from what the
generator makes now.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from stylecomp.core import samples
from stylecomp.core.errors import StylecompError
import numpy as np

from stylecomp.io.bvh import BVHFile, format_bvh, write_bvh

HELP = "regenerate the bundled sample clips"

# Decimal places in the files: 0.0001 degree and 0.001 mm are far below what anyone sees,
# and rounding keeps the files small and byte-stable across machines.
DECIMALS = 4


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", type=Path, help="folder to write into (created if missing); default: the "
        "source tree's data/samples"
    )
    parser.add_argument(
        "--only", choices=samples.SAMPLES, action="append", metavar="NAME",
        help=f"only this clip (repeatable): {', '.join(samples.SAMPLES)}",
    )
    parser.add_argument(
        "--check", action="store_true",
        help="write nothing; exit 1 if a file differs from what the generator makes now",
    )


def sample_clip(name: samples.SampleName) -> BVHFile:
    """Sample ``name`` as the bundled file holds it: channels rounded to :data:`DECIMALS`."""
    motion = samples.generate(name)
    # Adding 0.0 turns the -0.0 that rounding leaves on tiny negatives into 0.0.
    values = np.round(motion.to_channels(), DECIMALS) + 0.0
    return BVHFile(motion.skeleton, motion.frame_time, values)


def sample_text(name: samples.SampleName) -> str:
    """The exact BVH text of sample ``name``, as the bundled file holds it."""
    return format_bvh(sample_clip(name))


def write_samples(folder: str | Path, names: tuple[str, ...] = samples.SAMPLES) -> list[Path]:
    """Generate the sample clips ``names`` and write them as ``folder/<name>.bvh``.

    Returns the paths written. ``folder`` is created if missing.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in names:
        path = folder / f"{name}.bvh"
        write_bvh(path, sample_clip(name))
        paths.append(path)
    return paths


def _default_folder() -> Path:
    folder = samples.samples_dir()
    tree = folder.parents[1]
    looks_right = folder.is_dir() and (tree / "pyproject.toml").is_file()
    if not (looks_right and (tree / "stylecomp").is_dir()):
        raise StylecompError(
            f"{folder} is not the data/samples folder of a stylecomp source tree; "
            "pass --out DIR to write the samples somewhere else"
        )
    return folder


def _check(folder: Path, names: tuple[str, ...]) -> int:
    stale = []
    for name in names:
        path = folder / f"{name}.bvh"
        current = path.read_text(encoding="utf-8") if path.is_file() else None
        if current != sample_text(name):
            stale.append(path)
    for path in stale:
        print(f"{path}: differs from the generator's output")
    if not stale:
        print(f"{len(names)} sample file(s) in {folder} are up to date")
    return 1 if stale else 0


def run(args: argparse.Namespace) -> int:
    folder = args.out if args.out is not None else _default_folder()
    names = tuple(args.only) if args.only else samples.SAMPLES
    if args.check:
        return _check(folder, names)
    for path in write_samples(folder, names):
        gait = samples.GAITS[path.stem]
        print(f"wrote {path} ({gait.num_frames} frames, "
              f"{gait.num_frames * samples.FRAME_TIME:g} s at {samples.FPS} fps)")
    return 0
