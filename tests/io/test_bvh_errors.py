"""Malformed BVH: each case raises BVHError naming the line, the column and what was expected.

The cases edit ``SMALL`` (see ``bvh_fixtures.py``); its line 31 is ``Frames: 3``, line 32
``Frame Time: 0.0333333`` and lines 33 to 35 the three frames. An error at the end of the
file points just past the last character (line 35, column 32).
"""

from __future__ import annotations

import codecs

import pytest
from bvh_fixtures import SMALL

from stylecomp.io.bvh import BVHError, parse_bvh

ROW2 = "1 2 3 90 0 0 0 0 0 0 0 0 0 0 0"


def sub(old: str, new: str):
    def edit(text: str) -> str:
        assert old in text
        return text.replace(old, new, 1)

    return edit


# id, edit of SMALL, line, column, what the message must say (a substring)
CASES = [
    (
        "frames not a number",
        sub("Frames: 3", "Frames: abc"),
        31,
        9,
        "expected a whole number after 'Frames:', found 'abc'",
    ),
    ("frames negative", sub("Frames: 3", "Frames: -3"), 31, 9, "whole number"),
    ("frames fractional", sub("Frames: 3", "Frames: 2.5"), 31, 9, "whole number"),
    ("frames missing value", sub("Frames: 3", "Frames:"), 31, 8, "found the end of the line"),
    ("frames two values", sub("Frames: 3", "Frames: 3 4"), 31, 11, "expected one value"),
    (
        "more frames declared",
        sub("Frames: 3", "Frames: 4"),
        35,
        32,
        "'Frames: 4' but only 3 rows of values found",
    ),
    (
        "huge frames declared",
        sub("Frames: 3", "Frames: 10000000000"),
        35,
        32,
        "'Frames: 10000000000' but only 3 rows",
    ),
    (
        "fewer frames declared",
        sub("Frames: 3", "Frames: 2"),
        35,
        1,
        "'Frames: 2' but 3 rows of values found; row 3 starts here",
    ),
    ("no Frames line", sub("Frames: 3\n", ""), 31, 1, "expected 'Frames:', found 'Frame Time:"),
    ("no Frame Time line", sub("Frame Time: 0.0333333\n", ""), 32, 1, "expected 'Frame Time:', found '0 0 0"),
    ("frame time zero", sub("0.0333333", "0"), 32, 13, "frame time must be positive, found '0'"),
    ("frame time negative", sub("0.0333333", "-0.03"), 32, 13, "must be positive"),
    ("frame time underflows", sub("0.0333333", "1e-400"), 32, 13, "must be positive"),
    ("frame time nan", sub("0.0333333", "nan"), 32, 13, "expected a number after 'Frame Time:'"),
    ("frame time infinite", sub("0.0333333", "1e999"), 32, 13, "out of range"),
    ("nan value", sub(ROW2, ROW2.replace("90", "nan")), 34, 7, "expected a number, found 'nan'"),
    ("inf value", sub(ROW2, ROW2.replace("90", "inf")), 34, 7, "found 'inf'"),
    ("Infinity value", sub(ROW2, ROW2.replace("90", "-Infinity")), 34, 7, "found '-Infinity'"),
    ("overflowing value", sub(ROW2, ROW2.replace("90", "1e999")), 34, 7, "number '1e999' is out of range"),
    ("underscore digits", sub(ROW2, ROW2.replace("90", "9_0")), 34, 7, "found '9_0'"),
    ("non-ascii digits", sub(ROW2, ROW2.replace("90", "٩٠")), 34, 7, "found '٩٠'"),
    ("decimal comma", sub(ROW2, ROW2.replace("90", "90,5")), 34, 7, "found '90,5'"),
    ("hex", sub(ROW2, ROW2.replace("90", "0x5A")), 34, 7, "found '0x5A'"),
    ("double sign", sub(ROW2, ROW2.replace("90", "--90")), 34, 7, "found '--90'"),
    ("bare exponent", sub(ROW2, ROW2.replace("90", "9e")), 34, 7, "found '9e'"),
    ("bare point", sub(ROW2, ROW2.replace("90", ".")), 34, 7, "found '.'"),
    (
        "glued numbers",
        sub(ROW2, ROW2.replace("90 0", "90.0-7.5")),
        34,
        7,
        "found '90.0-7.5' (two numbers without a space between them?)",
    ),
    ("row too short", sub(ROW2, ROW2[:-2]), 34, 29, "expected 15 values on frame 2, found 14"),
    ("row too long", sub(ROW2, ROW2 + " 7"), 34, 32, "expected 15 values on frame 2, found 16"),
    ("text after last frame", lambda t: t + "END\n", 36, 1, "expected a number, found 'END'"),
    ("two files concatenated", lambda t: t + t, 36, 1, "expected a number, found 'HIERARCHY'"),
    (
        "frames before header",
        sub("Frames: 3\n", "0 0 0\nFrames: 3\n"),
        31,
        1,
        "expected 'Frames:', found '0 0 0'",
    ),
    ("no MOTION", lambda t: t[: t.index("MOTION")], 29, 2, "file ends before MOTION"),
    ("MOTION missing", sub("MOTION\n", ""), 30, 1, "expected ROOT or MOTION, found 'Frames:'"),
    ("MOTION with text", sub("MOTION", "MOTION 3"), 30, 8, "expected a line break after MOTION"),
    ("extra closing brace", sub("}\nMOTION", "}\n}\nMOTION"), 30, 1, "unbalanced '}'"),
    (
        "missing closing brace",
        sub("}\nMOTION", "MOTION"),
        29,
        1,
        "MOTION before joint 'Hips' (line 2) is closed: missing '}'",
    ),
    (
        "missing opening brace",
        sub("\tJOINT Spine\n\t{\n", "\tJOINT Spine\n"),
        7,
        3,
        "expected '{', found 'OFFSET'",
    ),
    (
        "brace with text",
        sub("\t\t}\n\t}\n\tJOINT LeftLeg", "\t\t} x\n\t}\n\tJOINT LeftLeg"),
        18,
        5,
        "expected a line break after '}'",
    ),
    (
        "duplicate joint name",
        sub("JOINT Head", "JOINT Spine"),
        10,
        9,
        "duplicate joint name 'Spine' (first at line 6)",
    ),
    ("joint without name", sub("JOINT Head", "JOINT"), 10, 8, "JOINT needs a name"),
    (
        "unknown channel",
        sub("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation Wrotation"),
        9,
        34,
        "unknown channel 'Wrotation'",
    ),
    (
        "duplicate channel",
        sub("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation zrotation"),
        9,
        34,
        "duplicate channel 'zrotation'",
    ),
    (
        "channel count too high",
        sub("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"),
        9,
        12,
        "CHANNELS 4 but 3 channel names follow",
    ),
    (
        "channel count absurd",
        sub("CHANNELS 3 Zrotation", "CHANNELS 99999999999999999999999 Zrotation"),
        9,
        12,
        "count '99999999999999999999999' after CHANNELS is absurdly large",
    ),
    ("frames absurd", sub("Frames: 3", "Frames: " + "7" * 5000), 31, 9, "absurdly large"),
    (
        "channel count not a number",
        sub("CHANNELS 3 Zrotation", "CHANNELS three Zrotation"),
        9,
        12,
        "expected a whole number after CHANNELS, found 'three'",
    ),
    (
        "second CHANNELS",
        sub("\t\tOFFSET 0 10 0\n", "\t\tOFFSET 0 10 0\n\t\tCHANNELS 0\n"),
        10,
        3,
        "second CHANNELS in joint 'Spine'",
    ),
    (
        "second OFFSET",
        sub("\t\tOFFSET 0 10 0\n", "\t\tOFFSET 0 10 0\n\t\tOFFSET 0 10 0\n"),
        9,
        3,
        "second OFFSET",
    ),
    (
        "missing OFFSET",
        sub("\t\tOFFSET 0 10 0\n", ""),
        9,
        3,
        "expected OFFSET for joint 'Spine' (line 6) before JOINT",
    ),
    (
        "missing CHANNELS",
        sub("\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n", ""),
        23,
        3,
        "expected CHANNELS for joint 'LeftLeg' (line 20) before End Site",
    ),
    (
        "OFFSET short",
        sub("OFFSET 0 10 0", "OFFSET 0 10"),
        8,
        14,
        "expected a number in OFFSET, found the end of the line",
    ),
    ("OFFSET long", sub("OFFSET 0 10 0", "OFFSET 0 10 0 4"), 8, 17, "expected 3 numbers"),
    ("OFFSET nan", sub("OFFSET 0 10 0", "OFFSET 0 nan 0"), 8, 12, "found 'nan'"),
    ("OFFSET overflow", sub("OFFSET 0 10 0", "OFFSET 0 1e999 0"), 8, 12, "out of range"),
    (
        "JOINT inside End Site",
        sub("\t\t\t\tOFFSET 0 2 0\n", "\t\t\t\tOFFSET 0 2 0\n\t\t\t\tJOINT x\n"),
        17,
        5,
        "JOINT inside an End Site (opened at line 14)",
    ),
    (
        "CHANNELS inside End Site",
        sub("\t\t\t\tOFFSET 0 2 0\n", "\t\t\t\tOFFSET 0 2 0\n\t\t\t\tCHANNELS 0\n"),
        17,
        5,
        "CHANNELS inside an End Site",
    ),
    (
        "End Site without OFFSET",
        sub("\t\t\t\tOFFSET 0 2 0\n", ""),
        16,
        4,
        "expected OFFSET for End Site (line 14) before '}'",
    ),
    ("End misspelt", sub("\t\t\tEnd Site", "\t\t\tEnd Stie"), 14, 4, "expected 'End Site'"),
    ("ROOT inside joint", sub("JOINT Head", "ROOT Head"), 10, 3, "ROOT inside joint 'Spine'"),
    ("JOINT outside ROOT", sub("ROOT Hips", "JOINT Hips"), 2, 1, "JOINT outside any ROOT"),
    (
        "misspelt keyword",
        sub("OFFSET 3 0 0", "OFSET 3 0 0"),
        22,
        3,
        "expected OFFSET, CHANNELS, JOINT, End Site or '}', found 'OFSET'",
    ),
    ("no HIERARCHY", sub("HIERARCHY\n", ""), 1, 1, "expected HIERARCHY, found 'ROOT Hips'"),
    ("no ROOT", lambda t: "HIERARCHY\n" + t[t.index("MOTION") :], 2, 1, "expected ROOT before MOTION"),
    ("empty", lambda t: "", 1, 1, "empty file"),
    ("only whitespace", lambda t: " \n\t\r\n", 1, 1, "empty file"),
    ("truncated in hierarchy", lambda t: t[:200], 11, 4, "file ends inside joint 'Head'"),
]


