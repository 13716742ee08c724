"""Outputs never destroy an input or anything that is not a regular file (issue 14, part 1).

Every command that writes checks its outputs before any work
(:func:`stylecomp.io.files.check_outputs`): an output that is one of its inputs by any path,
a FIFO, a socket, a device, a write-protected file (unless ``--force``) or a folder the user
cannot write is refused in one line naming the reason, and nothing at all is written. The
special files are made with ``mkfifo``/``mknod`` in a temporary folder; the full disk is a
real 200 kB tmpfs (mounted when the tests run as root, skipped otherwise); the cases that
need an ordinary user run the command as a user made for the test (skipped when the tests
are not root and cannot make one).
"""

from __future__ import annotations

import fcntl
import json
import multiprocessing
import os
import pwd
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from paths import PROJECT
from synthetic_gait import gait

from stylecomp.cli import main
from stylecomp.io import files as files_module
from stylecomp.io.bvh import read_bvh, save_motion
from stylecomp.io.files import GRACE_SECONDS, TEMP_TAG

ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
TEST_USER = "stylecomp-test"


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("clips")
    save_motion(d / "walk.bvh", gait(0.0, frames=40))
    save_motion(d / "sneak.bvh", gait(1.0, frames=44))
    return d


def _cli(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("stylecomp: error: "), err
    for needle in needles:
        assert needle in err, err


def _commands(clips: Path, out: Path) -> dict[str, list]:
    """Every writing command with ``out`` as its (first) output."""
    walk, sneak = clips / "walk.bvh", clips / "sneak.bvh"
    return {
        "transfer": ["transfer", walk, sneak, "-o", out],
        "transfer --both": ["transfer", walk, sneak, "-o", out.with_name("ok.bvh"), "--both", out],
        "transfer --report": ["transfer", walk, sneak, "-o", out.with_name("ok.bvh"), "--report", out],
        "convert": ["convert", walk, out],
        "render": ["render", walk, "-o", out],
    }


def _output_name(command: str) -> str:
    return "out.gif" if command == "render" else "out.bvh"


# ---------------------------------------------------------------- an input as the output
@pytest.mark.parametrize("how", ["same", "symlink", "hard link"])
def test_render_never_writes_over_its_input(clips, tmp_path, capsys, how):
    """``cp walk.bvh clip.gif; stylecomp render clip.gif -o clip.gif`` kept the clip? Now it is."""
    clip = tmp_path / "clip.gif"
    shutil.copy(clips / "walk.bvh", clip)
    before = clip.read_bytes()
    out = clip
    if how == "symlink":
        out = tmp_path / "preview.gif"
        out.symlink_to(clip)
    elif how == "hard link":
        out = tmp_path / "preview.gif"
        os.link(clip, out)
    code, _, err = _cli(capsys, "render", clip, "-o", out)
    _one_line_error(code, err, "refusing to overwrite the input file")
    assert clip.read_bytes() == before


def test_an_mp4_symlink_to_the_input_is_refused(clips, tmp_path, capsys):
    clip = tmp_path / "clip.mp4"
    shutil.copy(clips / "walk.bvh", clip)
    (tmp_path / "preview.mp4").symlink_to(clip)
    code, _, err = _cli(capsys, "render", clip, "-o", tmp_path / "preview.mp4")
    _one_line_error(code, err, "refusing to overwrite the input file")
    assert read_bvh(clip).num_frames == 40


# ---------------------------------------------------------------- not a regular file
def _make_special(kind: str, path: Path):
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(path))
        return sock
    elif kind == "device":
        if not ROOT:
            pytest.skip("mknod of a device needs the superuser")
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a /dev/null of our own
    elif kind == "folder":
        path.mkdir()
    return None


_WHAT = {
    "fifo": "is a FIFO (named pipe), not a regular file",
    "socket": "is a socket, not a regular file",
    "device": "is a character device, not a regular file",
    "folder": "Is a directory",
}


