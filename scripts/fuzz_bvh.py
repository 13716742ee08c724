#!/usr/bin/env python3
"""Fuzz the BVH reader with random damage to the shared clips, for as long as asked.

Run from the project root::

    python scripts/fuzz_bvh.py --seconds 60
    python scripts/fuzz_bvh.py --seconds 600 --seed 7 --save-dir /tmp/bvh-fuzz

Each case stacks one to four random mutations (truncation, flipped or inserted bytes,
dropped, duplicated or swapped lines and tokens, nan/inf/1e999 and other bad numbers, wrong
``Frames:``/``CHANNELS`` counts, UTF-16 re-encoding, line-end and case changes, splices of
two clips) onto one of the real clips in ``../shared/mocap`` (or ``--clips DIR``).

The reader may accept a case or raise :class:`BVHError` with a line number; anything else
is a finding: another exception, a BVHError without a line, a case slower than
``--max-seconds``, or an accepted case that does not survive writing and reading back
exactly. Findings are printed (and saved with ``--save-dir``); the exit status is 1 when
there was any.
"""

from __future__ import annotations

import argparse
import random
import re
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from stylecomp.io.bvh import BVHError, format_bvh, parse_bvh  # noqa: E402

NASTY = [
    b"nan",
    b"-nan",
    b"inf",
    b"Infinity",
    b"1e999",
    b"-1e400",
    b"1_000",
    "١٢".encode(),
    b"1,5",
    b"0x1F",
    b"--1",
    b"1e",
    b".",
    b"e7",
    b"0.0-7.5",
    b"1.2.3",
    b"\xff",
    b"\0",
    b"{",
    b"}",
    b"JOINT x",
    b"End Site",
    b"MOTION",
    b"Frames: 9",
    b"CHANNELS 3",
    b"99999999999999999999999",
    b"-0",
    b"+.5",
    b"1E+308",
    b"4.9e-324",
]

Mutation = Callable[[bytes, random.Random, list[bytes]], bytes]


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _tokens(data: bytes) -> list[tuple[int, int]]:
    return [m.span() for m in re.finditer(rb"\S+", data)] or [(0, 0)]


def truncate(d: bytes, r: random.Random, _) -> bytes:
    return d[: r.randrange(len(d) + 1)]


def flip(d: bytes, r: random.Random, _) -> bytes:
    if not d:
        return d
    b = bytearray(d)
    b[r.randrange(len(b))] ^= r.randrange(1, 256)
    return bytes(b)


def insert_noise(d: bytes, r: random.Random, _) -> bytes:
    i = r.randrange(len(d) + 1)
    return d[:i] + r.randbytes(r.randrange(1, 32)) + d[i:]


def delete_range(d: bytes, r: random.Random, _) -> bytes:
    i = r.randrange(len(d) + 1)
    return d[:i] + d[i + r.randrange(1, 200) :]


def duplicate_range(d: bytes, r: random.Random, _) -> bytes:
    i = r.randrange(len(d) + 1)
    j = min(len(d), i + r.randrange(1, 200))
    return d[:j] + d[i:j] + d[j:]


def nasty_token(d: bytes, r: random.Random, _) -> bytes:
    a, b = r.choice(_tokens(d))
    return d[:a] + r.choice(NASTY) + d[b:]


def drop_token(d: bytes, r: random.Random, _) -> bytes:
    a, b = r.choice(_tokens(d))
    return d[:a] + d[b:]


def duplicate_token(d: bytes, r: random.Random, _) -> bytes:
    a, b = r.choice(_tokens(d))
    return d[:b] + b" " + d[a:b] + d[b:]


def drop_line(d: bytes, r: random.Random, _) -> bytes:
    lines = _lines(d)
    del lines[r.randrange(len(lines))]
    return b"\n".join(lines)


def duplicate_line(d: bytes, r: random.Random, _) -> bytes:
    lines = _lines(d)
    i = r.randrange(len(lines))
    return b"\n".join(lines[: i + 1] + lines[i:])


def swap_lines(d: bytes, r: random.Random, _) -> bytes:
    lines = _lines(d)
    i, j = r.randrange(len(lines)), r.randrange(len(lines))
    lines[i], lines[j] = lines[j], lines[i]
    return b"\n".join(lines)


def change_count(d: bytes, r: random.Random, _) -> bytes:
    counts = list(re.finditer(rb"(?:Frames:|CHANNELS)\s*(\d+)", d))
    if not counts:
        return d
    m = r.choice(counts)
    n = r.choice([0, 1, int(m.group(1)) - 1, int(m.group(1)) + 1, 10**10, 10**40])
    return d[: m.start(1)] + str(n).encode() + d[m.end(1) :]


