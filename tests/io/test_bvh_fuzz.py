"""A generated corpus of damaged real files: only ever a located BVHError, fast, small.

For each base clip (the tiny hand-made one, a Bandai-Namco clip and, with fewer variants, a
CMU clip) a seeded generator makes damaged variants: truncations at many points, wrong
counts, bad numbers, absurd ``Frames:``, deep nesting, binary noise, flipped bytes, dropped
and duplicated tokens and lines, injected nan/inf/1e999, UTF-16 without a byte-order mark.
Every variant must either read or raise :class:`BVHError` with a line number, never another
exception, within a time bound and without allocating more than 50 times the file's size
(plus a constant). Variants that are certainly broken must raise; variants that only change
spelling (line ends, tabs, BOM, blank lines, case) must read equal to the original.
"""

from __future__ import annotations

import random
import re
import time
import tracemalloc
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from bvh_fixtures import SMALL, deep_chain
from paths import MOCAP_DIR

from stylecomp.io.bvh import BVHError, BVHFile, parse_bvh

SECONDS_PER_FILE = 2.0  # generous for a loaded CI machine; a real parse takes milliseconds
MEMORY_FACTOR = 50
MEMORY_CONSTANT = 2_000_000

BAD_NUMBERS = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "Infinity",
    "1e999",
    "-1e400",
    "1_000",
    "١٢.٣",
    "1,5",
    "0x1A",
    "--1",
    "1e",
    ".",
    "e5",
    "0.0-7.5",
    "1.2.3",
    "+",
    "abc",
]


# ------------------------------------------------------------------ the generator

Variant = tuple[str, bytes]


def _token_spans(data: bytes) -> list[tuple[int, int]]:
    return [m.span() for m in re.finditer(rb"\S+", data)]


def _data_start(data: bytes) -> int:
    match = re.search(rb"Frame Time:[^\n]*\n", data, re.I)
    return match.end()


def truncations(data: bytes, rng: random.Random, count: int) -> Iterator[Variant]:
    # Cutting inside the very last number leaves a valid, shorter number: undetectable, so
    # cuts stop at the start of the last token.
    last = _token_spans(data)[-1][0]
    points = sorted({0, 1, last - 1, last, *(rng.randrange(last) for _ in range(count))})
    points += [data.index(b"MOTION"), _data_start(data), _data_start(data) - 2]
    for cut in sorted(set(points)):
        yield f"truncated at byte {cut}", data[:cut]


def wrong_counts(data: bytes, rng: random.Random) -> Iterator[Variant]:
    frames = int(re.search(rb"Frames:\s*(\d+)", data).group(1))
    for n in (frames - 1, frames + 1, frames + 100, 0, 10**10, 10**30, "1" * 5000):
        yield f"Frames: {str(n)[:12]}", re.sub(rb"Frames:\s*\d+", f"Frames: {n}".encode(), data, count=1)
    channels = [m for m in re.finditer(rb"CHANNELS\s+(\d+)", data)]
    for m in rng.sample(channels, min(3, len(channels))):
        n = int(m.group(1))
        for k in (n - 1, n + 1, 10**9):
            if k >= 0:
                yield (
                    f"CHANNELS {k} at byte {m.start()}",
                    data[: m.start(1)] + str(k).encode() + data[m.end(1) :],
                )
    # Absurd Frames over the first three rows only.
    rows = data[_data_start(data) :].split(b"\n")[:3]
    head = re.sub(rb"Frames:\s*\d+", b"Frames: 10000000000", data[: _data_start(data)], count=1)
    yield "Frames: 10000000000 over three rows", head + b"\n".join(rows) + b"\n"


def bad_numbers(data: bytes, rng: random.Random, count: int) -> Iterator[Variant]:
    spans = _token_spans(data)
    start = _data_start(data)
    data_tokens = [s for s in spans if s[0] >= start]
    offsets = [
        s
        for m in re.finditer(rb"OFFSET[^\n]*", data)
        for s in _token_spans(m.group())[1:2]
        for s in [(m.start() + s[0], m.start() + s[1])]
    ]
    for bad in BAD_NUMBERS:
        for a, b in rng.sample(data_tokens, min(count, len(data_tokens))) + offsets[:1]:
            yield f"{bad!r} at byte {a}", data[:a] + bad.encode() + data[b:]