@pytest.mark.parametrize("kind", ["fifo", "socket", "device", "folder"])
@pytest.mark.parametrize("command", ["transfer", "transfer --both", "transfer --report", "convert", "render"])
def test_special_files_at_the_output_are_refused_with_the_reason(clips, tmp_path, capsys, kind, command):
    out = tmp_path / _output_name(command)
    keep = _make_special(kind, out)
    try:
        before = os.lstat(out)
        code, _, err = _cli(capsys, *_commands(clips, out)[command])
        _one_line_error(code, err, str(out), _WHAT[kind])
        after = os.lstat(out)
        assert stat.S_IFMT(after.st_mode) == stat.S_IFMT(before.st_mode) and after.st_ino == before.st_ino
        assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # nothing else written
    finally:
        if keep is not None:
            keep.close()


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_symlink_to_a_special_file_is_refused(clips, tmp_path, capsys, kind):
    target = tmp_path / "special"
    _make_special(kind, target)
    (tmp_path / "out.bvh").symlink_to(target)
    code, _, err = _cli(capsys, "convert", clips / "walk.bvh", tmp_path / "out.bvh")
    _one_line_error(code, err, "not a regular file")
    assert not stat.S_ISREG(os.stat(target).st_mode)


@pytest.mark.skipif(
    not ROOT,
    reason="as an ordinary user /dev/null cannot be replaced anyway "
    "(test_an_ordinary_user_is_told_what_is_wrong covers that case)",
)
@pytest.mark.parametrize("command", ["convert", "render", "transfer"])
def test_dev_null_is_never_replaced_even_by_root(clips, capsys, command):
    before = os.stat("/dev/null")
    args = {
        "convert": ["convert", clips / "walk.bvh", "/dev/null"],
        "render": ["render", clips / "walk.bvh", "-o", "/dev/null.gif"],
        "transfer": ["transfer", clips / "walk.bvh", clips / "sneak.bvh", "-o", "/dev/null"],
    }[command]
    if command == "render":
        args[-1] = "/dev/null"
    code, _, err = _cli(capsys, *args)
    _one_line_error(code, err, "/dev/null")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev and after.st_ino == before.st_ino


def test_the_writer_itself_refuses_a_special_file(tmp_path):
    """Below the commands too: the one atomic writer never renames over a FIFO."""
    from stylecomp.io.files import OutputError, write_text_atomic

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="FIFO"):
        write_text_atomic(fifo, "text")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert os.listdir(tmp_path) == ["pipe"]


# ---------------------------------------------------------------- write-protected
@pytest.mark.parametrize("command", ["transfer", "transfer --both", "transfer --report", "convert", "render"])
def test_a_write_protected_output_needs_force(clips, tmp_path, capsys, monkeypatch, command):
    import stylecomp.render as render_module

    monkeypatch.setattr(
        render_module,
        "export_animation",
        lambda points, parents, path, *a, **k: Path(path).write_bytes(b"GIF89a new"),
    )
    out = tmp_path / _output_name(command)
    out.write_bytes(b"protected")
    out.chmod(0o444)
    args = _commands(clips, out)[command]
    code, _, err = _cli(capsys, *args)
    _one_line_error(code, err, str(out), "write-protected (mode 0444)", "--force")
    assert out.read_bytes() == b"protected"
    assert not (tmp_path / "ok.bvh").exists()  # nothing at all was written
    code, out_text, err = _cli(capsys, *args, "--force")
    assert code == 0, err
    assert out.read_bytes() != b"protected"
    assert stat.S_IMODE(out.stat().st_mode) == 0o444  # it keeps its protection


def test_samples_and_demo_take_force_too(tmp_path, capsys):
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "walk.bvh").write_text("mine")
    (folder / "walk.bvh").chmod(0o444)
    code, _, err = _cli(capsys, "samples", "--out", folder, "--only", "walk")
    _one_line_error(code, err, "write-protected")
    assert (folder / "walk.bvh").read_text() == "mine"
    assert _cli(capsys, "samples", "--out", folder, "--only", "walk", "--force")[0] == 0
    demo = tmp_path / "demo"
    demo.mkdir()
    (demo / "sneaky_walk.json").write_text("{}")
    (demo / "sneaky_walk.json").chmod(0o444)
    code, _, err = _cli(capsys, "demo", "--out", demo, "--no-images")
    _one_line_error(code, err, "sneaky_walk.json", "write-protected")
    assert sorted(p.name for p in demo.iterdir()) == ["sneaky_walk.json"]