def reencode(d: bytes, r: random.Random, _) -> bytes:
    text = d.decode("utf-8", "replace")
    return text.encode(r.choice(["utf-16", "utf-16-le", "utf-16-be", "utf-32"]))


def respell(d: bytes, r: random.Random, _) -> bytes:
    choice = r.randrange(4)
    if choice == 0:
        return d.replace(b"\r\n", b"\n").replace(b"\n", r.choice([b"\r\n", b"\r", b"\n\n"]))
    if choice == 1:
        return d.lower()
    if choice == 2:
        return d.upper()
    return b"\xef\xbb\xbf" + d


def splice(d: bytes, r: random.Random, others: list[bytes]) -> bytes:
    other = r.choice(others)
    return d[: r.randrange(len(d) + 1)] + other[r.randrange(len(other) + 1) :]


MUTATIONS: list[Mutation] = [
    truncate,
    flip,
    insert_noise,
    delete_range,
    duplicate_range,
    nasty_token,
    drop_token,
    duplicate_token,
    drop_line,
    duplicate_line,
    swap_lines,
    change_count,
    reencode,
    respell,
    splice,
]


def mutate(data: bytes, rng: random.Random, clips: list[bytes]) -> tuple[bytes, list[str]]:
    names = []
    for _ in range(rng.randint(1, 4)):
        op = rng.choice(MUTATIONS)
        data = op(data, rng, clips)
        names.append(op.__name__)
    return data, names


def check(data: bytes, max_seconds: float) -> tuple[str | None, bool]:
    """What went wrong (None when the reader behaved), and whether the case was accepted."""
    start = time.perf_counter()
    try:
        clip = parse_bvh(data, "fuzz.bvh")
    except BVHError as exc:
        if not (isinstance(exc.line, int) and exc.line >= 1):
            return f"BVHError without a line: {exc}", False
        clip = None
    except Exception:  # noqa: BLE001 - the fuzzer reports what escaped
        return "unexpected exception:\n" + traceback.format_exc(limit=6), False
    elapsed = time.perf_counter() - start
    if elapsed > max_seconds:
        return f"took {elapsed:.2f} s", clip is not None
    if clip is not None:
        return _round_trip(clip), True
    return None, False


def _round_trip(clip) -> str | None:
    try:
        again = parse_bvh(format_bvh(clip))
    except Exception:  # noqa: BLE001 - the fuzzer reports what escaped
        return "accepted, but writing and reading back failed:\n" + traceback.format_exc(limit=6)
    same = (
        again.skeleton.names == clip.skeleton.names
        and again.skeleton.channels == clip.skeleton.channels
        and again.frame_time == clip.frame_time
        and np.array_equal(again.values, clip.values)
        and np.array_equal(again.skeleton.offsets, clip.skeleton.offsets)
    )
    return None if same else "accepted, but writing and reading back changed the clip"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="how long to run")
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: time)")
    parser.add_argument("--clips", type=Path, default=ROOT.parent / "shared" / "mocap")
    parser.add_argument("--max-seconds", type=float, default=2.0, help="a case slower than this is a finding")
    parser.add_argument("--save-dir", type=Path, default=None, help="save findings here")
    args = parser.parse_args(argv)
    paths = sorted(args.clips.glob("*.bvh"))
    if not paths:
        print(f"no clips in {args.clips}", file=sys.stderr)
        return 2
    clips = [p.read_bytes() for p in paths]
    seed = args.seed if args.seed is not None else time.time_ns() % 2**32
    rng = random.Random(seed)
    cases = accepted = rejected = findings = 0
    deadline = time.monotonic() + args.seconds
    while time.monotonic() < deadline:
        k = rng.randrange(len(clips))
        data, ops = mutate(clips[k], rng, clips)
        problem, ok = check(data, args.max_seconds)
        cases += 1
        if problem is None:
            accepted += ok
            rejected += not ok
            continue
        findings += 1
        print(f"finding {findings}: {paths[k].name} + {' + '.join(ops)}: {problem}", flush=True)
        if args.save_dir:
            args.save_dir.mkdir(parents=True, exist_ok=True)
            (args.save_dir / f"finding_{seed}_{cases}.bvh").write_bytes(data)
    print(
        f"seed {seed}: {cases} cases in {args.seconds:g} s, {accepted} accepted, "
        f"{rejected} rejected with a located BVHError, {findings} findings"
    )
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