def line_edits(data: bytes, rng: random.Random, count: int) -> Iterator[Variant]:
    lines = data.split(b"\n")
    content = [i for i, line in enumerate(lines) if line.strip()]
    for i in rng.sample(content, min(count, len(content))):
        yield f"line {i + 1} dropped", b"\n".join(lines[:i] + lines[i + 1 :])
        yield f"line {i + 1} duplicated", b"\n".join(lines[: i + 1] + lines[i:])


def token_edits(data: bytes, rng: random.Random, count: int) -> Iterator[Variant]:
    spans = _token_spans(data)
    for a, b in rng.sample(spans, min(count, len(spans))):
        yield f"token at byte {a} dropped", data[:a] + data[b:]
        yield f"token at byte {a} duplicated", data[:b] + b" " + data[a:b] + data[b:]


def byte_noise(data: bytes, rng: random.Random, count: int) -> Iterator[Variant]:
    for _ in range(count):
        pos = rng.randrange(len(data))
        flipped = bytearray(data)
        flipped[pos] ^= rng.randrange(1, 256)
        yield f"byte {pos} flipped", bytes(flipped)
        noise = rng.randbytes(rng.randrange(1, 64))
        yield f"noise inserted at byte {pos}", data[:pos] + noise + data[pos:]


def binary_files(rng: random.Random, count: int) -> Iterator[Variant]:
    for k in range(count):
        yield f"random bytes {k}", rng.randbytes(rng.randrange(1, 5000))
    yield "empty", b""
    yield "NUL bytes", b"\0" * 1000


def encodings(data: bytes) -> Iterator[Variant]:
    text = data.decode("utf-8")
    yield "UTF-16-LE without BOM", text.encode("utf-16-le")
    yield "UTF-16-BE without BOM", text.encode("utf-16-be")
    yield "latin-1 byte in a name", data.replace(b"\n", b"\xe9\n", 2)


def deep_nesting() -> Iterator[Variant]:
    chain = deep_chain(5000).encode()
    yield "5000-deep chain without its last brace", chain.replace(b"}\nMOTION", b"MOTION")
    yield "5000-deep chain with an extra brace", chain.replace(b"}\nMOTION", b"}\n}\nMOTION")
    yield (
        "20000 open braces",
        b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n"
        + (b"JOINT b\n{\nOFFSET 0 0 0\nCHANNELS 0\n" * 20000),
    )


# Edits that always break a valid file. Everything else may or may not.
CERTAIN = {
    "truncated",
    "Frames",
    "CHANNELS",
    "line",
    "'",
    "UTF-16",
    "latin-1",
    "random",
    "empty",
    "NUL",
    "5000",
    "20000",
}


def _certain(name: str) -> bool:
    return name.split(" ")[0] in CERTAIN or name.startswith(tuple(CERTAIN))


