"""Property tests: random skeletons, channel layouts, values and spellings round-trip exactly.

Hypothesis runs derandomised with a bounded number of examples, so CI stays fast and a
failure reproduces.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stylecomp.core.skeleton import ALL_CHANNELS, Skeleton
from stylecomp.io.bvh import (
    _NUMBER,
    BVHError,
    BVHFile,
    _fixed,
    _Reader,
    _rows_fast,
    _rows_slow,
    format_bvh,
    parse_bvh,
)

SETTINGS = settings(
    derandomize=True, max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)

finite = st.floats(allow_nan=False, allow_infinity=False)
names = (
    st.text(st.characters(blacklist_categories=("Cs", "Cc", "Zl", "Zp")), min_size=1, max_size=10)
    .map(str.strip)
    .filter(bool)
)


@st.composite
def skeletons(draw) -> Skeleton:
    """A skeleton in hierarchy (depth-first) order, as any BVH file lists its joints."""
    count = draw(st.integers(1, 7))
    parents, path = [-1], [0]  # path: the previous joint and its ancestors
    for j in range(1, count):
        # A new joint hangs from the previous joint or one of its ancestors, or starts a new root.
        choice = draw(st.integers(-1, len(path) - 1))
        parent = -1 if choice < 0 else path[choice]
        parents.append(parent)
        path = (path[: path.index(parent) + 1] if parent >= 0 else []) + [j]
    joint_names = draw(st.lists(names, min_size=count, max_size=count, unique=True))
    channels = [tuple(draw(st.permutations(ALL_CHANNELS))[: draw(st.integers(0, 6))]) for _ in range(count)]
    end_parents = sorted(draw(st.lists(st.integers(0, count - 1), max_size=4)))
    return Skeleton(
        joint_names,
        parents,
        draw(arrays(np.float64, (count, 3), elements=finite)),
        channels,
        end_parents,
        draw(arrays(np.float64, (len(end_parents), 3), elements=finite)),
    )


@st.composite
def clips(draw) -> BVHFile:
    sk = draw(skeletons())
    frames = draw(st.integers(0, 4)) if sk.num_channels else 0
    values = draw(arrays(np.float64, (frames, sk.num_channels), elements=finite))
    frame_time = draw(st.floats(min_value=0, exclude_min=True, allow_infinity=False))
    return BVHFile(sk, frame_time, values)


def assert_identical(a: BVHFile, b: BVHFile) -> None:
    assert a.skeleton.names == b.skeleton.names
    np.testing.assert_array_equal(a.skeleton.parents, b.skeleton.parents)
    assert a.skeleton.channels == b.skeleton.channels
    for x, y in [
        (a.skeleton.offsets, b.skeleton.offsets),
        (a.skeleton.end_offsets, b.skeleton.end_offsets),
        (a.values, b.values),
    ]:
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(np.signbit(x), np.signbit(y))  # -0.0 stays -0.0
    np.testing.assert_array_equal(a.skeleton.end_parents, b.skeleton.end_parents)
    assert a.frame_time == b.frame_time


@SETTINGS
@given(clips())
def test_write_then_read_is_exact(clip):
    assert_identical(parse_bvh(format_bvh(clip)), clip)


@SETTINGS
@given(clips())
def test_writing_is_stable(clip):
    text = format_bvh(clip)
    assert format_bvh(parse_bvh(text)) == text


# ------------------------------------------------------------ random spellings of one clip


@st.composite
def spellings(draw, value: float) -> str:
    """Text for ``value`` that reads back exactly: repr, exponent forms, '+', no leading 0."""
    text = draw(st.sampled_from([repr(value), f"{value:.17e}", f"{value:.17E}", _fixed(value)]))
    if draw(st.booleans()) and not text.startswith("-"):
        text = "+" + text
    if draw(st.booleans()):
        text = text.replace("0.", ".", 1) if text.lstrip("+-").startswith("0.") else text
    return text


@st.composite
def texts(draw, clip: BVHFile) -> str:
    """``clip`` written with random whitespace, line ends, keyword case and number spellings."""

    def gap() -> str:
        return draw(st.sampled_from([" ", "\t", "  ", " \t "]))

    def case(word: str) -> str:
        return draw(st.sampled_from([word, word.lower(), word.upper(), word.capitalize()]))

    out = []
    for line in format_bvh(clip).split("\n")[:-1]:
        words = line.split()
        head = words[0] if words else ""
        if head in ("ROOT", "JOINT"):  # the name is the rest of the line, spaces and all
            rest = line.strip()[len(head) :].strip()
            new = case(head) + gap() + rest
        elif head == "End":
            new = case("End") + gap() + case("Site") + draw(st.sampled_from(["", " tip"]))
        elif head == "CHANNELS":
            new = gap().join([case("CHANNELS"), words[1]] + [case(w) for w in words[2:]])
        elif head in ("Frames:",):
            new = case("Frames:") + gap() + words[1]
        elif head == "Frame":
            new = case("Frame") + gap() + case("Time:") + gap() + words[2]
        elif head == "OFFSET":
            new = gap().join([case("OFFSET")] + [draw(spellings(float(w))) for w in words[1:]])
        elif head and head[0] in "0123456789-+.":
            new = gap().join(draw(spellings(float(w))) for w in words)
        else:
            new = case(head) if head else ""
        indent = draw(st.sampled_from(["", " ", "\t\t"]))
        trail = draw(st.sampled_from(["", " ", "\t"]))
        blank = draw(st.sampled_from(["", "", "", " \t"]))
        end = draw(st.sampled_from(["\n", "\r\n", "\r"]))
        out.append(indent + new + trail + end + (blank + end if blank else ""))
    return draw(st.sampled_from(["", "\ufeff"])) + "".join(out)


@SETTINGS
@given(st.data())
def test_any_spelling_reads_the_same_clip(data):
    clip = data.draw(clips())
    text = data.draw(texts(clip))
    assert_identical(parse_bvh(text), clip)
    assert_identical(parse_bvh(text.encode("utf-8")), clip)


# ------------------------------------------------------------ the fast and slow parsers agree

DATA_ALPHABET = "0123456789eE+-.  \t"
# Mostly well-formed numbers (so the fast path often succeeds), some near misses.
data_tokens = st.one_of(
    st.from_regex(_NUMBER, fullmatch=True), st.text(DATA_ALPHABET.strip(), min_size=1, max_size=6)
)
data_lines = st.lists(data_tokens, max_size=4).flatmap(
    lambda toks: st.lists(
        st.sampled_from([" ", "\t", "  "]), min_size=len(toks) + 1, max_size=len(toks) + 1
    ).map(lambda gaps: "".join(g + t for g, t in zip(gaps, toks + [""])))
)


@SETTINGS
@given(
    st.lists(st.one_of(data_lines, st.text(DATA_ALPHABET, max_size=24)), min_size=1, max_size=6),
    st.integers(1, 4),
)
def test_fast_and_slow_row_parsers_agree(lines, columns):
    # The fast path (np.loadtxt) may only accept what the reference token scan accepts, and
    # must then give the same numbers.
    fast = _rows_fast(lines, columns)
    rd = _Reader("\n".join(lines), "x")
    try:
        slow = _rows_slow(rd, range(len(rd.lines)), columns, 0)
    except BVHError:
        assert fast is None
        return
    if fast is not None:
        np.testing.assert_array_equal(fast, slow)
        np.testing.assert_array_equal(np.signbit(fast), np.signbit(slow))


@SETTINGS
@given(st.text(DATA_ALPHABET.strip() + "xin_", min_size=1, max_size=12))
def test_number_pattern_accepts_only_what_float_reads_finitely(token):
    if _NUMBER.fullmatch(token):
        float(token)  # never raises for a token the pattern accepts
        row = _rows_fast([token], 1)
        assert row is None or row[0, 0] == float(token)
    else:
        assert _rows_fast([token], 1) is None


@SETTINGS
@given(finite)
def test_fixed_point_text_reads_back_exactly(value):
    text = _fixed(value)
    assert "e" not in text and "E" not in text
    assert float(text) == value and np.signbit(float(text)) == np.signbit(value)
