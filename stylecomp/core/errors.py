"""Errors the user is meant to read: one line that names what is wrong and where."""


class StylecompError(ValueError):
    """Bad input or an impossible request. The CLI prints it as one line and exits 2."""


def excerpt(text: str, limit: int = 40) -> str:
    """At most ``limit`` characters of ``text``, every unprintable one escaped.

    For quoting a file in an error: a short excerpt says what was found without showing
    more of a file than that (a session may point at any file), and no escape sequence of
    the file reaches the terminal.
    """
    short = text if len(text) <= limit else text[: limit - 3] + "..."
    return printable(short)


def printable(text: str) -> str:
    """``text`` with every character a terminal would act on escaped: control characters
    (ANSI escape sequences), bidirectional overrides, other format characters. Plain spaces
    and printable characters of any script stay as they are."""
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in text)


def printable_json(text: str) -> str:
    """JSON text (``json.dumps(..., ensure_ascii=False)``) with every unprintable character
    written as its ``\\uXXXX`` escape: the same JSON, safe on a terminal."""
    if text.isprintable():
        return text
    out = []
    for ch in text:
        if ch.isprintable():
            out.append(ch)
        elif ord(ch) > 0xFFFF:
            v = ord(ch) - 0x10000
            out.append(f"\\u{0xD800 + (v >> 10):04x}\\u{0xDC00 + (v & 0x3FF):04x}")
        else:
            out.append(f"\\u{ord(ch):04x}")
    return "".join(out)