# ---------------------------------------------------------------- all or none
def test_transfer_writes_every_output_or_none(clips, tmp_path, capsys, monkeypatch):
    """A report that cannot be written leaves ``ok.bvh`` unwritten: the check comes first,
    and a failure while writing (here the report's temporary file refused) renames nothing."""
    ok = tmp_path / "ok.bvh"
    real = files_module.tempfile.mkstemp
    made = []

    def refuse_the_report(*args, **kwargs):
        if kwargs.get("prefix", "").startswith(".r.json"):
            raise PermissionError(13, "Permission denied")
        made.append(real(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(files_module.tempfile, "mkstemp", refuse_the_report)
    code, out, err = _cli(
        capsys,
        "transfer",
        clips / "walk.bvh",
        clips / "sneak.bvh",
        "-o",
        ok,
        "--both",
        tmp_path / "both.bvh",
        "--report",
        tmp_path / "r.json",
    )
    _one_line_error(code, err, "r.json: cannot write (Permission denied)")
    assert len(made) == 2 and out == ""  # both BVH texts were staged, then withdrawn
    assert os.listdir(tmp_path) == []


@pytest.fixture
def read_only_folder(tmp_path):
    """A folder on a read-only file system (a real one, mounted read-only), where even the
    superuser cannot create files."""
    if not ROOT:
        pytest.skip(
            "mounting a read-only tmpfs needs the superuser; the ordinary-user case is "
            "test_an_ordinary_user_is_told_what_is_wrong"
        )
    folder = tmp_path / "ro"
    folder.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)]).returncode:
        pytest.skip("tmpfs cannot be mounted here")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_a_report_in_a_read_only_folder_writes_nothing(clips, tmp_path, capsys, read_only_folder):
    ok = tmp_path / "ok.bvh"
    code, _, err = _cli(
        capsys,
        "transfer",
        clips / "walk.bvh",
        clips / "sneak.bvh",
        "-o",
        ok,
        "--report",
        read_only_folder / "r.json",
    )
    _one_line_error(code, err, "r.json: cannot write (Permission denied)", "may not create files")
    assert not ok.exists()


# ---------------------------------------------------------------- a full disk
@pytest.fixture
def small_disk(tmp_path):
    """A real 200 kB tmpfs: ffmpeg runs out of space there while writing a 640x480 MP4."""
    if not ROOT:
        pytest.skip("mounting a small tmpfs needs the superuser")
    folder = tmp_path / "disk"
    folder.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(folder)]).returncode:
        pytest.skip("tmpfs cannot be mounted here")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_an_mp4_on_a_full_disk_fails_and_keeps_the_old_preview(clips, small_disk, capsys):
    pytest.importorskip("imageio_ffmpeg")
    preview = small_disk / "preview.mp4"
    preview.write_bytes(b"the earlier preview")
    from stylecomp.samples import sample_path

    # The bundled walk (132 frames) makes an MP4 of 295 kB at this size.
    code, out, err = _cli(capsys, "render", sample_path("walk"), "-o", preview, "--size", "640x480")
    assert code == 2 and "wrote" not in out
    assert err == (
        f"stylecomp: error: {preview}: cannot write (No space left on device); "
        "the existing file is unchanged\n"
    )
    assert preview.read_bytes() == b"the earlier preview"
    assert os.listdir(small_disk) == ["preview.mp4"]


def test_an_ffmpeg_failure_fails_the_write(tmp_path, monkeypatch):
    """Whatever makes ffmpeg exit with an error (here a codec it does not have) fails the
    export with ffmpeg's reason; the earlier preview stays."""
    pytest.importorskip("imageio_ffmpeg")
    import numpy as np

    from stylecomp.core.errors import StylecompError
    from stylecomp.io.files import replacing
    from stylecomp.render import offscreen

    preview = tmp_path / "p.mp4"
    preview.write_bytes(b"old")
    real_popen = subprocess.Popen

    def bad_codec(cmd, *args, **kwargs):
        cmd = [("no-such-codec" if c == "libx264" else c) for c in cmd]
        return real_popen(cmd, *args, **kwargs)

    monkeypatch.setattr(offscreen.subprocess, "Popen", bad_codec)
    frames = (np.zeros((32, 32, 3), np.uint8) for _ in range(3))
    with pytest.raises(StylecompError, match="ffmpeg could not write the MP4"):
        with replacing(preview, keep_suffix=True) as tmp:
            offscreen._write_mp4(Path(tmp), frames, (32, 32), 30.0)
    assert preview.read_bytes() == b"old" and os.listdir(tmp_path) == ["p.mp4"]


