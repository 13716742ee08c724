"""BVH reading and writing that keeps the file's own layout.

A :class:`BVHFile` is what the file says, nothing more: the skeleton (each joint's channels in
file order, End Site offsets, names verbatim), the exact frame time and the ``(F, C)`` channel
matrix. :meth:`BVHFile.to_motion` is the separate, reversible step to the analysis model, and
:func:`write_bvh` writes either back.

What the reader accepts
-----------------------
- 0 to 6 channels on any joint, in any order, position channels on any joint, each joint with
  its own rotation order; keywords and channel names in any case.
- End Sites present or absent, spelt ``End Site``, ``End site`` or ``End Site <name>``.
- Several ROOTs: each becomes a root joint (``parents == -1``).
- CRLF, CR and LF mixed in one file, tabs, runs of spaces, trailing whitespace, blank lines
  anywhere (blank lines between frames are skipped and never count as a frame), a UTF-8
  byte-order mark, UTF-16 or UTF-32 *with* a byte-order mark.
- Numbers as ``[+-]?(digits[.digits] | .digits)([eE][+-]?digits)?`` with ASCII digits
  (``-0``, ``+1``, ``.5``, ``1.87e-05``, ``1E-7``); the frame time exactly as written.

What it rejects, with ``file:line:column: what was expected``
---------------------------------------------------------------
Truncation anywhere (except inside the very last number, which no reader can detect),
non-numbers (``nan``, ``inf``, ``1_000``, non-ASCII digits, decimal commas), values that are
not finite (``1e999``), glued numbers (``0.0-7.5``), a frame with the wrong number of values,
a ``Frames:`` count that differs from the rows present *in either direction* (fewer rows is a
truncated file, more rows is text after the last frame or a wrong header: both lose data if
guessed), a missing ``MOTION``/``Frames:``/``Frame Time:``, a non-positive frame time,
unbalanced braces, duplicate joint names, unknown or duplicate channel names, a ``CHANNELS``
count that differs from the names listed, a JOINT inside an End Site, UTF-16 without a
byte-order mark, bytes that are not UTF-8, NUL bytes, and empty files.

Nothing is allocated from a count the file declares (``Frames:``, ``CHANNELS``): memory follows
the file's size. The hierarchy is parsed with an explicit stack, so depth is unlimited.

What the writer writes
----------------------
The standard layout Blender and MotionBuilder import: ``HIERARCHY``/``ROOT``/``JOINT``/
``End Site``/``OFFSET``/``CHANNELS`` indented with tabs, ``MOTION``, ``Frames: n``,
``Frame Time: t``. Every number is fixed-point (no exponent) with the fewest digits that read
back to the same double, so a round trip is exact.
"""

from __future__ import annotations

import codecs
import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from stylecomp.core.errors import StylecompError
from stylecomp.core.motion import Motion, Timed
from stylecomp.core.skeleton import ALL_CHANNELS, Skeleton
from stylecomp.io.files import read_input
from stylecomp.io.files import write_text_atomic as _write_atomic

__all__ = [
    "BVHError",
    "BVHFile",
    "format_bvh",
    "format_motion",
    "load_motion",
    "parse_bvh",
    "read_bvh",
    "save_motion",
    "write_bvh",
]

# ASCII digits only: Python's float() also takes '1_000', 'nan', 'inf' and Arabic-Indic digits,
# and the regex class \d matches non-ASCII digits too.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_GLUED = re.compile(rf"(?:{_NUMBER.pattern}){{2,}}")
_WHOLE = re.compile(r"[0-9]+")
_TOKEN = re.compile(r"\S+")
_FRAMES = re.compile(r"frames\s*:", re.IGNORECASE)
_FRAME_TIME = re.compile(r"frame\s*time\s*:", re.IGNORECASE)
_CHANNEL_NAMES = {name.lower(): name for name in ALL_CHANNELS}
# Everything a valid MOTION block may contain once line endings are normalised. A block made
# of other characters goes to the slow line-by-line scan, which either names the bad token or
# (for exotic but valid whitespace) reads it all the same.
_DATA_BYTES = b"0123456789eE+-. \t\n"
# No file holds 10**18 frames or channels; refusing longer counts also keeps int() away from
# the strings of over 4300 digits it refuses.
_MAX_COUNT_DIGITS = 18
# The largest file read: 25 times the longest real take seen (a 40 MB capture), and text of
# which the parse stays within a few GB.
MAX_FILE_BYTES = 1 << 30
# A header line longer than this is refused before it is split into tokens (names of 100,000
# characters still read).
MAX_HEADER_LINE = 1 << 20
# Characters a frame row may hold per value: the writer's longest number (1e300 written in
# fixed point is 301 digits) with room to spare, and a constant for the whitespace around.
MAX_ROW_CHARS_PER_VALUE = 400
MAX_ROW_EXTRA_CHARS = 4096


