"""Data safety: exports never lose a file, never replace a source clip, and fail in one line.

Every export goes to a hidden temporary file beside the target and is renamed over it in one
step (:func:`stylecomp.io.files.write_text_atomic`), so at every moment the target is the old
file or the complete new one. These tests check that where a user would notice: through the
command line, with the folder missing or read-only, the disk full, and the writing process
killed with SIGKILL in the middle of a large export.
"""

from __future__ import annotations

import errno
import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bvh_fixtures import SMALL
from synthetic_gait import gait

import stylecomp.io.files as files_module
from stylecomp.cli import main
from stylecomp.io.bvh import parse_bvh, read_bvh, save_motion, write_bvh
from stylecomp.io.files import GRACE_SECONDS, STALE_SECONDS, write_text_atomic


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> Path:
    """A short walk and sneak as BVH files, in a folder of their own."""
    d = tmp_path_factory.mktemp("clips")
    save_motion(d / "walk.bvh", gait(0.0, frames=45))
    save_motion(d / "sneak.bvh", gait(1.0, frames=50))
    return d


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def visible(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


def _cli(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("stylecomp: error: ")
    for needle in needles:
        assert needle in err, err


# --------------------------------------------------------------- atomic replacement
def test_an_export_is_one_rename_of_a_hidden_file_beside_the_target(clips, tmp_path, capsys, monkeypatch):
    out = tmp_path / "out.bvh"
    out.write_text("old export")
    renames = []
    real_replace = os.replace

    def recording_replace(src, dst):
        renames.append((Path(src), Path(dst), Path(dst).read_text() if Path(dst).exists() else None))
        real_replace(src, dst)

    monkeypatch.setattr(files_module.os, "replace", recording_replace)
    assert (
        main(
            [
                "transfer",
                str(clips / "walk.bvh"),
                str(clips / "sneak.bvh"),
                "-o",
                str(out),
                "--report",
                str(tmp_path / "r.json"),
            ]
        )
        == 0
    )
    assert [dst.name for _, dst, _ in renames] == ["out.bvh", "r.json"]
    for src, dst, _ in renames:
        assert src.parent == dst.parent and src.name.startswith(f".{dst.name}.")
    assert renames[0][2] == "old export"  # the old file was whole until the rename
    assert read_bvh(out).num_frames == 45
    assert visible(tmp_path) == ["out.bvh", "r.json"]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_convert_writes_atomically_too(clips, tmp_path, monkeypatch, capsys):
    out = tmp_path / "c.bvh"
    renames = []
    real_replace = os.replace
    monkeypatch.setattr(
        files_module.os, "replace", lambda s, d: (renames.append(Path(s)), real_replace(s, d))
    )
    assert main(["convert", str(clips / "walk.bvh"), str(out)]) == 0
    assert len(renames) == 1 and renames[0].name.startswith(".c.bvh.")


# ------------------------------------------------------------ never replace a source
@pytest.fixture
def sources(clips, tmp_path) -> dict[str, Path]:
    """Copies of the clips in ``tmp_path``/src, with a symlink and a hard link to the walk."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("walk.bvh", "sneak.bvh"):
        (src / name).write_bytes((clips / name).read_bytes())
    (src / "link.bvh").symlink_to(src / "walk.bvh")
    os.link(src / "walk.bvh", src / "hard.bvh")
    return {
        "walk": src / "walk.bvh",
        "sneak": src / "sneak.bvh",
        "link": src / "link.bvh",
        "hard": src / "hard.bvh",
        "dir": src,
    }


@pytest.mark.parametrize("option", ["-o", "--both", "--report"])
@pytest.mark.parametrize("target", ["walk", "sneak", "link", "hard", "relative"])
def test_transfer_never_writes_over_base_or_style(sources, capsys, tmp_path, monkeypatch, option, target):
    before = {k: digest(sources[k]) for k in ("walk", "sneak")}
    monkeypatch.chdir(sources["dir"])
    path = "../src/./walk.bvh" if target == "relative" else sources[target]
    others = {"-o": tmp_path / "o.bvh", "--both": tmp_path / "b.bvh", "--report": tmp_path / "r.json"}
    others[option] = path
    args = ["transfer", "walk.bvh", sources["sneak"], "-o", others["-o"]]
    if option != "-o":
        args += [option, others[option]]
    code, _, err = _cli(capsys, *args)
    _one_line_error(code, err, "refusing to overwrite the input file")
    assert {k: digest(sources[k]) for k in ("walk", "sneak")} == before
    assert sources["link"].is_symlink()
    assert not (tmp_path / "o.bvh").exists()


@pytest.mark.parametrize("target", ["same", "link", "hard", "relative"])
def test_convert_never_writes_over_its_input(sources, capsys, monkeypatch, target):
    before = digest(sources["walk"])
    monkeypatch.chdir(sources["dir"])
    path = {"same": "walk.bvh", "link": "link.bvh", "hard": "hard.bvh", "relative": "../src/walk.bvh"}[target]
    code, _, err = _cli(capsys, "convert", "walk.bvh", path)
    _one_line_error(code, err, "refusing to overwrite the input file")
    assert digest(sources["walk"]) == before


def test_the_outputs_must_differ(clips, capsys, tmp_path):
    out = tmp_path / "o.bvh"
    code, _, err = _cli(capsys, "transfer", clips / "walk.bvh", clips / "sneak.bvh", "-o", out, "--both", out)
    _one_line_error(code, err, "must all be different")
    assert not out.exists()


# ---------------------------------------------------------------- failed exports
@pytest.fixture
def existing(tmp_path) -> tuple[Path, str]:
    """An earlier export the failed one must leave alone."""
    out = tmp_path / "out" / "result.bvh"
    out.parent.mkdir()
    save_motion(out, gait(0.5, frames=20))
    return out, digest(out)


def _run_both(clips, out, capsys):
    """``transfer`` and ``convert`` onto ``out``, each as (exit status, stderr)."""
    results = []
    for args in (
        ["transfer", clips / "walk.bvh", clips / "sneak.bvh", "-o", out],
        ["convert", clips / "walk.bvh", out],
    ):
        code, _, err = _cli(capsys, *args)
        results.append((code, err))
    return results


def _assert_intact(existing) -> None:
    out, before = existing
    assert digest(out) == before
    assert os.listdir(out.parent) == [out.name]  # no temporary file left behind


def test_disk_full_while_writing_leaves_the_old_file(clips, existing, capsys, monkeypatch):
    real_fdopen = os.fdopen

    class FillsUp:
        """A file on a disk that fills up half-way through the text."""

        def __init__(self, f):
            self.f = f

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, text):
            self.f.write(text[: len(text) // 2])
            self.f.flush()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __getattr__(self, name):
            return getattr(self.f, name)

    monkeypatch.setattr(files_module.os, "fdopen", lambda *a, **k: FillsUp(real_fdopen(*a, **k)))
    for code, err in _run_both(clips, existing[0], capsys):
        _one_line_error(
            code,
            err,
            f"{existing[0]}: cannot write (No space left on device)",
            "the existing file is unchanged",
        )
        _assert_intact(existing)


def test_disk_full_when_flushing_leaves_the_old_file(clips, existing, capsys, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files_module.os, "fsync", full)
    for code, err in _run_both(clips, existing[0], capsys):
        _one_line_error(code, err, "No space left on device", "the existing file is unchanged")
        _assert_intact(existing)


def test_a_folder_that_refuses_new_files_leaves_the_old_file(clips, existing, capsys, monkeypatch):
    def refused(*args, **kwargs):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(existing[0].parent))

    monkeypatch.setattr(files_module.tempfile, "mkstemp", refused)
    for code, err in _run_both(clips, existing[0], capsys):
        _one_line_error(
            code, err, f"{existing[0]}: cannot write (Permission denied)", "the existing file is unchanged"
        )
        _assert_intact(existing)


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="permissions do not bind the superuser"
)
def test_a_read_only_folder_leaves_the_old_file(clips, existing, capsys):
    folder = existing[0].parent
    folder.chmod(0o555)
    try:
        for code, err in _run_both(clips, existing[0], capsys):
            _one_line_error(code, err, "Permission denied", "the existing file is unchanged")
            _assert_intact(existing)
    finally:
        folder.chmod(0o755)


def test_a_missing_folder_is_one_line_and_writes_nothing(clips, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for code, err in _run_both(clips, Path("nowhere/x.bvh"), capsys):
        _one_line_error(
            code,
            err,
            "nowhere/x.bvh: cannot write",
            "the folder nowhere does not exist",
            "nothing was written",
        )
    # Checked before any work: the first output is not written when the report cannot be.
    code, _, err = _cli(
        capsys,
        "transfer",
        clips / "walk.bvh",
        clips / "sneak.bvh",
        "-o",
        "o.bvh",
        "--report",
        "nowhere/r.json",
    )
    _one_line_error(code, err, "nowhere/r.json", "does not exist")
    assert os.listdir(tmp_path) == []


def test_a_folder_as_the_output_is_one_line(clips, capsys, tmp_path):
    for code, err in _run_both(clips, tmp_path, capsys):
        _one_line_error(code, err, "cannot write")
    assert os.listdir(tmp_path) == []


def test_the_report_is_written_atomically_and_failures_keep_the_old_one(tmp_path, monkeypatch):
    report = tmp_path / "r.json"
    report.write_text('{"old": true}\n')

    def failing(fd):
        raise OSError(errno.EIO, "I/O error")

    monkeypatch.setattr(files_module.os, "fsync", failing)
    with pytest.raises(OSError, match="cannot write .I/O error.; the existing file is unchanged") as info:
        write_text_atomic(report, '{"new": true}\n')
    assert info.value.filename == str(report)
    assert report.read_text() == '{"old": true}\n' and os.listdir(tmp_path) == ["r.json"]


# -------------------------------------------------------------- killed mid-export
_FRAMES = 200_000

# The child: a 200,000-frame clip (two joints, 9 channels: about 15 MB of BVH), "ready" on
# stdout, then the export stylecomp does for every result.
_CHILD = f"""
import sys
import numpy as np
from stylecomp.core.skeleton import Skeleton
from stylecomp.io.bvh import BVHFile, write_bvh
sk = Skeleton(["Hips", "Chest"], [-1, 0], [[0, 0, 0], [0, 10, 0]],
              [("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
               ("Zrotation", "Xrotation", "Yrotation")], [1], [[0, 10, 0]])
values = np.round(np.random.default_rng(0).uniform(-90, 90, ({_FRAMES}, 9)), 4)
clip = BVHFile(sk, 1 / 30, values)
print("ready", flush=True)
write_bvh(sys.argv[1], clip)
print("done", flush=True)
"""


def _start(target: Path) -> subprocess.Popen:
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(target)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline() == "ready\n"
    return child


def _kill(child: subprocess.Popen) -> None:
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    child.stdout.close()


def _write_started(target: Path, old_stat: os.stat_result, before: set[str]) -> bool:
    """Whether the file system shows the export under way: a new file with data in it
    beside the target, or the target itself touched."""
    try:
        now = target.stat()
        if (now.st_ino, now.st_size, now.st_mtime_ns) != (
            old_stat.st_ino,
            old_stat.st_size,
            old_stat.st_mtime_ns,
        ):
            return True
    except FileNotFoundError:
        return True
    try:
        return any(p.name not in before and p.stat().st_size > 0 for p in target.parent.iterdir())
    except FileNotFoundError:  # a file that went away between listing and looking
        return False


def _assert_old_or_complete(target: Path, old: bytes) -> str:
    data = target.read_bytes()
    if data == old:
        return "old"
    clip = read_bvh(target)  # parses: not cut off anywhere
    assert clip.num_frames == _FRAMES and clip.values.shape == (_FRAMES, 9)
    return "new"


def test_an_export_killed_at_any_moment_leaves_the_old_file_or_the_new_one(tmp_path):
    target = tmp_path / "result.bvh"
    save_motion(target, gait(0.0, frames=30))
    old = target.read_bytes()
    for delay in (0.05, 0.1, 0.2, 0.4):
        child = _start(target)
        time.sleep(delay)
        _kill(child)
        _assert_old_or_complete(target, old)
        assert visible(tmp_path) == ["result.bvh"]
    # Killed the moment the data starts reaching the disk: the most exposed instant.
    old_stat, before = target.stat(), set(os.listdir(tmp_path))
    child = _start(target)
    deadline = time.monotonic() + 30
    while (
        child.poll() is None and not _write_started(target, old_stat, before) and time.monotonic() < deadline
    ):
        time.sleep(0.0005)
    _kill(child)
    _assert_old_or_complete(target, old)
    assert visible(tmp_path) == ["result.bvh"]
    leftovers = [p for p in tmp_path.iterdir() if p.name != "result.bvh"]
    # Named so a user can tell what it is: a partial stylecomp export of result.bvh.
    assert all(p.name.startswith(".result.bvh.") and p.name.endswith(".stylecomp-partial") for p in leftovers)
    # A writer that is not killed replaces the file whole; it leaves its own temporary file
    # nowhere, and removes a killed writer's (its lock died with it) once past the grace
    # time a live writer has between creating and locking its file.
    for p in leftovers:
        os.utime(p, (time.time() - 2 * GRACE_SECONDS,) * 2)
    child = _start(target)
    assert child.wait(timeout=60) == 0
    child.stdout.close()
    assert _assert_old_or_complete(target, old) == "new"
    assert os.listdir(tmp_path) == ["result.bvh"]


def test_a_fresh_temporary_file_of_another_writer_is_left_alone(tmp_path):
    import fcntl

    target = tmp_path / "x.bvh"
    busy = tmp_path / ".x.bvh.abcd1234.stylecomp-partial"  # another process writing x.bvh right now
    busy.write_text("half")
    os.utime(busy, (time.time() - 2 * STALE_SECONDS,) * 2)  # a long render: old, but locked
    fresh = tmp_path / ".z.bvh.abcd1234.stylecomp-partial"  # just created, not locked yet
    fresh.write_text("z")
    unrelated = tmp_path / ".y.bvh.abcd1234.tmp"  # not one of ours
    unrelated.write_text("y")
    os.utime(unrelated, (time.time() - 2 * STALE_SECONDS,) * 2)
    with open(busy, "rb") as holder:
        fcntl.flock(holder.fileno(), fcntl.LOCK_EX)
        write_bvh(target, parse_bvh(SMALL))
        assert busy.exists() and fresh.exists() and unrelated.exists()
    write_bvh(target, parse_bvh(SMALL))  # its writer has gone: the next write cleans it up
    assert not busy.exists() and fresh.exists() and unrelated.exists()


# ---------------------------------------------------------------- closed stdout
def test_a_reader_that_goes_away_ends_the_command_quietly(clips):
    """``stylecomp decompose a b | head -1``: no traceback and no error line for a closed pipe."""
    child = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "stylecomp",
            "decompose",
            str(clips / "walk.bvh"),
            str(clips / "sneak.bvh"),
            "-k",
            "40",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    child.stdout.close()  # before the command prints anything
    err = child.stderr.read()
    child.stderr.close()
    assert child.wait(timeout=60) == 1
    assert err == b""


# ------------------------------------------------------------ previews and sheets
@pytest.mark.parametrize("failure", ["disk full", "no OpenGL"])
def test_a_failed_render_keeps_the_earlier_preview(clips, tmp_path, capsys, monkeypatch, failure):
    import stylecomp.render as render_module
    from stylecomp.core.errors import StylecompError

    preview = tmp_path / "walk.gif"
    preview.write_bytes(b"GIF89a an earlier preview")
    written = []

    def half_then_fail(points, parents, path, *args, **kwargs):
        written.append(Path(path))
        Path(path).write_bytes(b"GIF89a half")
        if failure == "disk full":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        raise StylecompError("no OpenGL 3.3 context could be created")

    monkeypatch.setattr(render_module, "export_animation", half_then_fail)
    code, _, err = _cli(capsys, "render", clips / "walk.bvh", "-o", preview)
    _one_line_error(code, err, "No space left on device" if failure == "disk full" else "OpenGL")
    if failure == "disk full":
        assert f"{preview}: cannot write" in err and "unchanged" in err
    # The renderer wrote a hidden file with the target's suffix (it picks the format by it).
    assert written[0].parent == tmp_path and written[0].name.startswith(".walk.gif.")
    assert written[0].suffix == ".gif"
    assert preview.read_bytes() == b"GIF89a an earlier preview"
    assert os.listdir(tmp_path) == ["walk.gif"]


def test_a_render_replaces_the_preview_whole(clips, tmp_path, capsys, monkeypatch):
    import stylecomp.render as render_module

    preview = tmp_path / "walk.gif"
    preview.write_bytes(b"old")
    os.chmod(preview, 0o640)
    monkeypatch.setattr(
        render_module,
        "export_animation",
        lambda points, parents, path, *a, **k: Path(path).write_bytes(b"GIF89a new"),
    )
    code, out, _ = _cli(capsys, "render", clips / "walk.bvh", "-o", preview)
    assert code == 0 and "wrote" in out
    assert preview.read_bytes() == b"GIF89a new"
    assert (preview.stat().st_mode & 0o777) == 0o640  # an existing file keeps its permissions
    assert os.listdir(tmp_path) == ["walk.gif"]