# ---------------------------------------------------------------- the temporary files
def test_the_temporary_name_is_random_and_a_planted_link_is_never_followed(tmp_path, monkeypatch):
    """A link planted at a temporary name (even the very name the generator draws first)
    is skipped: the temporary file is made with O_EXCL, never through a link."""
    import tempfile as tempfile_module

    from stylecomp.io import bvh
    from stylecomp.session.model import EditSession

    victim = tmp_path / "victim"
    victim.write_text("root's file")
    for name in (".x.stylecomp.tmp", f".x.stylecomp.planted1{TEMP_TAG}", f".x.stylecomp.abcdefgh{TEMP_TAG}"):
        (tmp_path / name).symlink_to(victim)
    names = iter(["planted1", "abcdefgh", "realname"])
    monkeypatch.setattr(tempfile_module, "_get_candidate_names", lambda: names)
    save_motion(tmp_path / "a.bvh", gait(0.0, frames=10))
    save_motion(tmp_path / "b.bvh", gait(1.0, frames=10))
    monkeypatch.setattr(tempfile_module, "_get_candidate_names", lambda: names)
    session = EditSession(bvh)
    session.open_clips(tmp_path / "a.bvh", tmp_path / "b.bvh")
    session.save_project(tmp_path / "x.stylecomp")
    assert victim.read_text() == "root's file"
    assert json.loads((tmp_path / "x.stylecomp").read_text())["format"] == "stylecomp-session"
    assert all((tmp_path / n).is_symlink() for n in (".x.stylecomp.tmp", f".x.stylecomp.planted1{TEMP_TAG}"))


def _save_many(args) -> None:
    from stylecomp.io import bvh
    from stylecomp.session.model import EditSession

    folder, index = args
    session = EditSession(bvh)
    session.open_clips(Path(folder) / "a.bvh", Path(folder) / "b.bvh")
    for k in range(40):
        session.set_amount(0.01 * (index * 100 + k))
        session.save_project(Path(folder) / "shared.stylecomp")


def test_concurrent_session_saves_never_expose_a_partial_file(tmp_path):
    save_motion(tmp_path / "a.bvh", gait(0.0, frames=10))
    save_motion(tmp_path / "b.bvh", gait(1.0, frames=10))
    target = tmp_path / "shared.stylecomp"
    with multiprocessing.get_context("spawn").Pool(3) as pool:
        pending = pool.map_async(_save_many, [(str(tmp_path), i) for i in range(3)])
        reads = 0
        while not pending.ready():
            if target.exists():
                data = json.loads(target.read_text())  # always a whole document
                assert data["format"] == "stylecomp-session"
                reads += 1
        pending.get(timeout=120)
    assert reads > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bvh", "b.bvh", "shared.stylecomp"]


def _abandoned(folder: Path, name: str) -> Path:
    """A killed writer's temporary file: unlocked, and older than the grace time."""
    path = folder / f".{name}.k1ll3d00{TEMP_TAG}"
    path.write_text("half an export")
    os.utime(path, (time.time() - 2 * GRACE_SECONDS,) * 2)
    return path


@pytest.mark.parametrize("command", ["convert", "render", "transfer", "transfer of a bad clip"])
def test_killed_writers_files_go_at_the_next_start_of_any_command_writing_there(
    clips, tmp_path, capsys, monkeypatch, command
):
    import stylecomp.render as render_module

    monkeypatch.setattr(
        render_module,
        "export_animation",
        lambda points, parents, path, *a, **k: Path(path).write_bytes(b"GIF89a"),
    )
    left = [_abandoned(tmp_path, "other.bvh"), _abandoned(tmp_path, "preview.gif")]
    live = tmp_path / f".busy.bvh.l1ve0000{TEMP_TAG}"
    live.write_text("another writer at work")
    os.utime(live, (time.time() - 2 * GRACE_SECONDS,) * 2)
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT x\n")
    args = {
        "convert": ["convert", clips / "walk.bvh", tmp_path / "new.bvh"],
        "render": ["render", clips / "walk.bvh", "-o", tmp_path / "new.gif"],
        "transfer": ["transfer", clips / "walk.bvh", clips / "sneak.bvh", "-o", tmp_path / "new.bvh"],
        "transfer of a bad clip": ["transfer", bad, clips / "sneak.bvh", "-o", tmp_path / "new.bvh"],
    }[command]
    with open(live, "rb") as holder:
        fcntl.flock(holder.fileno(), fcntl.LOCK_EX)  # as a live writer holds its own
        code, _, err = _cli(capsys, *args)
        assert code == (2 if "bad" in command else 0), err
    assert not any(p.exists() for p in left)
    assert live.exists()


