"""Autosave and crash recovery of the editing session (no Qt: the editor adds the timers).

Every running editor keeps its unsaved work in one file of its own in the state folder
(:func:`state_dir`): ``session-<pid>-<start>.stylecomp``, in the project format that
*Save session* writes, with an ``"autosave"`` entry saying when it was written and which
project file (if any) the work belongs to. Beside it the editor keeps a lock file,
``session-<pid>-<start>.lock``, locked for as long as it runs. The operating system drops
that lock when the process ends however it ends (a crash, ``kill -9``, a power cut), so an
autosave whose lock anyone can take is the work of an editor that did not quit cleanly:
:meth:`AutosaveStore.orphans` finds those and *claims* each (takes its lock), so two
editors starting at once never both recover, or delete, the same work. A clean quit
removes the editor's own files (:meth:`AutosaveStore.close`).

The lock, not the pid, says who is alive: a dead editor's pid may already belong to another
process. The pid in the name is there for people reading the folder; the start time makes
every editor's name new even when a pid comes round again.

Writes go through :func:`stylecomp.io.files.write_text_atomic` (a hidden temporary file with
a random name beside the target, flushed to the disk, then ``os.replace``), so a kill in the
middle of an autosave leaves the previous autosave whole.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from stylecomp.core.errors import StylecompError
from stylecomp.io.files import TEMP_TAG, write_text_atomic

from .model import PROJECT_SUFFIX, EditSession
from .schema import load_document

STATE_DIR_ENV = "STYLECOMP_STATE_DIR"
"""An environment variable naming the state folder itself (tests point it at a temporary one)."""
PREFIX = "session-"
LOCK_SUFFIX = ".lock"
# The subfolder of the state folder damaged autosaves are moved into.
DAMAGED = "damaged"
# A lock file with no autosave beside it is an editor that never saved anything, or one
# that is just starting (it creates the lock file, then locks it). Removing one younger
# than this could race with the second case, and costs nothing to leave.
STALE_LOCK_SECONDS = 60.0
_NAME = re.compile(rf"{PREFIX}(\d+)-([0-9a-f]+)")

# A platform test rather than ``except ImportError``, so that mypy checks the branch of the
# platform it runs on and skips the other (it knows msvcrt only on Windows).
# POSIX: an advisory lock on the whole file, dropped by the kernel when the holder dies.
if sys.platform != "win32":
    import fcntl

    def _try_lock(fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        return True

else:  # Windows: a byte-range lock, also dropped when the process ends
    import msvcrt

    def _try_lock(fd: int) -> bool:
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True


def state_dir(environ: Mapping[str, str] = os.environ) -> Path:
    """The folder for autosaves: ``$STYLECOMP_STATE_DIR``, else ``$XDG_STATE_HOME/stylecomp``,
    else ``~/.local/state/stylecomp`` (the XDG base directory defaults)."""
    if environ.get(STATE_DIR_ENV):
        return Path(environ[STATE_DIR_ENV]).expanduser()
    base = environ.get("XDG_STATE_HOME") or ""
    # The XDG specification says a relative XDG_STATE_HOME is invalid and must be ignored.
    root = Path(base) if os.path.isabs(base) else Path.home() / ".local" / "state"
    return root / "stylecomp"


def _unlink(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def _remove_temporaries(path: Path) -> None:
    """The hidden temporary files a writer of ``path`` killed mid-write left behind."""
    for leftover in path.parent.glob(f".{path.name}.*{TEMP_TAG}"):
        _unlink(leftover)


# ---------------------------------------------------------------------------- one editor's files
class AutosaveStore:
    """This editor's autosave file and lock, and the recovery of other editors' work.

    Parameters
    ----------
    folder : path-like, optional
        The state folder (:func:`state_dir` by default); made when first needed.
    pid : int, optional
        The process id to name the files by (this process by default).
    """

    def __init__(self, folder: str | os.PathLike | None = None, pid: int | None = None) -> None:
        self.folder = Path(folder) if folder is not None else state_dir()
        self.pid = os.getpid() if pid is None else int(pid)
        stem = f"{PREFIX}{self.pid}-{time.time_ns() // 1000:x}"
        self.path = self.folder / (stem + PROJECT_SUFFIX)
        self.lock_path = self.folder / (stem + LOCK_SUFFIX)
        self._lock_fd: int | None = None
        # Messages naming the damaged autosaves the last :meth:`orphans` moved aside.
        self.damaged: list[str] = []

    def claim(self) -> None:
        """Create and lock this editor's lock file (once): from now on it counts as alive."""
        if self._lock_fd is not None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o600)
        if not _try_lock(fd):  # a new name nobody else uses: only a broken folder gets here
            os.close(fd)
            raise OSError(f"cannot lock {self.lock_path}")
        self._lock_fd = fd

    def write(self, session: EditSession) -> Path:
        """Write the session's state to this editor's autosave (atomically); returns its path.

        Raises
        ------
        OSError
            When the state folder cannot be written; the previous autosave stays whole.
        """
        self.claim()
        data = session.project_data(self.folder)
        project = session.project_path
        data["autosave"] = {
            "pid": self.pid,
            "saved_at": time.time(),
            "project": None if project is None else str(Path(project).resolve()),
        }
        write_text_atomic(self.path, json.dumps(data, indent=2) + "\n")
        return self.path

    def discard(self) -> None:
        """Remove this editor's autosave (the work was saved, or there is none): keep the lock."""
        _unlink(self.path)

    def close(self) -> None:
        """A clean quit: remove the autosave and the lock file, and release the lock."""
        self.discard()
        if self._lock_fd is not None:
            # Closing the descriptor drops the lock; unlocked first, as Windows cannot delete
            # an open file. With the autosave gone nobody can mistake the lock for an orphan.
            os.close(self._lock_fd)
            self._lock_fd = None
            _unlink(self.lock_path)

    @property
    def exists(self) -> bool:
        """True when this editor has autosaved work on the disk."""
        return self.path.is_file()

    def orphans(self) -> list[Recovery]:
        """Autosaves of editors that did not quit cleanly, newest first, each claimed.

        Each returned :class:`Recovery` holds its lock until it is restored, discarded or
        released, so another editor starting meanwhile does not offer the same work. Lock
        files with no autosave whose editor is gone are removed.
        """
        self.damaged = []
        if not self.folder.is_dir():
            return []
        found = []
        for path in sorted(self.folder.glob(f"{PREFIX}*{PROJECT_SUFFIX}")):
            if path == self.path or not _NAME.fullmatch(path.stem):
                continue
            recovery = Recovery.claim(path)
            if recovery is not None and recovery.damaged:
                self.damaged.append(recovery.move_aside())
            elif recovery is not None:
                found.append(recovery)
        self._remove_stale_locks()
        return sorted(found, key=lambda r: r.saved_at, reverse=True)

    def _remove_stale_locks(self) -> None:
        cutoff = time.time() - STALE_LOCK_SECONDS
        for lock in self.folder.glob(f"{PREFIX}*{LOCK_SUFFIX}"):
            if lock == self.lock_path or lock.with_suffix(PROJECT_SUFFIX).exists():
                continue
            try:
                if lock.stat().st_mtime > cutoff:
                    continue
                fd = os.open(lock, os.O_RDWR)
            except OSError:
                continue
            try:
                if _try_lock(fd):
                    _unlink(lock)
            finally:
                os.close(fd)


