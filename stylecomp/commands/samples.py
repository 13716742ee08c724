"""``stylecomp samples``: regenerate or check the bundled sample clips (walk, sneak, run, oldwalk).

The package carries its own copies (:func:`stylecomp.samples.package_dir`); a source checkout
also has ``data/samples``. Without ``--out`` the command writes both in a source checkout and
refuses in an installed copy (whose package folder is not the user's to rewrite).
``--check`` writes nothing and exits 1 when a bundled file differs from what the generator
makes now: the package's copies always, and ``data/samples`` too in a source checkout.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from stylecomp import samples
from stylecomp.core.errors import StylecompError
from stylecomp.io.files import check_outputs, write_text_atomic

HELP = "regenerate or check the bundled sample clips"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        type=Path,
        help="folder to write into (created if missing); default: the "
        "package's copies and the source tree's data/samples",
    )
    parser.add_argument(
        "--only",
        choices=samples.SAMPLES,
        action="append",
        metavar="NAME",
        help=f"only this clip (repeatable): {', '.join(samples.SAMPLES)}",
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if a file differs from what the generator makes now",
    )
    parser.add_argument("--force", action="store_true", help="replace sample files that are write-protected")


def write_samples(
    folder: str | Path, names: tuple[str, ...] = samples.SAMPLES, *, force: bool = False
) -> list[Path]:
    """Generate the sample clips ``names`` and write them as ``folder/<name>.bvh``.

    Returns the paths written. ``folder`` is created if missing.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    check_outputs([folder / f"{name}.bvh" for name in names], force=force)
    paths = []
    for name in names:
        path = folder / f"{name}.bvh"
        write_text_atomic(path, samples.sample_text(name))
        paths.append(path)
    return paths


def _default_folders(check: bool) -> list[Path]:
    """The bundled copies: the package's, and ``data/samples`` in a source checkout."""
    tree = samples.source_tree_dir()
    if tree is None and not check:
        raise StylecompError(
            f"{samples.package_dir()} belongs to an installed stylecomp, not a source tree; "
            "pass --out DIR to write the samples somewhere else"
        )
    return [samples.package_dir()] + ([tree] if tree is not None else [])


def _check(folders: list[Path], names: tuple[str, ...]) -> int:
    stale = []
    texts = {name: samples.sample_text(name) for name in names}
    for folder in folders:
        for name in names:
            path = folder / f"{name}.bvh"
            current = path.read_text(encoding="utf-8") if path.is_file() else None
            if current != texts[name]:
                stale.append(path)
    for path in stale:
        print(f"{path}: differs from the generator's output")
    if not stale:
        where = " and ".join(str(f) for f in folders)
        print(f"{len(names)} sample file(s) in {where} are up to date")
    return 1 if stale else 0


def run(args: argparse.Namespace) -> int:
    folders = [args.out] if args.out is not None else _default_folders(args.check)
    names = tuple(args.only) if args.only else samples.SAMPLES
    if args.check:
        return _check(folders, names)
    for folder in folders:
        for path in write_samples(folder, names, force=args.force):
            gait = samples.GAITS[path.stem]
            print(
                f"wrote {path} ({gait.num_frames} frames, "
                f"{gait.num_frames * samples.FRAME_TIME:g} s at {samples.FPS} fps)"
            )
    return 0