# ---------------------------------------------------------------- an ordinary user
def _test_user() -> pwd.struct_passwd:
    if not ROOT:
        pytest.skip("making a user for the test needs the superuser")
    try:
        return pwd.getpwnam(TEST_USER)
    except KeyError:
        pass
    made = subprocess.run(
        ["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", TEST_USER],
        capture_output=True,
        text=True,
    )
    try:
        return pwd.getpwnam(TEST_USER)
    except KeyError:
        pytest.skip(f"cannot make a user for the test: {made.stderr.strip()}")


# The interpreter may live where an ordinary user cannot read it (a pyenv under /root), so
# the command starts as root, imports everything it will need, and then becomes the user
# before it runs: from there on the kernel checks every file access as that user's.
_AS_USER = """
import os, sys
import stylecomp.cli, stylecomp.commands.convert, stylecomp.commands.transfer
import stylecomp.core.decompose, stylecomp.core.pipeline, stylecomp.core.report, stylecomp.io.bvh
import sklearn.decomposition, scipy.signal, scipy.spatial.transform, json, tempfile
import encodings.ascii, encodings.utf_8, encodings.latin_1
uid, gid = int(sys.argv[1]), int(sys.argv[2])
os.setgroups([]); os.setgid(gid); os.setuid(uid)
assert os.geteuid() == uid
sys.exit(stylecomp.cli.main(sys.argv[3:]))
"""


def _as_user(user, *args, cwd: Path) -> subprocess.CompletedProcess:
    env = {
        "PATH": os.environ.get("PATH", ""),
        "HOME": str(cwd),
        "PYTHONPATH": str(PROJECT),
        "STYLECOMP_STATE_DIR": str(cwd / "state"),
    }
    return subprocess.run(
        [sys.executable, "-c", _AS_USER, str(user.pw_uid), str(user.pw_gid), *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=300,
    )


@pytest.fixture
def user_folder(clips):
    user = _test_user()
    folder = Path(tempfile.mkdtemp(prefix="stylecomp-user-"))
    os.chmod(folder, 0o755)
    for name in ("walk.bvh", "sneak.bvh"):
        shutil.copy(clips / name, folder / name)
        os.chmod(folder / name, 0o644)
    os.chown(folder, user.pw_uid, user.pw_gid)
    yield user, folder
    shutil.rmtree(folder)


def test_an_ordinary_user_is_told_what_is_wrong(user_folder):
    user, folder = user_folder
    locked = folder / "locked"
    locked.mkdir()  # root's, 0755: the user may not create files in it
    mine = folder / "mine.bvh"
    cases = [
        (["convert", "walk.bvh", "/dev/null"], "/dev/null: is a character device, not a regular file"),
        (
            ["convert", "walk.bvh", "locked/x.bvh"],
            "locked/x.bvh: cannot write (Permission denied): you may not create files in the folder locked",
        ),
        (
            ["transfer", "walk.bvh", "sneak.bvh", "-o", "ok.bvh", "--report", "locked/r.json"],
            "locked/r.json: cannot write (Permission denied)",
        ),
    ]
    for args, message in cases:
        result = _as_user(user, *args, cwd=folder)
        assert result.returncode == 2, result.stderr
        assert result.stderr.count("\n") == 1 and message in result.stderr, result.stderr
    assert not (folder / "ok.bvh").exists() and os.listdir(locked) == []
    # Write-protected by its owner: refused, then replaced with --force.
    assert _as_user(user, "convert", "walk.bvh", "mine.bvh", cwd=folder).returncode == 0
    os.chmod(mine, 0o444)
    result = _as_user(user, "convert", "sneak.bvh", "mine.bvh", cwd=folder)
    assert result.returncode == 2 and "write-protected (mode 0444)" in result.stderr
    assert read_bvh(mine).num_frames == 40
    assert _as_user(user, "convert", "sneak.bvh", "mine.bvh", "--force", cwd=folder).returncode == 0
    assert read_bvh(mine).num_frames == 44
