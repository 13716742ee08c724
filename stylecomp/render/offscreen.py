"""Headless rendering: frames as arrays, contact sheets as PNG, animations as GIF or MP4.

Everything here makes its own standalone moderngl context (or takes one), so it runs with
no window system and no Qt: in the CLI, in tests, in a worker thread of the editor.
Images are encoded by Pillow (PNG, GIF frames) and, if it is installed, the ffmpeg that
imageio-ffmpeg provides (MP4); the project writes no image codec of its own. Animations are
streamed: a frame is rendered, encoded and written before the next one is rendered, so an
18-minute clip needs the memory of one frame, not of all of them (Pillow's own GIF writer
keeps every frame until the end, so the GIF container is written here, around Pillow's
encoding of each frame).
"""

from __future__ import annotations

import contextlib
import copy
import io
import os
import subprocess
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import moderngl
import numpy as np

from ..core.errors import StylecompError
from . import geometry
from .camera import OrbitCamera, UpAxis
from .framing import auto_camera, floor_height
from .palette import PALETTE, as_rgba
from .renderer import SkeletonRenderer, release_programs

REQUIRED_GL = 330
DEFAULT_SIZE = (480, 360)
# GIF frame delays are whole centiseconds and most viewers play delays under 20 ms at 100 ms.
GIF_MAX_FPS = 50.0


class GLUnavailableError(StylecompError):
    """No OpenGL 3.3 context could be created on this system."""


def create_standalone_context() -> moderngl.Context:
    """A headless OpenGL 3.3 context.

    With a display, GLX (moderngl's default) comes first: Qt's xcb windows use GLX, and a
    thread that has had an EGL context current fails to make a GLX one current
    (``BadAccess`` in ``X_GLXMakeCurrent``), which would take the editor down. Without a
    display (a server, CI without Xvfb), EGL first, which needs none.

    Raises
    ------
    GLUnavailableError
        Naming what each backend answered.
    """
    backends = (None, "egl") if os.environ.get("DISPLAY") else ("egl", None)
    failures = []
    for backend in backends:
        kwargs = {"backend": backend} if backend else {}
        try:
            ctx = moderngl.create_standalone_context(require=REQUIRED_GL, **kwargs)
        except Exception as exc:  # noqa: BLE001 - glcontext raises bare Exceptions with the loader's message
            failures.append(f"{backend or 'default'}: {str(exc).strip() or type(exc).__name__}")
            continue
        return ctx
    raise GLUnavailableError("cannot create an OpenGL 3.3 context (" + "; ".join(failures) + ")")


@contextlib.contextmanager
def _context(ctx: moderngl.Context | None) -> Iterator[moderngl.Context]:
    """The given standalone context made current for the block, or a new one released after.

    Making the given one current matters when another standalone context was created (and
    made current) since: creating a context switches the thread to it.
    """
    if ctx is not None:
        with ctx:
            yield ctx
        return
    own = create_standalone_context()
    try:
        yield own
    finally:
        release_programs(own)
        own.release()