def corpus(data: bytes, seed: int, scale: int) -> Iterator[Variant]:
    """Damaged variants of ``data``; ``scale`` sets how many of each kind."""
    rng = random.Random(seed)
    yield from truncations(data, rng, 8 * scale)
    yield from wrong_counts(data, rng)
    yield from bad_numbers(data, rng, max(1, scale // 2))
    yield from line_edits(data, rng, 3 * scale)
    yield from token_edits(data, rng, 3 * scale)
    yield from byte_noise(data, rng, 3 * scale)
    yield from encodings(data)


# ------------------------------------------------------------------ the checks


def _outcome(data: bytes) -> tuple[BVHFile | BVHError, float, int]:
    tracemalloc.start()
    start = time.perf_counter()
    try:
        result = parse_bvh(data, "fuzz.bvh")
    except BVHError as exc:
        result = exc
    finally:
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return result, elapsed, peak


def _problems(variants: Iterator[Variant]) -> list[str]:
    problems = []
    for name, data in variants:
        try:
            result, elapsed, peak = _outcome(data)
        except Exception as exc:  # noqa: BLE001 - the point of the test: nothing but BVHError escapes
            problems.append(f"{name}: {type(exc).__name__}: {exc}")
            continue
        if isinstance(result, BVHError) and not (isinstance(result.line, int) and result.line >= 1):
            problems.append(f"{name}: error without a line: {result}")
        if _certain(name) and not isinstance(result, BVHError):
            problems.append(f"{name}: accepted a broken file")
        if elapsed > SECONDS_PER_FILE:
            problems.append(f"{name}: took {elapsed:.2f} s")
        if peak > MEMORY_FACTOR * len(data) + MEMORY_CONSTANT:
            problems.append(f"{name}: peak {peak} bytes for a {len(data)}-byte file")
    return problems


def _base(name: str) -> bytes:
    if name == "small":
        return SMALL.encode()
    path = MOCAP_DIR / name
    if not path.exists():
        pytest.skip(f"{name} not available")
    return path.read_bytes()


@pytest.mark.parametrize(
    "name,scale", [("small", 6), ("bandai1_dash_normal_001.bvh", 5), ("cmu_131_01.bvh", 1)]
)
def test_damaged_variants_only_raise_located_bvh_errors(name, scale):
    problems = _problems(corpus(_base(name), seed=1234, scale=scale))
    assert not problems, "\n".join(problems[:20])


def test_binary_noise_and_deep_nesting():
    problems = _problems(binary_files(random.Random(99), 20))
    problems += _problems(deep_nesting())
    assert not problems, "\n".join(problems)


def test_corpus_is_mostly_rejected():
    # The generator must make broken files, or the test above would prove nothing.
    rejected = total = 0
    for _, data in corpus(SMALL.encode(), seed=1234, scale=6):
        total += 1
        try:
            parse_bvh(data)
        except BVHError:
            rejected += 1
    assert total > 150 and rejected / total > 0.8


# ------------------------------------------------------------------ accepted spellings

ACCEPTED: dict[str, Callable[[bytes], bytes]] = {
    "CRLF": lambda d: d.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n"),
    "CR": lambda d: d.replace(b"\r\n", b"\n").replace(b"\n", b"\r"),
    "tabs": lambda d: re.sub(rb"(?<=\S) (?=\S)", b"\t", d),
    "BOM": lambda d: b"\xef\xbb\xbf" + d,
    "UTF-16 with BOM": lambda d: d.decode().encode("utf-16"),
    "blank lines": lambda d: d.replace(b"\n", b"\n  \n"),
    "lower case": lambda d: re.sub(
        rb"(?m)^(\s*)(HIERARCHY|ROOT|JOINT|OFFSET|CHANNELS|End Site|"
        rb"MOTION|Frames|Frame Time)",
        lambda m: m[1] + m[2].lower(),
        d,
    ).replace(b"rotation", b"ROTATION"),
    "trailing spaces": lambda d: d.replace(b"\n", b" \t \n"),
}


@pytest.mark.parametrize("name", ["small", "bandai1_dash_normal_001.bvh", "cmu_131_01.bvh"])
@pytest.mark.parametrize("spelling", ACCEPTED, ids=list(ACCEPTED))
def test_respelt_file_reads_equal(name, spelling):
    data = _base(name)
    a, b = parse_bvh(data), parse_bvh(ACCEPTED[spelling](data))
    assert a.skeleton.names == b.skeleton.names
    assert a.skeleton.channels == b.skeleton.channels
    np.testing.assert_array_equal(a.skeleton.offsets, b.skeleton.offsets)
    np.testing.assert_array_equal(a.skeleton.end_offsets, b.skeleton.end_offsets)
    assert a.frame_time == b.frame_time
    np.testing.assert_array_equal(a.values, b.values)


def test_large_valid_file_memory_is_proportional(tmp_path):
    # 100x the Bandai clip's frames: the parse's peak stays a small multiple of the text.
    data = _base("bandai1_dash_normal_001.bvh")
    head, rows = data[: _data_start(data)], data[_data_start(data) :]
    frames = len(rows.strip().split(b"\n"))
    big = re.sub(rb"Frames:\s*\d+", f"Frames: {frames * 100}".encode(), head, count=1) + rows * 100
    result, _, peak = _outcome(big)
    assert isinstance(result, BVHFile) and result.num_frames == frames * 100
    assert peak < 10 * len(big)


def test_mocap_dir_is_found_from_this_file():
    assert MOCAP_DIR == Path(__file__).resolve().parents[2].parent / "shared" / "mocap"
