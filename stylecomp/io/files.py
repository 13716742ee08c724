"""Writing files so that a reader never sees half of one and a failure destroys nothing.

Every file stylecomp writes (BVH exports, reports, previews, sessions, autosaves) goes
through :func:`replacing` (or :func:`write_text_atomic` and :func:`write_texts_atomic`,
which use it): the data goes to a hidden temporary file beside the target,
``.NAME.XXXXXXXX.stylecomp-partial`` (a random part, so nobody can plant anything at the
name in advance; created with ``O_EXCL``, so nothing already there is followed), is flushed
to the disk and then renamed over the target in one step (``os.replace``). At every moment
the target is either the old file, byte for byte, or the complete new one: a full disk, a
read-only folder, a missing folder or a killed process leaves the old file as it was.

A writer holds a lock on its temporary file for as long as it writes (the kernel drops it
when the process dies, however it dies), so the next write into the same folder, by any
command, removes the temporary files of writers that were killed, and leaves those of
writers still at work alone.

Before anything is computed, each command checks its outputs with :func:`check_outputs`:
an output that is one of the command's inputs (by any path: a symbolic link, a hard link, a
relative path), anything at the output path that is not a regular file (a folder, a FIFO, a
socket, a device such as ``/dev/null``), a write-protected file (unless forced), a missing
folder or one the user cannot create files in is refused, naming the file and the reason.
"""

from __future__ import annotations

import errno
import os
import re
import stat
import tempfile
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager

from stylecomp.core.errors import StylecompError

# What a temporary file's name ends with, so a user who sees one can tell what it is.
TEMP_TAG = ".stylecomp-partial"
# An unlocked temporary file younger than this may belong to a writer that has created it
# and not yet locked it (a few microseconds); older and unlocked, its writer is gone.
GRACE_SECONDS = 10.0
# Where files cannot be locked (no fcntl), an abandoned temporary file is one left this long.
STALE_SECONDS = 3600.0
# mkstemp's random part is 8 characters of [a-z0-9_]; the target's own suffix may follow,
# for writers that choose the format by it.
_TEMP = re.compile(rf"\..+\.[a-z0-9_]{{8}}{re.escape(TEMP_TAG)}(\.[A-Za-z0-9]+)?")

