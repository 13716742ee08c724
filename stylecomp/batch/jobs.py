"""The jobs of a batch: which base gets which style, written where, with which settings.

A job list comes from a style and several bases (:func:`style_jobs`), from a plan file
(:func:`read_plan`) or is built by hand as :class:`Job` values. :func:`check_jobs` refuses,
before any work, a list in which two jobs would write one file or a job would overwrite an
input.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from stylecomp.batch.settings import DEFAULTS, job_settings, key_of, parse_value
from stylecomp.core.errors import StylecompError

PLAN_FILES = ("base", "style", "output")


@dataclass(frozen=True)
class Job:
    """One transfer: ``base`` with ``style``'s style, written to ``output``.

    Attributes
    ----------
    base, style : Path
        The input BVH files, as the client reads them.
    output : Path
        The BVH file to write; its report goes beside it (:attr:`report`).
    settings : dict
        Canonical settings (:func:`stylecomp.batch.settings.job_settings`).
    where : str
        Where the job was defined, for messages (``plan.csv:4``), or "".
    """

    base: Path
    style: Path
    output: Path
    settings: dict = field(default_factory=lambda: job_settings())
    where: str = ""

    @property
    def report(self) -> Path:
        """The job's JSON quality report: the output's name with ``.json``."""
        return self.output.with_suffix(".json")


def output_name(base: Path, style: Path) -> str:
    """``<base stem>__<style stem>.bvh``."""
    return f"{Path(base).stem}__{Path(style).stem}.bvh"


def style_jobs(style: Path, bases: Iterable[Path], out_dir: Path, settings: dict | None = None) -> list[Job]:
    """Every base with the one style, each written to ``out_dir`` under :func:`output_name`."""
    settings = job_settings() if settings is None else settings
    return [Job(Path(b), Path(style), Path(out_dir) / output_name(b, style), settings) for b in bases]


def read_plan(path: Path, out_dir: Path, settings: dict | None = None) -> list[Job]:
    """The jobs of a plan file: a CSV with a header row.

    Columns ``base`` and ``style`` (required), ``output`` (optional) and any setting of
    :data:`stylecomp.batch.settings.DEFAULTS`, spelt as the key or as the command-line option
    (``amount``, ``components``, ``mask``, ``cutoff``, ``keep-feet`` or ``feet``, ``k``,
    ``representation``, ``up``, ...). An empty cell takes ``settings`` (the command line's
    options). Relative input paths are relative to the plan's folder, relative outputs to
    ``out_dir``; blank lines and lines starting with ``#`` are skipped.

    Raises
    ------
    StylecompError
        ``plan.csv:LINE: what is wrong`` for the first bad row or column; OSError when the
        plan cannot be read.
    """
    path = Path(path)
    settings = job_settings() if settings is None else settings
    folder = path.parent
    with open(path, newline="", encoding="utf-8-sig") as f:
        rows = list(csv.reader(f))
    lines = [
        (n, row)
        for n, row in enumerate(rows, 1)
        if any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
    ]
    if not lines:
        raise StylecompError(f"{path}: the plan is empty; it needs a header row such as base,style")
    header_line, header = lines[0]
    names = [h.strip().lower() for h in header]
    keys = []
    for column, name in enumerate(names, 1):
        key = name if name in PLAN_FILES else key_of(name)
        if key is None:
            raise StylecompError(
                f"{path}:{header_line}: unknown column {header[column - 1].strip()!r} "
                f"(column {column}); columns are base, style, output and "
                f"{', '.join(DEFAULTS)}"
            )
        if key in keys:
            raise StylecompError(f"{path}:{header_line}: column {name!r} appears twice")
        keys.append(key)
    missing = [k for k in ("base", "style") if k not in keys]
    if missing:
        raise StylecompError(f"{path}:{header_line}: the plan needs the column(s) {', '.join(missing)}")
    jobs = []
    for line, row in lines[1:]:
        where = f"{path}:{line}"
        if len(row) > len(keys):
            raise StylecompError(f"{where}: {len(row)} cells, the header has {len(keys)}")
        cells = {k: c.strip() for k, c in zip(keys, row) if c.strip()}
        for k in ("base", "style"):
            if k not in cells:
                raise StylecompError(f"{where}: no {k} file")
        try:
            changes = {k: parse_value(k, v) for k, v in cells.items() if k not in PLAN_FILES}
            job_set = job_settings(settings, **changes)
        except StylecompError as exc:
            raise StylecompError(f"{where}: {exc}") from None
        base, style = folder / cells["base"], folder / cells["style"]
        output = (
            Path(out_dir) / cells["output"] if "output" in cells else Path(out_dir) / output_name(base, style)
        )
        if output.suffix.lower() != ".bvh":
            raise StylecompError(f"{where}: the output {cells['output']!r} must end in .bvh")
        jobs.append(Job(base, style, output, job_set, where))
    return jobs


def check_jobs(jobs: Sequence[Job]) -> None:
    """StylecompError, before any work, when two jobs write one file (output or report) or
    a job would write over one of the batch's inputs."""
    inputs = {}
    for job in jobs:
        for p in (job.base, job.style):
            inputs.setdefault(_key(p), p)
    seen: dict[str, Job] = {}
    for job in jobs:
        for out in (job.output, job.report):
            key = _key(out)
            if key in inputs:
                raise StylecompError(
                    f"{job.where + ': ' if job.where else ''}{out}: refusing to overwrite the "
                    f"input file {inputs[key]}; choose another output"
                )
            if key in seen:
                other = seen[key]
                raise StylecompError(
                    f"{out}: two jobs would write this file ({other.base.name} <- "
                    f"{other.style.name} and {job.base.name} <- {job.style.name}); "
                    "name the outputs in a plan"
                )
            seen[key] = job


def _key(path: Path) -> str:
    return os.path.normcase(os.path.realpath(path))