class BVHError(StylecompError):
    """A BVH file that cannot be read (or a clip that cannot be written), as one line.

    ``str(error)`` is ``"walk.bvh:133:8: expected a number after 'Frames:', found 'abc'"``;
    the parts that are unknown are left out.

    Attributes
    ----------
    message : str
        What is wrong, without the location.
    path : str or None
        The file's name as given by the caller.
    line, column : int or None
        1-based position of the problem.
    """

    def __init__(
        self, message: str, path: str | None = None, line: int | None = None, column: int | None = None
    ) -> None:
        super().__init__(message, path, line, column)
        self.message = message
        self.path = path
        self.line = line
        self.column = column

    def __str__(self) -> str:
        where = [str(part) for part in (self.path, self.line, self.column) if part is not None]
        return ":".join(where + [" " + self.message]) if where else self.message


@dataclass(eq=False)
class BVHFile(Timed):
    """A BVH clip in its file layout.

    Parameters
    ----------
    skeleton : Skeleton
        Hierarchy, offsets, End Sites and each joint's channels in file order.
    frame_time : float
        Seconds per frame, exactly as the file gives it.
    values : ndarray of float64, shape (F, C)
        The MOTION section: one row per frame, columns in the skeleton's channel order
        (degrees for rotations, file units for positions).
    """

    skeleton: Skeleton
    frame_time: float
    values: np.ndarray
    # The MOTION rows as the file spelt them (whitespace between values normalised), kept
    # only when asked for (``read_bvh(..., keep_rows=True)``): the writer then writes these
    # instead of re-spelling the same numbers, so an unchanged clip keeps its numbers byte
    # for byte.
    rows: list[str] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.frame_time = float(self.frame_time)
        if not math.isfinite(self.frame_time) or self.frame_time <= 0:
            raise ValueError(f"frame time must be positive and finite, got {self.frame_time}")
        self.values = np.asarray(self.values, dtype=np.float64)
        if self.values.ndim != 2 or self.values.shape[1] != self.skeleton.num_channels:
            raise ValueError(
                f"values have shape {self.values.shape}, expected (F, {self.skeleton.num_channels})"
            )

    @property
    def num_frames(self) -> int:
        return len(self.values)

    def to_motion(self) -> Motion:
        """The clip as a :class:`Motion` (quaternions and local translations)."""
        return Motion.from_channels(self.skeleton, self.values, self.frame_time)


# ---------------------------------------------------------------------------- decoding


def _location(prefix: bytes) -> tuple[int, int]:
    """1-based line and column just after ``prefix``, counting CRLF, CR and LF as breaks."""
    flat = prefix.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    last = flat.rfind(b"\n")
    column = len(flat[last + 1 :].decode("utf-8", "replace")) + 1
    return flat.count(b"\n") + 1, column


def _decode(data: str | bytes, name: str) -> str:
    """Text of the file: BOMs removed, every undecodable byte a located :class:`BVHError`."""
    if isinstance(data, str):
        return data[1:] if data.startswith("\ufeff") else data
    data = bytes(data)
    for bom, codec in (
        (codecs.BOM_UTF32_LE, "utf-32"),
        (codecs.BOM_UTF32_BE, "utf-32"),
        (codecs.BOM_UTF8, "utf-8-sig"),
        (codecs.BOM_UTF16_LE, "utf-16"),
        (codecs.BOM_UTF16_BE, "utf-16"),
    ):
        if data.startswith(bom):
            try:
                return data.decode(codec)
            except UnicodeDecodeError as exc:
                raise BVHError(f"invalid {codec.upper()} text: {exc.reason}", name, 1) from None
    nul = data.find(b"\0")
    if nul >= 0:
        hint = " (UTF-16 without a byte-order mark is not supported)" if nul <= 1 else ""
        raise BVHError(f"NUL byte in a text file{hint}", name, *_location(data[:nul]))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        byte = data[exc.start : exc.start + 1].hex()
        raise BVHError(
            f"byte 0x{byte} is not valid UTF-8 ({exc.reason})", name, *_location(data[: exc.start])
        ) from None


# ---------------------------------------------------------------------------- lines


@dataclass
class _Line:
    """One non-blank line of the header: its 1-based number, text and tokens."""

    number: int
    text: str
    tokens: list[str]

    @property
    def keyword(self) -> str:
        return self.tokens[0].lower()

    def rest(self) -> str:
        """The text after the first token, stripped (a joint's name)."""
        return self.text.strip()[len(self.tokens[0]) :].strip()

    def column(self, index: int) -> int:
        """1-based column of token ``index``, or of the line's end past the last token."""
        # Columns are only needed for an error, so they are not computed for every line.
        for k, match in enumerate(_TOKEN.finditer(self.text)):
            if k == index:
                return match.start() + 1
        return len(self.text.rstrip()) + 1