try:  # POSIX
    import fcntl

    _HAS_FCNTL = True

    def _lock(fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        return True

except ImportError:  # pragma: no cover - Windows: temporary files are judged by their age
    _HAS_FCNTL = False

    def _lock(fd: int) -> bool:
        return True


class OutputError(StylecompError):
    """An output that must not be written: it names the file and says why."""


# ---------------------------------------------------------------------------- checks
def _kind(mode: int) -> str | None:
    """What a file of ``mode`` is, when it is not a regular file."""
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return name
    return None if stat.S_ISREG(mode) else "not a regular file"


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when both paths name one file: the same inode, or (for a path that does not
    exist yet) the same place once links and ``..`` are resolved."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_output(
    path: str | os.PathLike,
    inputs: Iterable[str | os.PathLike] = (),
    *,
    force: bool = False,
    what: str = "output",
) -> None:
    """Refuse ``path`` as an output, before any work, when writing it could destroy something.

    Raises
    ------
    OutputError
        When ``path`` is (or resolves to) one of ``inputs``; when something that is not a
        regular file is there (a folder, FIFO, socket or device); when it is write-protected
        and not ``force``; when its folder does not exist or the user cannot create files
        in it.
    """
    shown = os.fspath(path)
    for source in inputs:
        if same_file(path, source):
            raise OutputError(
                f"{shown}: refusing to overwrite the input file {os.fspath(source)} "
                f"with the {what}; choose another name"
            )
    target = os.path.realpath(path)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(f"{shown}: cannot write ({exc.strerror}); nothing was written") from None
    if st is not None:
        kind = _kind(st.st_mode)
        if kind == "a folder":
            raise OutputError(f"{shown}: cannot write (Is a directory); nothing was written")
        if kind is not None:
            raise OutputError(
                f"{shown}: is {kind}, not a regular file; refusing to replace it (nothing was written)"
            )
        if not force and _write_protected(target, st):
            raise OutputError(
                f"{shown}: is write-protected (mode {stat.S_IMODE(st.st_mode):04o}); "
                "refusing to replace it (use --force to replace it anyway)"
            )
    folder = os.path.dirname(target)
    if not os.path.isdir(folder):
        raise OutputError(
            f"{shown}: cannot write: the folder "
            f"{os.path.dirname(shown) or folder} does not exist; nothing was written"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(
            f"{shown}: cannot write (Permission denied): you may not create files in "
            f"the folder {os.path.dirname(shown) or folder}; nothing was written"
        )


def _write_protected(target: str, st: os.stat_result) -> bool:
    """A file nobody may write (mode 0444), or one this user may not: replacing it by a
    rename would silently undo that protection."""
    return not (st.st_mode & 0o222) or not os.access(target, os.W_OK)


def check_outputs(
    outputs: Sequence[str | os.PathLike | None],
    inputs: Iterable[str | os.PathLike] = (),
    *,
    force: bool = False,
) -> None:
    """:func:`check_output` for every output (None entries skipped), that they differ from
    each other, and the removal of killed writers' temporary files in their folders."""
    paths = [p for p in outputs if p is not None]
    inputs = [p for p in inputs if p is not None]
    for path in paths:
        check_output(path, inputs, force=force)
    for i, p in enumerate(paths):
        for q in paths[i + 1 :]:
            if same_file(p, q):
                raise OutputError(
                    f"{os.fspath(q)}: named twice as an output; the outputs must all be different files"
                )
    for folder in {os.path.dirname(os.path.realpath(p)) for p in paths}:
        remove_abandoned(folder)


def remove_abandoned(folder: str | os.PathLike) -> list[str]:
    """Delete the temporary files of killed writers in ``folder``; returns their names.

    A temporary file whose lock anyone can take has no writer any more (the lock goes with
    the process). Files younger than :data:`GRACE_SECONDS` are left alone, since a writer
    creates its file an instant before it locks it.
    """
    removed: list[str] = []
    try:
        entries = list(os.scandir(os.fspath(folder)))
    except OSError:
        return removed
    now = time.time()
    for entry in entries:
        if not _TEMP.fullmatch(entry.name):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if not stat.S_ISREG(st.st_mode) or st.st_mtime > now - GRACE_SECONDS:
                continue
            if not _HAS_FCNTL:
                if st.st_mtime < now - STALE_SECONDS:
                    os.unlink(entry.path)
                    removed.append(entry.name)
                continue
            fd = os.open(
                entry.path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
            )
            try:
                if _lock(fd) and os.fstat(fd).st_ino == os.stat(entry.path, follow_symlinks=False).st_ino:
                    os.unlink(entry.path)
                    removed.append(entry.name)
            finally:
                os.close(fd)
        except OSError:
            pass  # someone else's file, or already gone: not ours to insist on
    return removed


# ---------------------------------------------------------------------------- writing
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
        if exc.errno in (errno.EACCES, errno.EPERM) and not os.access(folder, os.W_OK | os.X_OK):
            why += f": you may not create files in the folder {folder}"
    kept = "the existing file is unchanged" if existed else "nothing was written"
    return OSError(exc.errno, f"cannot write ({why}); {kept}", os.fspath(path))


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


class _Staged:
    """One target's temporary file, locked and open, until it is renamed or removed."""

    def __init__(self, path: str | os.PathLike, keep_suffix: bool) -> None:
        self.path = path
        self.target = os.path.realpath(path)
        self.folder, name = os.path.split(self.target)
        try:
            st = os.stat(self.target)
        except FileNotFoundError:
            st = None
        except OSError as exc:
            raise _write_error(exc, path, self.folder, False) from None
        self.existed = st is not None
        if st is not None and not stat.S_ISREG(st.st_mode):
            kind = _kind(st.st_mode)
            if kind == "a folder":
                raise OSError(
                    errno.EISDIR, "cannot write (Is a directory); nothing was written", os.fspath(path)
                )
            raise OutputError(
                f"{os.fspath(path)}: is {kind}, not a regular file; refusing to replace it "
                "(nothing was written)"
            )
        self.mode = stat.S_IMODE(st.st_mode) if st is not None else _new_file_mode()
        suffix = TEMP_TAG + (os.path.splitext(name)[1] if keep_suffix else "")
        # Both become None once the file is closed, renamed or removed.
        self.fd: int | None
        self.tmp: str | None
        try:
            self.fd, self.tmp = tempfile.mkstemp(dir=self.folder, prefix=f".{name}.", suffix=suffix)
        except OSError as exc:
            raise _write_error(exc, path, self.folder, self.existed) from None
        _lock(self.fd)
        self.inode = os.fstat(self.fd).st_ino

    def finish(self) -> None:
        """Flush the data to the disk and give the file its permissions (before any rename)."""
        assert self.fd is not None and self.tmp is not None, "finish() after close() or commit()"
        os.fsync(self.fd)
        if hasattr(os, "fchmod"):
            os.fchmod(self.fd, self.mode)
        else:  # pragma: no cover - Windows
            os.chmod(self.tmp, self.mode)
        # Nobody has swapped the temporary file for a link or another file meanwhile.
        st = os.stat(self.tmp, follow_symlinks=False)
        if not stat.S_ISREG(st.st_mode) or st.st_ino != self.inode:
            raise OSError(errno.EEXIST, "the temporary file was replaced by another process", self.tmp)

    def commit(self) -> None:
        assert self.tmp is not None, "commit() twice, or after discard()"
        os.replace(self.tmp, self.target)
        self.tmp = None

    def discard(self) -> None:
        if self.tmp is not None:
            try:
                os.unlink(self.tmp)
            except OSError:
                pass
            self.tmp = None

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # drops the lock: a temporary file left now is abandoned
            self.fd = None

    def error(self, exc: OSError) -> OSError:
        return _write_error(exc, self.path, self.folder, self.existed)


@contextmanager
def _staging(paths: Sequence[tuple[str | os.PathLike, bool]]) -> Iterator[list[_Staged]]:
    """Temporary files for every target; all renamed when the block succeeds, none otherwise."""
    staged: list[_Staged] = []
    try:
        for path, keep_suffix in paths:
            staged.append(_Staged(path, keep_suffix))
        try:
            yield staged
            for s in staged:
                s.finish()
            for s in staged:
                s.commit()
        except OSError as exc:
            current = next((s for s in staged if s.tmp is not None), staged[-1])
            raise current.error(exc) from None
    finally:
        for s in staged:
            s.discard()
            s.close()
    for folder in {s.folder for s in staged}:
        _sync_folder(folder)
        remove_abandoned(folder)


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
        End the temporary name with ``path``'s own suffix (``.stylecomp-partial.gif``), for
        writers that pick the format from it.

    Raises
    ------
    OSError
        As :func:`write_text_atomic`: naming ``path``, saying why and that nothing was lost.
    OutputError
        When something other than a regular file is at ``path``.
    """
    with _staging([(path, keep_suffix)]) as (staged,):
        assert staged.tmp is not None  # open until the block ends
        yield staged.tmp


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
    write_texts_atomic([(path, text)])


def write_texts_atomic(items: Sequence[tuple[str | os.PathLike, str]]) -> None:
    """Write several files all or none: every text goes to its temporary file first, and
    only when all are on the disk are they renamed over their targets."""
    with _staging([(path, False) for path, _ in items]) as staged:
        for s, (_, text) in zip(staged, items):
            # The descriptor mkstemp opened (O_EXCL, so never through a planted link),
            # duplicated so the lock stays with the staged file until it is renamed.
            assert s.fd is not None  # open until the block ends
            with os.fdopen(os.dup(s.fd), "w", encoding="utf-8", newline="\n") as f:
                f.write(text)


# ---------------------------------------------------------------------------- reading
class InputError(StylecompError):
    """An input that is not a regular file, or larger than the reader takes."""


def read_input(path: str | os.PathLike, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, refused at once when it is something else.

    A FIFO would block the reader until someone writes to it, ``/dev/zero`` would be read
    until memory runs out: only regular files are read, and only up to ``limit`` bytes.
    The file is opened without blocking (a FIFO opens at once that way) and judged by the
    open descriptor, so nothing can swap it between the look and the read.

    Raises
    ------
    InputError
        Naming the file: what it is instead of a regular file, or its size and the limit.
    OSError
        When it cannot be opened (missing, no permission).
    """
    shown = os.fspath(path)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    try:
        st = os.fstat(fd)
        kind = _kind(st.st_mode)
        if kind == "a folder":
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), shown)
        if kind is not None:
            raise InputError(f"{shown}: is {kind}, not a regular file; only files can be read")
        if st.st_size > limit:
            raise InputError(
                f"{shown}: is {st.st_size / 2**20:,.0f} MiB; a {what} may be at most {limit / 2**20:,.0f} MiB"
            )
        with os.fdopen(os.dup(fd), "rb") as f:
            data = f.read(limit + 1)
    finally:
        os.close(fd)
    if len(data) > limit:  # it grew while being read
        raise InputError(f"{shown}: is larger than {limit / 2**20:,.0f} MiB, the most a {what} may be")
    return data