class OffscreenTarget:
    """A colour + depth framebuffer of ``size = (width, height)`` and its read-back."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int]) -> None:
        self.size = (int(size[0]), int(size[1]))
        if min(self.size) < 1:
            raise StylecompError(f"image size must be positive, got {self.size[0]}x{self.size[1]}")
        self._colour = ctx.renderbuffer(self.size, 4)
        self._depth = ctx.depth_renderbuffer(self.size)
        self.framebuffer = ctx.framebuffer(color_attachments=[self._colour], depth_attachment=self._depth)

    def read(self) -> np.ndarray:
        """The image, ``(height, width, 3)`` uint8, top row first."""
        w, h = self.size
        data = self.framebuffer.read(components=3, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)[::-1].copy()

    def release(self) -> None:
        ctx = self.framebuffer.ctx
        if ctx.fbo is self.framebuffer:
            # moderngl rebinds its current framebuffer after creating another; left pointing
            # at a released one, the next OffscreenTarget would fail with GL_INVALID_OPERATION.
            ctx.detect_framebuffer(0).use()
        for obj in (self.framebuffer, self._colour, self._depth):
            obj.release()


def _frame_indices(frames, count: int) -> np.ndarray:
    if frames is None:
        return np.arange(count)
    if isinstance(frames, slice):
        return np.arange(count)[frames]
    idx = np.asarray(frames, dtype=np.intp).reshape(-1)
    if len(idx) and (idx.min() < -count or idx.max() >= count):
        raise StylecompError(f"frame index out of range for a clip of {count} frames")
    return idx % max(count, 1)


def _check_clip(points: np.ndarray, parents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim == 2:
        pts = pts[None]
    if pts.ndim != 3 or pts.shape[2] != 3 or len(pts) == 0:
        raise StylecompError(f"points must have shape (F, P, 3) with F > 0, got {np.shape(points)}")
    par = np.asarray(parents, dtype=np.intp).reshape(-1)
    if len(par) != pts.shape[1]:
        raise StylecompError(f"parents has {len(par)} entries for {pts.shape[1]} points")
    return pts, par


def iter_frames(
    points: np.ndarray,
    parents: np.ndarray,
    size: tuple[int, int] = DEFAULT_SIZE,
    frames=None,
    camera: OrbitCamera | None = None,
    colour=PALETTE.a,
    *,
    ghost: np.ndarray | None = None,
    ghost_colour=PALETTE.ghost,
    up: UpAxis = "y",
    ctx: moderngl.Context | None = None,
) -> Iterator[np.ndarray]:
    """Render frames one at a time: like :func:`render_frames`, without holding them all."""
    pts, par = _check_clip(points, parents)
    ghost_pts = None if ghost is None else _check_clip(ghost, parents)[0]
    idx = _frame_indices(frames, len(pts))
    with _context(ctx) as gl:
        target = OffscreenTarget(gl, size)
        renderer = SkeletonRenderer(gl, up=up)
        try:
            cam = camera if camera is not None else auto_camera(pts, par, size[0] / size[1], up)
            track = geometry.track_index(pts, par)
            renderer.set_floor(height=floor_height(pts, up))
            renderer.set_skeleton("clip", pts[idx[0] if len(idx) else 0], par, colour, clip=pts)
            if ghost_pts is not None:
                renderer.set_skeleton(
                    "ghost", ghost_pts[0], par, as_rgba(ghost_colour), ghost=True, clip=ghost_pts
                )
            for i in idx:
                renderer.set_points("clip", pts[i])
                if ghost_pts is not None:
                    renderer.set_points("ghost", ghost_pts[min(i, len(ghost_pts) - 1)])
                cam.track(pts[i, track])
                renderer.draw(cam, target.size, target.framebuffer)
                yield target.read()
        finally:
            renderer.release()
            target.release()


def render_frames(
    points: np.ndarray,
    parents: np.ndarray,
    size: tuple[int, int] = DEFAULT_SIZE,
    frames=None,
    camera: OrbitCamera | None = None,
    colour=PALETTE.a,
    **kwargs,
) -> list[np.ndarray]:
    """Render frames of a clip offscreen.

    Parameters
    ----------
    points : ndarray of shape (F, P, 3)
        World points (joints and End Sites) of every frame, scene units.
    parents : ndarray of int, shape (P,)
    size : (int, int)
        Image width and height in pixels.
    frames : slice, sequence of int or None
        Which frames (all when None).
    camera : OrbitCamera, optional
        Used as is (and moved, if it follows); by default :func:`auto_camera`.
    colour : colour
        The skeleton's colour (see :mod:`stylecomp.render.palette`).
    **kwargs
        ``ghost`` (F2, P, 3) points drawn translucent behind, ``ghost_colour``, ``up``,
        ``ctx`` (a moderngl context to use instead of a new standalone one).

    Returns
    -------
    list of ndarray of shape (height, width, 3), uint8
    """
    return list(iter_frames(points, parents, size, frames, camera, colour, **kwargs))


def _label_strip(text: str, width: int, height: int = 20):
    from PIL import Image, ImageDraw

    strip = Image.new("RGB", (width, height), tuple(int(255 * c) for c in PALETTE.background))
    ImageDraw.Draw(strip).text((6, (height - 11) // 2), text, fill=(230, 232, 236))
    return strip


def contact_sheet(
    rows: list[tuple[str, np.ndarray]],
    parents: np.ndarray,
    path: str | os.PathLike,
    frames: int = 6,
    size: tuple[int, int] = (200, 240),
    *,
    colours: Sequence | None = None,
    up: UpAxis = "y",
) -> np.ndarray:
    """Write a PNG with a few evenly spaced frames of each clip, one labelled row per clip.

    Every row is seen from the same distance, so poses compare at the same scale.

    Parameters
    ----------
    rows : list of (str, ndarray of shape (F, P, 3))
        A label and the clip's points; rows may differ in length, not in skeleton.
    parents : ndarray of int, shape (P,)
    path : path-like
        The PNG to write.
    frames : int
        Frames per row.
    size : (int, int)
        Width and height of each frame's cell in pixels.
    colours : sequence of colours, optional
        One per row; by default the palette's clip colours in order (A, B, result, ...).

    Returns
    -------
    ndarray of shape (H, W, 3), uint8
        The sheet as written.
    """
    from PIL import Image

    if not rows:
        raise StylecompError("a contact sheet needs at least one row")
    if frames < 1:
        raise StylecompError(f"frames per row must be at least 1, got {frames}")
    clips = [_check_clip(pts, parents)[0] for _, pts in rows]
    aspect = size[0] / size[1]
    cameras = [auto_camera(c, parents, aspect, up) for c in clips]
    distance = max(c.distance for c in cameras)
    images = []
    with _context(None) as gl:
        for (label, _), clip, cam, k in zip(rows, clips, cameras, range(len(rows))):
            cam.distance = distance
            idx = np.unique(np.linspace(0, len(clip) - 1, frames).round().astype(int))
            colour = colours[k] if colours is not None else PALETTE.cycle(k)
            cells = render_frames(clip, parents, size, idx, cam, colour, up=up, ctx=gl)
            row = np.concatenate(cells + [np.zeros_like(cells[0])] * (frames - len(cells)), axis=1)
            images.append(np.asarray(_label_strip(label, row.shape[1])))
            images.append(row)
    sheet = np.concatenate(images, axis=0)
    Image.fromarray(sheet).save(Path(path), format="PNG")
    return sheet


def export_animation(
    points: np.ndarray,
    parents: np.ndarray,
    path: str | os.PathLike,
    fps: float,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: OrbitCamera | None = None,
    **kwargs,
) -> Path:
    """Write every frame of a clip as an animated GIF (Pillow) or MP4 (imageio-ffmpeg).

    Parameters
    ----------
    points : ndarray of shape (F, P, 3)
        The frames to write, already at the output rate.
    parents : ndarray of int, shape (P,)
    path : path-like
        ``.gif`` or ``.mp4``.
    fps : float
        The frames' rate. A GIF plays at most 50 fps: above that every k-th frame is kept
        (a 120 fps clip becomes a 40 fps GIF of the same duration).
    size : (int, int)
        Width and height in pixels (even, for MP4).
    camera : OrbitCamera, optional
        By default :func:`auto_camera`.
    **kwargs
        Passed to :func:`iter_frames` (``colour``, ``ghost``, ``up``, ``ctx`` ...).

    Returns
    -------
    Path
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if not np.isfinite(fps) or fps <= 0:
        raise StylecompError(f"fps must be positive, got {fps}")
    if suffix == ".gif":
        step, gif_fps = gif_rate(fps)
        idx = np.arange(len(_check_clip(points, parents)[0]))[::step]
        # The palette from the first, middle and last frames, rendered on a copy of the
        # camera (a following camera moves as it renders).
        probe = render_frames(
            points, parents, size, idx[[0, len(idx) // 2, -1]], copy.deepcopy(camera), **kwargs
        )
        frames = iter_frames(points, parents, size, slice(None, None, step), camera, **kwargs)
        _write_gif(path, frames, gif_fps, probe)
    elif suffix == ".mp4":
        _write_mp4(path, iter_frames(points, parents, size, None, camera, **kwargs), size, fps)
    else:
        raise StylecompError(f"{path}: unsupported animation format {suffix or '(none)'!r}; use .gif or .mp4")
    return path


def gif_rate(fps: float) -> tuple[int, float]:
    """``(k, rate)``: a GIF of a clip at ``fps`` keeps every k-th frame and plays at ``rate``.

    Faster than a GIF can play (a 120 fps capture), every k-th frame is kept so the preview
    still plays in real time: 120 fps -> every 3rd frame at 40 fps.
    """
    step = max(int(np.ceil(fps / GIF_MAX_FPS - 1e-9)), 1)
    return step, fps / step


def _write_gif(path: Path, frames: Iterator[np.ndarray], fps: float, probe: Sequence[np.ndarray]) -> None:
    """Stream ``frames`` into an animated GIF with one palette made from ``probe`` frames.

    One palette for the whole animation, so colours do not flicker from frame to frame as
    per-frame palettes would. Each frame is quantised and LZW-encoded by Pillow and its
    image block written at once: memory holds one frame, whatever the clip's length.
    """
    from PIL import Image

    mosaic = Image.new("RGB", (probe[0].shape[1], probe[0].shape[0] * len(probe)))
    for k, im in enumerate(probe):
        mosaic.paste(Image.fromarray(im), (0, k * im.shape[0]))
    palette = mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    table = bytes(palette.getpalette()[: 3 * 256]).ljust(3 * 256, b"\0")
    count = 0
    with open(path, "wb") as out:
        for frame in frames:
            image = Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE)
            if count == 0:
                w, h = image.size
                # Header, logical screen (global colour table of 256 entries), loop forever.
                out.write(b"GIF89a" + w.to_bytes(2, "little") + h.to_bytes(2, "little") + b"\xf7\x00\x00")
                out.write(table)
                out.write(b"\x21\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")
            delay = _gif_delay(count, fps)
            # Graphic control: leave the frame in place, this frame's delay in centiseconds.
            out.write(b"\x21\xf9\x04\x04" + (delay // 10).to_bytes(2, "little") + b"\x00\x00")
            out.write(_gif_image_block(image, table))
            count += 1
        if count == 0:
            raise StylecompError("no frames to write")
        out.write(b"\x3b")


def _gif_delay(index: int, fps: float) -> int:
    """Frame ``index``'s delay in milliseconds (whole centiseconds), as :func:`gif_delays`."""
    return int(np.round((index + 1) * 100.0 / fps) - np.round(index * 100.0 / fps)) * 10


def _gif_image_block(image, table: bytes) -> bytes:
    """The image descriptor and LZW data of one P-mode frame, as Pillow encodes it.

    Pillow writes the frame as a one-frame GIF; its image block is cut out of that file. When
    Pillow's colour table for it is not the animation's, it becomes the frame's local one.
    """
    buffer = io.BytesIO()
    image.save(buffer, format="GIF", optimize=False)
    data = buffer.getvalue()
    flags = data[10]
    pos = 13
    own = b""
    if flags & 0x80:
        size = 3 << ((flags & 7) + 1)
        own, pos = data[pos : pos + size], pos + size
    while data[pos] == 0x21:  # extensions Pillow may add: skip their sub-blocks
        pos += 2
        while data[pos]:
            pos += data[pos] + 1
        pos += 1
    if data[pos] != 0x2C:
        raise StylecompError("Pillow wrote a GIF frame this writer cannot read")
    descriptor = bytearray(data[pos : pos + 10])
    rest = data[pos + 10 : -1]  # to the trailer
    if descriptor[9] & 0x80:  # a local table of its own already
        return bytes(descriptor) + rest
    if own and own != table[: len(own)]:
        descriptor[9] |= 0x80 | (flags & 7)
        return bytes(descriptor) + own + rest
    return bytes(descriptor) + rest


def gif_delays(count: int, fps: float) -> list[int]:
    """Per-frame GIF delays in milliseconds that keep ``count`` frames at ``fps`` in real time.

    GIF stores delays in whole centiseconds, so one fixed delay would play 30 fps at
    33.3 fps (3 cs). Rounding each frame's start time instead gives 3, 3, 4, 3, 3, 4 cs: the
    clip keeps its duration.
    """
    starts = np.round(np.arange(count + 1) * 100.0 / fps)
    return [int(d) * 10 for d in np.diff(starts)]


def _write_mp4(path: Path, frames: Iterator[np.ndarray], size: tuple[int, int], fps: float) -> None:
    """Pipe ``frames`` to ffmpeg (imageio-ffmpeg's binary) and fail when ffmpeg fails.

    imageio-ffmpeg's own ``write_frames`` does not report ffmpeg's exit status, so a disk
    that fills up while the file is finished would pass unnoticed (a truncated MP4 renamed
    over the earlier preview). Here the status is checked, and ffmpeg's reason given.
    """
    try:
        import imageio_ffmpeg
    except ImportError:
        raise StylecompError(
            f"{path}: MP4 export needs the optional package imageio-ffmpeg "
            "(pip install imageio-ffmpeg); GIF export needs nothing extra"
        ) from None
    if size[0] % 2 or size[1] % 2:
        raise StylecompError(f"MP4 needs an even width and height, got {size[0]}x{size[1]}")
    cmd = [
        imageio_ffmpeg.get_ffmpeg_exe(),
        "-y",
        "-nostdin",
        "-v",
        "error",
        "-f",
        "rawvideo",
        "-vcodec",
        "rawvideo",
        "-s",
        f"{size[0]}x{size[1]}",
        "-pix_fmt",
        "rgb24",
        "-r",
        f"{fps:.12g}",
        "-i",
        "-",
        "-an",
        "-vcodec",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        "-crf",
        "25",
        "-f",
        "mp4",
        os.fspath(path),
    ]
    with tempfile.TemporaryFile() as errors:
        process = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=errors)
        try:
            try:
                for frame in frames:
                    process.stdin.write(np.ascontiguousarray(frame).tobytes())
            except BrokenPipeError:
                pass  # ffmpeg stopped; its status and message say why
            finally:
                with contextlib.suppress(BrokenPipeError):
                    process.stdin.close()
            code = process.wait()
        except BaseException:
            process.kill()
            process.wait()
            raise
        errors.seek(0)
        message = errors.read()[-2000:].decode("utf-8", "replace")
    if code != 0:
        import errno

        lines = [ln.strip() for ln in message.splitlines() if ln.strip()]
        if "No space left on device" in message:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), os.fspath(path))
        last = lines[-1][:200] if lines else "no message"
        raise StylecompError(f"{path}: ffmpeg could not write the MP4 (exit status {code}: {last})")