# Characters str.splitlines() breaks lines at besides CR and LF. Editors do not, so a file
# holding one is split on CR and LF only, to keep line numbers right.
_RARE_BREAKS = "\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"


def _split_lines(text: str) -> list[str]:
    """Lines of ``text`` split at CRLF, CR and LF, mixed in any way."""
    if any(c in text for c in _RARE_BREAKS):
        return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    return text.splitlines()


class _Reader:
    """Line cursor over the text; makes errors that name the file and line."""

    def __init__(self, text: str, name: str) -> None:
        self.name = name
        self.lines = _split_lines(text)
        if "\0" in text:
            line = next(i for i, t in enumerate(self.lines) if "\0" in t)
            raise self.error("NUL byte in a text file", line + 1, self.lines[line].index("\0") + 1)
        self.next_index = 0

    def error(self, message: str, line: int | None = None, column: int | None = None) -> BVHError:
        if line is None:  # the end of the file
            line = max(len(self.lines), 1)
            column = len(self.lines[-1]) + 1 if self.lines else 1
        return BVHError(message, self.name, line, column)

    def next_line(self) -> _Line | None:
        """The next non-blank line, or None at the end of the file."""
        lines = self.lines
        while self.next_index < len(lines):
            i = self.next_index
            self.next_index += 1
            if len(lines[i]) > MAX_HEADER_LINE:
                raise self.error(
                    f"line of {len(lines[i]):,} characters; a header line may have at most "
                    f"{MAX_HEADER_LINE:,}",
                    i + 1,
                    1,
                )
            tokens = lines[i].split()
            if tokens:
                return _Line(i + 1, lines[i], tokens)
        return None

    def expect_line(self, what: str) -> _Line:
        line = self.next_line()
        if line is None:
            raise self.error(f"file ends where {what} was expected")
        return line


def _found(line: _Line, index: int = 0) -> str:
    """How an error quotes a token: ``'abc'``, or ``the end of the line``."""
    if index < len(line.tokens):
        return repr(_clip(line.tokens[index]))
    return "the end of the line"