@pytest.mark.parametrize("edit,line,column,message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_malformed_file_names_line_column_and_expectation(edit, line, column, message):
    with pytest.raises(BVHError) as info:
        parse_bvh(edit(SMALL), "walk.bvh")
    err = info.value
    assert message in err.message
    assert (err.line, err.column) == (line, column), str(err)
    assert str(err) == f"walk.bvh:{line}:{column}: {err.message}"
    assert "\n" not in str(err)


BYTE_CASES = [
    ("utf-16 without BOM", SMALL.encode("utf-16-le"), 1, 2, "UTF-16 without a byte-order mark"),
    ("utf-16-be without BOM", SMALL.encode("utf-16-be"), 1, 1, "NUL byte"),
    (
        "latin-1 name",
        SMALL.replace("Spine", "Spïne").encode("latin-1"),
        6,
        10,
        "byte 0xef is not valid UTF-8",
    ),
    (
        "cp1252 quote",
        SMALL.replace("Head", "Head\u2019s").encode("cp1252"),
        10,
        13,
        "byte 0x92 is not valid UTF-8",
    ),
    ("cut UTF-8 sequence", SMALL.encode() + "é".encode()[:1], 36, 1, "0xc3"),
    ("NUL in a name", SMALL.replace("Spine", "Sp\0ine").encode(), 6, 10, "NUL byte"),
    ("NUL in data", SMALL.replace(ROW2, "1 2\0 3").encode(), 34, 4, "NUL byte"),
    (
        "line numbers count CR",
        SMALL.replace("\n", "\r").replace("Spine", "Sp\xffine").encode("latin-1"),
        6,
        10,
        "0xff",
    ),
    ("bad UTF-16 after BOM", codecs.BOM_UTF16_LE + SMALL.encode("utf-16-le")[:-1], 1, None, "invalid UTF-16"),
    ("random bytes", bytes(range(256)) * 4, 1, 1, "NUL byte"),
]


@pytest.mark.parametrize(
    "data,line,column,message", [c[1:] for c in BYTE_CASES], ids=[c[0] for c in BYTE_CASES]
)
def test_undecodable_bytes_are_located(data, line, column, message):
    with pytest.raises(BVHError) as info:
        parse_bvh(data, "x.bvh")
    assert message in info.value.message
    assert (info.value.line, info.value.column) == (line, column), str(info.value)


def test_nul_in_a_str_is_located():
    with pytest.raises(BVHError) as info:
        parse_bvh(SMALL.replace("Head", "He\0ad"))
    assert (info.value.line, info.value.column) == (10, 11)


def test_error_survives_pickling():
    import pickle

    with pytest.raises(BVHError) as info:
        parse_bvh(SMALL.replace("Frames: 3", "Frames: x"), "w.bvh")
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value) and again.line == 31
