"""The bundled sample clips: a walk, a sneak, a run and an old man's walk.

The clips are generated (:mod:`stylecomp.samples.generator`), never captured, so the demo,
the editor and the tests have motion to work on without anyone's licence. The package
carries its own copies as package data (``stylecomp/samples/clips/*.bvh``, read through
:mod:`importlib.resources`), so an installed stylecomp (a wheel, without its source tree)
opens, saves and demonstrates with them. A source checkout also keeps the same files in
``data/samples/`` (the folder the design card names); ``stylecomp samples`` writes both
and ``stylecomp samples --check`` compares both with what the generator makes now.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from stylecomp.core.errors import StylecompError

from .generator import FPS, FRAME_TIME, GAITS, SAMPLES, Gait, SampleName, generate, sample_skeleton

__all__ = [
    "DECIMALS",
    "FPS",
    "FRAME_TIME",
    "GAITS",
    "SAMPLES",
    "Gait",
    "SampleName",
    "generate",
    "package_dir",
    "sample_path",
    "sample_skeleton",
    "sample_text",
    "source_tree_dir",
]

# Decimal places in the files: 0.0001 degree and 0.001 mm are far below what anyone sees,
# and rounding keeps the files small and byte-stable across machines.
DECIMALS = 4


def _check_name(name: str) -> None:
    if name not in SAMPLES:
        raise StylecompError(f"no sample clip named {name!r}; choose from {', '.join(SAMPLES)}")


def package_dir() -> Path:
    """The folder of the copies the installed package carries.

    stylecomp is installed as plain files (``zip-safe`` is not claimed), so the resource
    folder is a real directory that the editor and the BVH reader open by path.
    """
    return Path(str(resources.files(__name__) / "clips"))


def source_tree_dir() -> Path | None:
    """``data/samples`` of the source checkout this package was loaded from, if it is one."""
    tree = Path(__file__).resolve().parents[2]
    folder = tree / "data" / "samples"
    if folder.is_dir() and (tree / "pyproject.toml").is_file() and (tree / "stylecomp").is_dir():
        return folder
    return None


def sample_path(name: SampleName | str) -> Path:
    """Path of the bundled BVH file of sample ``name`` (one of :data:`SAMPLES`).

    Raises
    ------
    StylecompError
        If ``name`` is not a sample, or the package was installed without its data (a
        broken install): the message says where it looked.
    """
    _check_name(name)
    path = package_dir() / f"{name}.bvh"
    if not path.is_file():
        raise StylecompError(
            f"bundled sample {name!r} not found at {path}; the installation is incomplete "
            "(reinstall stylecomp, or write the samples with 'stylecomp samples --out DIR')"
        )
    return path


def sample_text(name: SampleName | str) -> str:
    """The exact BVH text of sample ``name``, as the bundled files hold it."""
    from stylecomp.io.bvh import BVHFile, format_bvh

    _check_name(name)
    motion = generate(name)  # type: ignore[arg-type]
    # Adding 0.0 turns the -0.0 that rounding leaves on tiny negatives into 0.0.
    values = np.round(motion.to_channels(), DECIMALS) + 0.0
    return format_bvh(BVHFile(motion.skeleton, motion.frame_time, values))