def _clip(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


# Where a value sits: (line, column), or a function giving it, since columns are worked out
# only when there is an error to report.
_Where = tuple[int, int] | Callable[[], tuple[int, int]]


def _at(where: _Where) -> tuple[int, int]:
    return where() if callable(where) else where


def _number(rd: _Reader, token: str | None, where: _Where, what: str) -> float:
    """The finite number ``token`` (None: the line ended) found at ``where``."""
    if token is None or not _NUMBER.fullmatch(token):
        found = "the end of the line" if token is None else repr(_clip(token))
        raise rd.error(f"expected a number {what}, found {found}", *_at(where))
    value = float(token)
    if not math.isfinite(value):
        raise rd.error(f"number {_clip(token)!r} {what} is out of range", *_at(where))
    return value


def _whole_number(rd: _Reader, token: str | None, where: _Where, what: str) -> int:
    """The non-negative integer ``token`` (at most 18 digits)."""
    if token is None or not _WHOLE.fullmatch(token):
        found = "the end of the line" if token is None else repr(_clip(token))
        raise rd.error(f"expected a whole number {what}, found {found}", *_at(where))
    digits = token.lstrip("0") or "0"
    if len(digits) > _MAX_COUNT_DIGITS:
        raise rd.error(f"count {_clip(token)!r} {what} is absurdly large", *_at(where))
    return int(digits)


def _token(line: _Line, index: int) -> tuple[str | None, _Where]:
    """Token ``index`` of ``line`` (None past the end) and where it is."""
    tok = line.tokens[index] if index < len(line.tokens) else None
    return tok, lambda: (line.number, line.column(index))


# ---------------------------------------------------------------------------- hierarchy


@dataclass
class _Node:
    """An open ``{`` block: a joint (``end=False``) or an End Site."""

    name: str
    line: int
    parent: int
    end: bool
    offset: tuple[float, float, float] | None = None
    channels: tuple[str, ...] | None = None
    index: int = -1  # joint index, for joints


class _HierarchyParser:
    """Builds the skeleton from ``HIERARCHY`` to ``MOTION`` with an explicit stack."""

    def __init__(self, rd: _Reader) -> None:
        self.rd = rd
        self.stack: list[_Node] = []
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float]] = []
        self.channels: list[tuple[str, ...]] = []
        self.first_line: dict[str, int] = {}
        self.end_parents: list[int] = []
        self.end_offsets: list[tuple[float, float, float]] = []
        self.handlers = {
            "root": self._root,
            "joint": self._joint,
            "end": self._end_site,
            "offset": self._offset,
            "channels": self._channels,
            "}": self._close,
        }

    def parse(self) -> Skeleton:
        line = self.rd.next_line()
        if line is None:
            raise self.rd.error("empty file: expected HIERARCHY", 1, 1)
        if line.keyword != "hierarchy" or len(line.tokens) > 1:
            raise self.rd.error(f"expected HIERARCHY, found {_clip(line.text.strip())!r}", line.number, 1)
        while True:
            line = self.rd.next_line()
            if line is None:
                raise self._eof_error()
            if line.keyword == "motion" and not self.stack:
                return self._finish(line)
            self._dispatch(line)

    def _eof_error(self) -> BVHError:
        if self.stack:
            node = self.stack[-1]
            kind = "End Site" if node.end else f"joint {node.name!r}"
            return self.rd.error(f"file ends inside {kind} opened at line {node.line}")
        return self.rd.error("file ends before MOTION")

    def _dispatch(self, line: _Line) -> None:
        if line.keyword == "motion":
            raise self.rd.error(
                f"MOTION before {self._where()} (line {self.stack[-1].line}) is closed: missing '}}'",
                line.number,
                line.column(0),
            )
        handler = self.handlers.get(line.keyword)
        if handler is None:
            raise self.rd.error(
                f"expected {self._expected()}, found {_found(line)}", line.number, line.column(0)
            )
        handler(line)

    def _expected(self) -> str:
        if not self.stack:
            return "ROOT or MOTION" if self.names else "ROOT"
        if self.stack[-1].end:
            return "OFFSET or '}'"
        return "OFFSET, CHANNELS, JOINT, End Site or '}'"

    # -- blocks
    def _open(self, node: _Node) -> None:
        brace = self.rd.expect_line(f"'{{' after line {node.line}")
        if brace.tokens != ["{"]:
            raise self.rd.error(f"expected '{{', found {_found(brace)}", brace.number, brace.column(0))
        self.stack.append(node)

    def _name(self, line: _Line) -> str:
        name = line.rest()
        if not name:
            raise self.rd.error(f"{line.tokens[0]} needs a name", line.number, line.column(1))
        if name in self.first_line:
            raise self.rd.error(
                f"duplicate joint name {name!r} (first at line {self.first_line[name]})",
                line.number,
                line.column(1),
            )
        return name

    def _add_joint(self, line: _Line, parent: int) -> None:
        name = self._name(line)
        node = _Node(name, line.number, parent, end=False, index=len(self.names))
        self.first_line[name] = line.number
        self.names.append(name)
        self.parents.append(parent)
        self.offsets.append((0.0, 0.0, 0.0))
        self.channels.append(())
        self._open(node)

    def _root(self, line: _Line) -> None:
        if self.stack:
            raise self.rd.error(
                f"ROOT inside {self._where()}; expected {self._expected()}", line.number, line.column(0)
            )
        self._add_joint(line, -1)

    def _joint(self, line: _Line) -> None:
        parent = self._parent_for(line, "JOINT")
        self._add_joint(line, parent.index)

    def _end_site(self, line: _Line) -> None:
        if len(line.tokens) < 2 or line.tokens[1].lower() != "site":
            raise self.rd.error(
                f"expected 'End Site', found {_clip(line.text.strip())!r}", line.number, line.column(0)
            )
        parent = self._parent_for(line, "End Site")
        self._open(_Node("End Site", line.number, parent.index, end=True))

    def _parent_for(self, line: _Line, what: str) -> _Node:
        """The open joint a new JOINT or End Site hangs from, complete so far."""
        if not self.stack:
            raise self.rd.error(f"{what} outside any ROOT", line.number, line.column(0))
        parent = self.stack[-1]
        if parent.end:
            raise self.rd.error(
                f"{what} inside an End Site (opened at line {parent.line})", line.number, line.column(0)
            )
        self._require_complete(parent, line, f"before {what}")
        return parent

    def _require_complete(self, node: _Node, line: _Line, when: str) -> None:
        missing = "OFFSET" if node.offset is None else None
        if missing is None and not node.end and node.channels is None:
            missing = "CHANNELS"
        if missing:
            owner = "End Site" if node.end else f"joint {node.name!r}"
            raise self.rd.error(
                f"expected {missing} for {owner} (line {node.line}) {when}", line.number, line.column(0)
            )

    def _where(self) -> str:
        node = self.stack[-1]
        return "an End Site" if node.end else f"joint {node.name!r}"

    def _close(self, line: _Line) -> None:
        if len(line.tokens) > 1:
            raise self.rd.error(
                f"expected a line break after '}}', found {_found(line, 1)}", line.number, line.column(1)
            )
        if not self.stack:
            raise self.rd.error("unbalanced '}': no block is open", line.number, line.column(0))
        node = self.stack[-1]
        self._require_complete(node, line, "before '}'")
        self.stack.pop()
        assert node.offset is not None  # _require_complete saw to it
        if node.end:
            self.end_parents.append(node.parent)
            self.end_offsets.append(node.offset)
        else:
            assert node.channels is not None  # _require_complete saw to it
            self.offsets[node.index] = node.offset
            self.channels[node.index] = node.channels

    # -- properties of the open block
    def _current(self, line: _Line, what: str) -> _Node:
        if not self.stack:
            raise self.rd.error(f"{what} outside any joint", line.number, line.column(0))
        return self.stack[-1]

    def _offset(self, line: _Line) -> None:
        node = self._current(line, "OFFSET")
        if node.offset is not None:
            raise self.rd.error(f"second OFFSET in {self._where()}", line.number, line.column(0))
        if len(line.tokens) > 4:
            raise self.rd.error(
                f"expected 3 numbers after OFFSET, found {len(line.tokens) - 1}", line.number, line.column(4)
            )
        x, y, z = (_number(self.rd, *_token(line, k), "in OFFSET") for k in (1, 2, 3))
        node.offset = (x, y, z)

    def _channels(self, line: _Line) -> None:
        node = self._current(line, "CHANNELS")
        if node.end:
            raise self.rd.error("CHANNELS inside an End Site", line.number, line.column(0))
        if node.channels is not None:
            raise self.rd.error(f"second CHANNELS in {self._where()}", line.number, line.column(0))
        count = _whole_number(self.rd, *_token(line, 1), "after CHANNELS")
        names = line.tokens[2:]
        if count != len(names):
            raise self.rd.error(
                f"CHANNELS {line.tokens[1]} but {len(names)} channel names follow",
                line.number,
                line.column(1),
            )
        channels = tuple(_CHANNEL_NAMES.get(tok.lower()) for tok in names)
        if None in channels or len(set(channels)) != len(channels):
            self._channel_error(line, channels)
        node.channels = cast("tuple[str, ...]", channels)  # _channel_error raised on a None

    def _channel_error(self, line: _Line, channels: tuple[str | None, ...]) -> None:
        """Raise for the first unknown or repeated channel name of a CHANNELS line."""
        for k, name in enumerate(channels):
            token, column = line.tokens[k + 2], line.column(k + 2)
            if name is None:
                raise self.rd.error(
                    f"unknown channel {_clip(token)!r}: expected one of " + ", ".join(ALL_CHANNELS),
                    line.number,
                    column,
                )
            if name in channels[:k]:
                raise self.rd.error(f"duplicate channel {token!r}", line.number, column)

    def _finish(self, line: _Line) -> Skeleton:
        if not self.names:
            raise self.rd.error("expected ROOT before MOTION", line.number, 1)
        if len(line.tokens) > 1:
            raise self.rd.error(
                f"expected a line break after MOTION, found {_found(line, 1)}", line.number, line.column(1)
            )
        # End Sites in order of their joint (stable), which is the order the writer emits
        # them in, so that reading what was written gives the same skeleton.
        order = np.argsort(np.asarray(self.end_parents, dtype=np.intp), kind="stable")
        return Skeleton(
            self.names,
            np.asarray(self.parents, dtype=np.intp),
            np.asarray(self.offsets, dtype=np.float64).reshape(-1, 3),
            self.channels,
            np.asarray(self.end_parents, dtype=np.intp)[order],
            np.asarray(self.end_offsets, dtype=np.float64).reshape(-1, 3)[order],
        )


