"""Colours: one per kind of clip, the same in every viewport, image and export.

Colours are ``(r, g, b)`` floats in ``[0, 1]`` (sRGB). The clip colours are chosen to stay
distinct from each other and from the dark background under the renderer's shading; the
first component colours follow Tableau 10, the usual choice for categorical data, and the
other five were picked to stay apart from them (see ``Palette.components``).
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass, field
from typing import Literal

RGB = tuple[float, float, float]
Role = Literal["a", "b", "sum", "merged", "result", "ghost"]


def hex_rgb(code: str) -> RGB:
    """``"#4e79a7"`` -> ``(0.306, 0.475, 0.655)``."""
    code = code.lstrip("#")
    if len(code) != 6:
        raise ValueError(f"expected a colour like '#4e79a7', got {code!r}")
    return tuple(int(code[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]


@dataclass(frozen=True)
class Palette:
    """The colour of every kind of skeleton and of the scene.

    Attributes
    ----------
    a, b : RGB
        Clip A and clip B.
    sum : RGB
        The sum of all components (the reconstruction).
    merged : RGB
        A merged (user-combined) component.
    result : RGB
        The transfer result.
    ghost : RGB
        A reference skeleton drawn translucent behind another (e.g. the base under the result).
    components : tuple of RGB
        Colours of the individual components, cycled by index.
    background, floor, grid : RGB
        The scene.
    """

    a: RGB = hex_rgb("#4e9be8")
    b: RGB = hex_rgb("#f28e2b")
    sum: RGB = hex_rgb("#d0d4dc")
    merged: RGB = hex_rgb("#e15759")
    result: RGB = hex_rgb("#59c36a")
    ghost: RGB = hex_rgb("#9aa3b2")
    components: tuple[RGB, ...] = field(
        default_factory=lambda: tuple(
            hex_rgb(c)
            # Ten, each at least 25 CIELAB units (Delta E 1976) from every other and from
            # A, B, the result, the merge and the sum: ten components never share a colour.
            for c in (
                "#76b7b2",
                "#edc948",
                "#b07aa1",
                "#ff9da7",
                "#9c755f",
                "#c5e06b",
                "#a48cf0",
                "#e07ae0",
                "#6fd3ff",
                "#8f9a3c",
            )
        )
    )
    background: RGB = hex_rgb("#23262d")
    floor: RGB = hex_rgb("#3a3f49")
    grid: RGB = hex_rgb("#565d6a")

    def component(self, index: int) -> RGB:
        """Colour of component ``index``: the list's, then hues the golden angle apart."""
        if index < len(self.components):
            return self.components[index]
        hue = (0.11 + 0.381966 * (index - len(self.components))) % 1.0
        return colorsys.hsv_to_rgb(hue, 0.45, 0.9)

    def role(self, role: Role) -> RGB:
        """Colour of a clip kind by name, e.g. ``palette.role("result")``."""
        if role not in ("a", "b", "sum", "merged", "result", "ghost"):
            raise ValueError(f"unknown palette role {role!r}")
        return getattr(self, role)

    def cycle(self, index: int) -> RGB:
        """Colour for the ``index``-th of a list of unnamed clips: A, B, result, then components."""
        named = (self.a, self.b, self.result, self.merged)
        return named[index] if index < len(named) else self.component(index - len(named))


PALETTE = Palette()


def as_rgba(colour, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """An ``(r, g, b)`` or ``(r, g, b, a)`` colour (floats in [0, 1] or a ``"#rrggbb"`` string) as RGBA."""
    if isinstance(colour, str):
        colour = hex_rgb(colour)
    c = tuple(float(v) for v in colour)
    if len(c) == 3:
        c = c + (alpha,)
    if len(c) != 4 or any(not 0.0 <= v <= 1.0 for v in c):
        raise ValueError(f"colour must be 3 or 4 floats in [0, 1], got {colour!r}")
    return c  # type: ignore[return-value]