# ---------------------------------------------------------------------------- a dead editor's work
RecoveryChoice = Literal["restore", "discard", "later"]


@dataclass
class Recovery:
    """The autosave of an editor that did not quit cleanly, claimed by this one.

    Attributes
    ----------
    path : Path
        The autosave file.
    pid : int
        The process id of the editor that wrote it.
    saved_at : float
        When it was written, seconds since the epoch (its file time if it does not say).
    clips : tuple of (str or None, str or None)
        Clip A's and clip B's files (a bundled sample by its name).
    project : str or None
        The project file the work belongs to, None for a session never saved.
    problem : str
        Why it cannot be restored (a clip is missing, the file is unreadable), "" if it can.
    """

    path: Path
    pid: int
    saved_at: float
    clips: tuple[str | None, str | None] = (None, None)
    project: str | None = None
    problem: str = ""
    damaged: bool = False
    _lock_fd: int | None = field(default=None, repr=False)

    @classmethod
    def claim(cls, path: Path) -> Recovery | None:
        """Take ``path``'s lock and read it; None when its editor is alive (or another
        editor claimed it first)."""
        lock = path.with_suffix(LOCK_SUFFIX)
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o600)
        except OSError:
            return None
        if not _try_lock(fd):
            os.close(fd)
            return None
        if not path.is_file():  # its editor quit cleanly between the listing and the lock
            os.close(fd)
            return None
        recovery = cls._read(path)
        recovery._lock_fd = fd
        return recovery

    @classmethod
    def _read(cls, path: Path) -> Recovery:
        match = _NAME.fullmatch(path.stem)
        pid = int(match.group(1)) if match else 0
        try:
            saved_at = path.stat().st_mtime
            data, _ = load_document(path, autosave=True)
        except OSError as exc:
            return cls(path, pid, time.time(), problem=f"{path}: unreadable autosave ({exc.strerror or exc})")
        except StylecompError as exc:
            return cls(path, pid, time.time(), problem=str(exc), damaged=True)
        info = data.get("autosave")
        info = info if isinstance(info, dict) else {}
        saved = info.get("saved_at")
        clips_data = data.get("clips")
        clips_data = clips_data if isinstance(clips_data, dict) else {}
        clips = (_clip_name(clips_data.get("a")), _clip_name(clips_data.get("b")))
        project = info.get("project") if isinstance(info.get("project"), str) else None
        recovery = cls(
            path, pid, float(saved) if isinstance(saved, (int, float)) else saved_at, clips, project
        )
        recovery.problem = recovery._missing(clips_data)
        return recovery

    def _missing(self, clips: dict) -> str:
        """Which clip file has gone since the autosave, as a sentence ("" when none has)."""
        for clip in ("a", "b", "c"):
            ref = clips.get(clip)
            if isinstance(ref, dict) and "sample" not in ref:
                absolute = ref.get("absolute")
                if not (isinstance(absolute, str) and Path(absolute).is_file()):
                    return f"clip {clip.upper()}, {absolute or ref.get('path')}, is missing"
        return ""

    @property
    def restorable(self) -> bool:
        return not self.problem

    def describe(self) -> str:
        """One line for the recovery prompt: which clips, which project, when."""
        names = " + ".join(Path(c).name for c in self.clips if c) or "no clips"
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(self.saved_at))
        project = f" of {Path(self.project).name}" if self.project else ""
        return f"unsaved work{project} ({names}), autosaved {when}"

    def restore(self, session: EditSession) -> None:
        """Open the autosaved work in ``session`` (unsaved, belonging to its project file).

        The autosave file stays until :meth:`discard`: call that once the work is safe in
        the new editor's own autosave, so no moment exists where it is in neither.

        Raises
        ------
        StylecompError
            When a clip is missing or the autosave cannot be read; ``session`` is unchanged.
        """
        if self.problem:
            raise StylecompError(f"cannot restore the autosaved session: {self.problem}")
        session.recover_project(self.path, self.project_file())

    def project_file(self) -> str | None:
        """The project file the work belongs to, where it still is (None: save asks a name)."""
        return self.project if self.project and Path(self.project).is_file() else None

    def move_aside(self) -> str:
        """Move a damaged autosave into the state folder's ``damaged/`` subfolder, so the
        next start is clean; returns the message that names it there and says why."""
        folder = self.path.parent / DAMAGED
        target = folder / self.path.name
        try:
            folder.mkdir(exist_ok=True)
            os.replace(self.path, target)
        except OSError as exc:
            message = f"A damaged autosave could not be moved aside ({exc.strerror or exc}); {self.problem}"
        else:
            message = f"A damaged autosave was moved to {target}: {self.problem}"
        _remove_temporaries(self.path)
        self.release()
        _unlink(self.path.with_suffix(LOCK_SUFFIX))
        return message

    def discard(self) -> None:
        """Delete the autosave (the work was restored elsewhere, or the user declined it)."""
        _unlink(self.path)
        _remove_temporaries(self.path)
        self.release()  # before the lock file goes: Windows cannot delete an open file
        _unlink(self.path.with_suffix(LOCK_SUFFIX))

    def release(self) -> None:
        """Let go of the claim and keep the file, to be offered again at the next start."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None


def _clip_name(ref) -> str | None:
    """The file a project's clip entry names: its absolute path, or a bundled sample's name."""
    if not isinstance(ref, dict):
        return None
    if "sample" in ref:
        return f"{ref['sample']}.bvh"
    return ref.get("absolute") or ref.get("path")