# ---------------------------------------------------------------------------- MOTION


def _header_value(rd: _Reader, pattern: re.Pattern, label: str) -> tuple[str | None, tuple[int, int]]:
    """The value after ``label`` (e.g. ``Frames:``) on the next line, and its position."""
    line = rd.expect_line(f"'{label}'")
    indent = len(line.text) - len(line.text.lstrip())
    match = pattern.match(line.text, indent)
    if match is None:
        raise rd.error(f"expected '{label}', found {_clip(line.text.strip())!r}", line.number, indent + 1)
    values = [(m.start() + 1, m.group()) for m in _TOKEN.finditer(line.text, match.end())]
    if len(values) > 1:
        raise rd.error(
            f"expected one value after '{label}', found {values[1][1]!r} too", line.number, values[1][0]
        )
    if not values:
        return None, (line.number, len(line.text.rstrip()) + 1)
    return values[0][1], (line.number, values[0][0])


def _parse_motion_header(rd: _Reader) -> tuple[int, float]:
    """``Frames: n`` and ``Frame Time: t`` after MOTION (blank lines allowed between)."""
    frames = _whole_number(rd, *_header_value(rd, _FRAMES, "Frames:"), "after 'Frames:'")
    token, where = _header_value(rd, _FRAME_TIME, "Frame Time:")
    frame_time = _number(rd, token, where, "after 'Frame Time:'")
    if frame_time <= 0:
        raise rd.error(f"frame time must be positive, found {token!r}", *where)
    return frames, frame_time


