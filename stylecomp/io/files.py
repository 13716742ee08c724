"""Writing files so that a reader never sees half of one and a failure destroys nothing.

Every file stylecomp writes (BVH exports, reports) goes through :func:`write_text_atomic`:
the text goes to a hidden temporary file beside the target (``.NAME.XXXXXXXX.tmp``), is
flushed to the disk, and then renamed over the target in one step (``os.replace``). At
every moment the target is either the old file, byte for byte, or the complete new one:
a full disk, a read-only folder, a missing folder or a killed process leaves the old file
as it was. A process killed between creating the temporary file and renaming it leaves
that hidden file behind; the next successful write of the same target removes such
leftovers once they are an hour old (a live writer keeps its own file fresh).
:func:`replacing` gives the same guarantee to writers that want a file name (Pillow, ffmpeg).
"""

from __future__ import annotations

import os
import re
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager

# A leftover temporary file untouched for this long belongs to a writer that died: even a
# 100 MB export is written in seconds, and a live writer's file changes as it writes.
STALE_SECONDS = 3600.0


def _new_file_mode() -> int:
    """Permissions a plain ``open(path, "w")`` would give (mkstemp makes files 0600)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except OSError:
        pass
    return 0o644  # the usual umask 022, where the process's umask cannot be read safely


def _write_error(exc: OSError, path: str | os.PathLike, folder: str, existed: bool) -> OSError:
    """``exc`` restated for the user: which file, why, and that nothing was lost."""
    if isinstance(exc, FileNotFoundError) and not os.path.isdir(folder):
        why = f"the folder {os.path.dirname(os.fspath(path)) or folder} does not exist"
    else:
        why = exc.strerror or str(exc)
    kept = "the existing file is unchanged" if existed else "nothing was written"
    return OSError(exc.errno, f"cannot write ({why}); {kept}", os.fspath(path))


def _temp_pattern(name: str) -> re.Pattern:
    # mkstemp's random part is 8 characters of [a-z0-9_]; :func:`replacing` may add the
    # target's own suffix, for writers that choose the format by it.
    return re.compile(rf"\.{re.escape(name)}\.[a-z0-9_]{{8}}\.tmp(\.[A-Za-z0-9]+)?")


def _remove_stale(folder: str, name: str) -> None:
    """Delete ``.NAME.XXXXXXXX.tmp`` files in ``folder`` older than :data:`STALE_SECONDS`."""
    pattern = _temp_pattern(name)
    cutoff = time.time() - STALE_SECONDS
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        try:
            if pattern.fullmatch(entry.name) and entry.is_file(follow_symlinks=False) \
                    and entry.stat(follow_symlinks=False).st_mtime < cutoff:
                os.unlink(entry.path)
        except OSError:
            pass  # someone else's file, or already gone: not ours to insist on


def _sync_folder(folder: str) -> None:
    """Make the rename itself durable (POSIX); a no-op where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Replace ``path`` with ``text`` (UTF-8, ``\\n`` line ends) all at once.

    Through a symbolic link the file it points to is replaced. An existing file keeps its
    permissions; a new one gets the process's umask.

    Raises
    ------
    OSError
        When the file cannot be written (no folder, no permission, no space). Its
        ``filename`` is ``path`` and its ``strerror`` says why and that an existing file is
        unchanged; no temporary file is left behind.
    """
    with replacing(path) as tmp:
        with os.fdopen(os.open(tmp, os.O_WRONLY | os.O_TRUNC), "w", encoding="utf-8", newline="\n") as f:
            f.write(text)


@contextmanager
def replacing(path: str | os.PathLike, keep_suffix: bool = False) -> Iterator[str]:
    """A hidden temporary path beside ``path``, renamed over it when the block succeeds.

    For writers that take a file name rather than text (Pillow, ffmpeg): they write the
    temporary file by whatever means, and ``path`` changes only by the final rename, so a
    failure or a killed process leaves an existing file as it was.

    Parameters
    ----------
    path : path-like
        The file to replace (through a symbolic link, the file it points to).
    keep_suffix : bool
        End the temporary name with ``path``'s own suffix (``.tmp.gif``), for writers that
        pick the format from it.

    Raises
    ------
    OSError
        As :func:`write_text_atomic`: naming ``path``, saying why and that nothing was lost.
    """
    target = os.path.realpath(path)
    folder, name = os.path.split(target)
    existed = os.path.isfile(target)
    mode = os.stat(target).st_mode & 0o777 if existed else _new_file_mode()
    suffix = ".tmp" + (os.path.splitext(name)[1] if keep_suffix else "")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=suffix)
        os.close(fd)
    except OSError as exc:
        raise _write_error(exc, path, folder, existed) from None
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise _write_error(exc, path, folder, existed) from None
        raise
    _sync_folder(folder)
    _remove_stale(folder, name)
