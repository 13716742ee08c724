"""The skeleton renderer: numpy arrays in, pixels out (moderngl, no Qt).

- :class:`SkeletonRenderer` draws skeletons on a moderngl context the caller owns.
- :class:`OrbitCamera` is the camera (pure numpy).
- :data:`PALETTE` gives every kind of clip its colour.
- :func:`render_frames`, :func:`contact_sheet`, :func:`export_animation` render headless on a
  standalone context.
"""

from .camera import OrbitCamera
from .geometry import display_parents, track_index
from .offscreen import (
    GLUnavailableError,
    auto_camera,
    contact_sheet,
    create_standalone_context,
    export_animation,
    floor_height,
    iter_frames,
    render_frames,
)
from .palette import PALETTE, Palette
from .renderer import SkeletonRenderer, programs, release_programs

__all__ = [
    "GLUnavailableError",
    "OrbitCamera",
    "PALETTE",
    "Palette",
    "SkeletonRenderer",
    "auto_camera",
    "contact_sheet",
    "create_standalone_context",
    "display_parents",
    "export_animation",
    "floor_height",
    "iter_frames",
    "programs",
    "release_programs",
    "render_frames",
    "track_index",
]