def _rows_fast(lines: list[str], num_channels: int) -> np.ndarray | None:
    """The data block parsed in C (``np.loadtxt``), or None if anything is unusual.

    Only blocks of ASCII digits, signs, points, ``e``/``E`` and spaces, tabs and newlines get
    here; within that alphabet numpy's float parser accepts exactly the tokens ``_NUMBER``
    accepts (``tests/io/test_bvh_properties.py`` checks this), so the fast path can never
    accept what the slow path would reject.
    """
    block = "\n".join(lines)
    if not block.isascii():
        return None
    raw = block.encode("ascii")
    if raw.translate(None, _DATA_BYTES):
        return None
    if not raw.strip():
        return np.zeros((0, num_channels))
    try:
        # Not empty (checked above), so loadtxt has no "input contained no data" warning to
        # give; catch_warnings() is avoided because it is not thread-safe.
        values = np.loadtxt(lines, dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        return None
    if values.shape[1] != num_channels or not np.isfinite(values).all():
        return None
    return values


def _rows_slow(rd: _Reader, lines: range, num_channels: int, frame: int) -> np.ndarray:
    """Rows of ``lines`` token by token: the reference behaviour, with exact error positions.

    ``frame`` is the number of frames before the first of these lines (for messages).
    """
    rows: list[list[float]] = []
    for i in lines:
        text = rd.lines[i]
        tokens = list(_TOKEN.finditer(text))
        if not tokens:
            continue
        # Tokens first: a bad token (glued numbers, a keyword) explains a wrong count.
        row = [_data_value(rd, m, i + 1) for m in tokens]
        if len(row) != num_channels:
            col = tokens[num_channels].start() + 1 if len(row) > num_channels else len(text) + 1
            raise rd.error(
                f"expected {num_channels} values on frame {frame + len(rows) + 1}, found {len(row)}",
                i + 1,
                col,
            )
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(-1, num_channels)


# Lines per chunk when the one-shot parse failed: chunks parse in C until the one holding the
# problem, which alone is scanned token by token, so a bad value near the end of a 40 MB
# file is reported in about the time a good file takes to read.
_CHUNK_LINES = 256


def _rows_chunked(rd: _Reader, start: int, num_channels: int) -> np.ndarray:
    parts: list[np.ndarray] = []
    frame = 0
    for first in range(start, len(rd.lines), _CHUNK_LINES):
        last = min(first + _CHUNK_LINES, len(rd.lines))
        part = _rows_fast(rd.lines[first:last], num_channels)
        if part is None:
            part = _rows_slow(rd, range(first, last), num_channels, frame)
        parts.append(part)
        frame += len(part)
    return np.concatenate(parts) if parts else np.zeros((0, num_channels))


def _data_value(rd: _Reader, match: re.Match, line: int) -> float:
    token = match.group()
    if not _NUMBER.fullmatch(token):
        hint = " (two numbers without a space between them?)" if _GLUED.fullmatch(token) else ""
        raise rd.error(f"expected a number, found {_clip(token)!r}{hint}", line, match.start() + 1)
    value = float(token)
    if not math.isfinite(value):
        raise rd.error(f"number {_clip(token)!r} is out of range", line, match.start() + 1)
    return value


def _check_frame_count(rd: _Reader, start: int, declared: int, found: int) -> None:
    if found == declared:
        return
    if found < declared:
        raise rd.error(f"'Frames: {declared}' but only {found} rows of values found (truncated file?)")
    rows = [i for i in range(start, len(rd.lines)) if rd.lines[i].strip()]
    raise rd.error(
        f"'Frames: {declared}' but {found} rows of values found; row {declared + 1} starts here",
        rows[declared] + 1,
        1,
    )


def _check_row_lengths(rd: _Reader, start: int, num_channels: int) -> None:
    """Refuse a row far longer than its values can be, before anything splits it: one 50 MB
    row would otherwise become millions of tokens (a minute and gigabytes) only to be told
    it has the wrong count."""
    limit = num_channels * MAX_ROW_CHARS_PER_VALUE + MAX_ROW_EXTRA_CHARS
    lines = rd.lines
    if len(lines) <= start or max(map(len, lines[start:])) <= limit:
        return
    i = next(k for k in range(start, len(lines)) if len(lines[k]) > limit)
    frame = sum(1 for k in range(start, i) if lines[k].strip()) + 1
    raise rd.error(
        f"frame {frame} is {len(lines[i]):,} characters long; a row of {num_channels} values "
        f"may have at most {limit:,}",
        i + 1,
        1,
    )


def _parse_frames(rd: _Reader, declared: int, num_channels: int) -> np.ndarray:
    start = rd.next_index
    if num_channels == 0:
        if any(rd.lines[i].strip() for i in range(start, len(rd.lines))) or declared:
            raise rd.error("the hierarchy declares no channels, so no frame can be read", start, 1)
        return np.zeros((0, 0))
    _check_row_lengths(rd, start, num_channels)
    values = _rows_fast(rd.lines[start:], num_channels)
    if values is None:
        values = _rows_chunked(rd, start, num_channels)
    _check_frame_count(rd, start, declared, len(values))
    return values


# ---------------------------------------------------------------------------- reading


def parse_bvh(text: str | bytes, name: str = "<string>", *, keep_rows: bool = False) -> BVHFile:
    """Parse BVH text.

    Parameters
    ----------
    text : str or bytes
        The whole file. Bytes are decoded as UTF-8 (or by their byte-order mark).
    name : str
        How errors name the source, usually the path.

    Returns
    -------
    BVHFile

    Raises
    ------
    BVHError
        For anything malformed, naming ``name``, the line and usually the column.
    """
    rd = _Reader(_decode(text, name), name)
    skeleton = _HierarchyParser(rd).parse()
    frames, frame_time = _parse_motion_header(rd)
    start = rd.next_index
    values = _parse_frames(rd, frames, skeleton.num_channels)
    rows = None
    if keep_rows:
        rows = [" ".join(tokens) for tokens in map(str.split, rd.lines[start:]) if tokens]
    return BVHFile(skeleton, frame_time, values, rows)


def read_bvh(path: str | os.PathLike, *, keep_rows: bool = False) -> BVHFile:
    """Read a BVH file (see :func:`parse_bvh`); ``OSError`` if it cannot be opened.

    Only regular files of at most :data:`MAX_FILE_BYTES` are read: a FIFO, a device such
    as ``/dev/zero`` or a larger file is refused at once, naming what it is.
    """
    return parse_bvh(read_input(path, MAX_FILE_BYTES, "BVH file"), os.fspath(path), keep_rows=keep_rows)


def load_motion(path: str | os.PathLike) -> Motion:
    """Read a BVH file straight into a :class:`Motion`."""
    return read_bvh(path).to_motion()


# ---------------------------------------------------------------------------- writing


def _fixed(value: float) -> str:
    """Shortest fixed-point text that reads back as ``value`` exactly (no exponent)."""
    text = repr(float(value))
    if "e" in text:
        text = np.format_float_positional(value, unique=True, trim="0")
    return text


def _format_row(row: list[float]) -> str:
    line = " ".join(map(repr, row))
    if "e" in line:  # |v| < 1e-4 or >= 1e16: only those tokens need the slower formatter
        line = " ".join(_fixed(v) if "e" in t else t for v, t in zip(row, line.split(" ")))
    return line


def _round(values: np.ndarray, decimals: int | None) -> np.ndarray:
    """Values rounded to ``decimals`` places where rounding is exact enough to be safe."""
    if decimals is None:
        return values
    # Scaling by 10**decimals beyond 2**52 would lose bits or overflow; such values keep theirs.
    safe = np.abs(values) < 2.0**52 / 10.0**decimals
    return np.where(safe, np.round(np.where(safe, values, 0.0), decimals), values)


def _check_name(name: str) -> None:
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise BVHError(f"joint name {name!r} cannot be written as UTF-8") from None
    if not name or name != name.strip() or any(c in name for c in "\r\n\0"):
        raise BVHError(
            f"joint name {name!r} cannot be written to BVH (empty, surrounding "
            "whitespace, a line break or a NUL)"
        )


def _preorder(skeleton: Skeleton) -> list[int]:
    """Joint indices in hierarchy (depth-first) order, the order BVH columns follow."""
    children: list[list[int]] = [[] for _ in range(skeleton.num_joints)]
    roots: list[int] = []
    for j, p in enumerate(skeleton.parents):
        (roots if p < 0 else children[p]).append(j)
    order, stack = [], roots[::-1]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(children[j][::-1])
    return order


# Indentation stops growing here: it is cosmetic, and a tab per level would make a
# 5,000-deep chain a 60 MB file.
_MAX_INDENT = 32


def _hierarchy_lines(skeleton: Skeleton) -> list[str]:
    """``HIERARCHY`` ... closing brace, iteratively (no recursion limit on depth)."""
    ends: list[list[int]] = [[] for _ in range(skeleton.num_joints)]
    for e, p in enumerate(skeleton.end_parents):
        ends[p].append(e)
    out = ["HIERARCHY"]
    open_depths: list[int] = []  # depth of each open joint block
    depth = skeleton.depth()
    indent = np.minimum(depth, _MAX_INDENT)
    for j in _preorder(skeleton):
        while open_depths and open_depths[-1] >= depth[j]:
            out.append("\t" * min(open_depths.pop(), _MAX_INDENT) + "}")
        tab = "\t" * indent[j]
        name = skeleton.names[j]
        _check_name(name)
        out.append(f"{tab}{'ROOT' if skeleton.parents[j] < 0 else 'JOINT'} {name}")
        out.append(tab + "{")
        out.append(f"{tab}\tOFFSET {' '.join(_fixed(v) for v in skeleton.offsets[j])}")
        chans = skeleton.channels[j]
        out.append(f"{tab}\tCHANNELS {len(chans)}" + "".join(" " + c for c in chans))
        for e in ends[j]:
            offset = " ".join(_fixed(v) for v in skeleton.end_offsets[e])
            out += [f"{tab}\tEnd Site", f"{tab}\t{{", f"{tab}\t\tOFFSET {offset}", f"{tab}\t}}"]
        open_depths.append(depth[j])
    while open_depths:
        out.append("\t" * min(open_depths.pop(), _MAX_INDENT) + "}")
    return out


def format_bvh(clip: BVHFile | Motion, decimals: int | None = None) -> str:
    """The BVH text of a clip (what :func:`write_bvh` writes).

    Parameters
    ----------
    clip : BVHFile or Motion
        A Motion is converted with ``motion.to_channels()``.
    decimals : int, optional
        Round channel values to this many decimal places (for compact files from computed
        motions). By default every value is written exactly.
    """
    if isinstance(clip, Motion):
        clip = BVHFile(clip.skeleton, clip.frame_time, clip.to_channels())
    sk = clip.skeleton
    if not (np.isfinite(sk.offsets).all() and np.isfinite(sk.end_offsets).all()):
        raise BVHError("cannot write a skeleton with non-finite offsets")
    if sk.num_channels == 0 and clip.num_frames:
        raise BVHError(
            "cannot write frames for a skeleton without channels: BVH rows would "
            "be empty lines, which no reader counts"
        )
    bad = np.argwhere(~np.isfinite(clip.values))
    if len(bad):
        f, c = bad[0]
        raise BVHError(
            f"cannot write frame {f}, channel {sk.channel_names()[c]}: value is {clip.values[f, c]}"
        )
    order = _preorder(sk)
    columns = np.concatenate(
        [np.arange(sk.num_channels)[sk.channel_slice(j)] for j in order] + [np.zeros(0, dtype=np.intp)]
    )
    values = _round(clip.values[:, columns], decimals)
    lines = _hierarchy_lines(sk)
    lines += ["MOTION", f"Frames: {len(values)}", f"Frame Time: {_fixed(clip.frame_time)}"]
    in_order = np.array_equal(columns, np.arange(sk.num_channels))
    if clip.rows is not None and decimals is None and in_order and len(clip.rows) == len(values):
        lines += clip.rows
    else:
        lines += [_format_row(row) for row in values.tolist()]
    return "\n".join(lines) + "\n"


def write_bvh(path: str | os.PathLike, clip: BVHFile | Motion, *, decimals: int | None = None) -> None:
    """Write a clip as BVH, atomically (see :func:`format_bvh` for the layout).

    Raises
    ------
    BVHError
        If the clip holds a non-finite value or a name BVH cannot hold; nothing is written.
    OSError
        If the folder cannot be written; an existing file is left intact.
    """
    try:
        text = format_bvh(clip, decimals)
    except BVHError as exc:
        raise BVHError(exc.message, os.fspath(path)) from None
    _write_atomic(path, text)


def format_motion(
    motion: Motion,
    reference: np.ndarray | None = None,
    *,
    decimals: int | None = None,
    name: str | os.PathLike | None = None,
) -> str:
    """The BVH text :func:`save_motion` writes (errors name ``name`` when given)."""
    clip = BVHFile(motion.skeleton, motion.frame_time, motion.to_channels(reference))
    try:
        return format_bvh(clip, decimals)
    except BVHError as exc:
        raise BVHError(exc.message, None if name is None else os.fspath(name)) from None


def save_motion(
    path: str | os.PathLike,
    motion: Motion,
    reference: np.ndarray | None = None,
    *,
    decimals: int | None = None,
) -> None:
    """Write a :class:`Motion` as BVH in its skeleton's layout.

    Parameters
    ----------
    reference : ndarray of shape (F, C), optional
        Channel values the Euler angles should stay near (typically the values the motion
        was read from), so an unedited motion writes back its own angles.
    """
    _write_atomic(path, format_motion(motion, reference, decimals=decimals, name=path))
