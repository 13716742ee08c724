"""Errors the user is meant to read: one line that names what is wrong and where."""


class StylecompError(ValueError):
    """Bad input or an impossible request. The CLI prints it as one line and exits 2."""
