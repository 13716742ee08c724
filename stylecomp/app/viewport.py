"""The skeleton viewport: a ``QOpenGLWidget`` hosting one :class:`SkeletonRenderer`.

Before the QApplication exists
------------------------------
Call :func:`configure_gl` first. It sets the default surface format (OpenGL 3.3 core
profile, a 24-bit depth buffer, no multisampling: under Mesa's software GL, 4x MSAA cut a
probe of 8 viewports from 61 to 19 fps) and ``Qt.AA_ShareOpenGLContexts``, which lets a
viewport move into a floating dock or another window without losing its textures. Both
only take effect when set before ``QApplication(...)``.

How the widget uses GL
----------------------
- ``initializeGL`` wraps the widget's context in a moderngl context
  (``moderngl.create_context()`` on Qt's current context) and makes the renderer.
- ``paintGL`` wraps ``defaultFramebufferObject()`` every time (``ctx.detect_framebuffer``):
  Qt renders the widget into its own framebuffer object, which is not framebuffer 0 and can
  change on resize.
- When the widget moves to another top-level window Qt destroys its context and calls
  ``initializeGL`` again with a new one; the context's ``aboutToBeDestroyed`` signal frees
  the GPU objects first (PySide6's ``hellogl2`` example does the same). The data (clip,
  ghost, frame, camera) live on the widget and survive.
- ``set_frame`` only stores the index and schedules a repaint; the new pose is uploaded in
  ``paintGL``.

If no OpenGL 3.3 context can be had, the widget shows what is missing ("OpenGL 3.3 is
required; this system offers ...") instead of drawing, keeps it in :attr:`error` and emits
:attr:`SkeletonViewport.gl_failed`, so the window can show it too.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QCoreApplication, QPointF, Qt, Signal
from PySide6.QtGui import QColor, QImage, QMouseEvent, QPainter, QSurfaceFormat, QWheelEvent
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from PySide6.QtWidgets import QLabel, QWidget

from stylecomp.render import OrbitCamera, SkeletonRenderer, release_programs
from stylecomp.render.camera import UpAxis
from stylecomp.render.framing import fit_clip, floor_height
from stylecomp.render.geometry import analyse
from stylecomp.render.palette import PALETTE, RGB

REQUIRED_GL = (3, 3)
# Degrees of orbit per pixel of drag, and zoom per wheel notch (120 units of angle delta).
ORBIT_PER_PIXEL = 0.4
ZOOM_PER_NOTCH = 0.85


def surface_format() -> QSurfaceFormat:
    """OpenGL 3.3 core, 24-bit depth, 8-bit stencil, no multisampling."""
    fmt = QSurfaceFormat()
    fmt.setRenderableType(QSurfaceFormat.RenderableType.OpenGL)
    fmt.setVersion(*REQUIRED_GL)
    fmt.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    fmt.setDepthBufferSize(24)
    fmt.setStencilBufferSize(8)
    fmt.setSamples(0)
    return fmt


def configure_gl() -> bool:
    """Set the surface format and context sharing; call before the QApplication exists.

    Returns
    -------
    bool
        False when a QApplication already existed: the default format is still set (it
        applies to contexts made from now on) but context sharing could not be switched on.
    """
    QSurfaceFormat.setDefaultFormat(surface_format())
    if QCoreApplication.instance() is not None:
        return False
    QCoreApplication.setAttribute(Qt.ApplicationAttribute.AA_ShareOpenGLContexts)
    return True


class SkeletonViewport(QOpenGLWidget):
    """A GL view of one clip (and optionally a ghost behind it) at the current frame.

    Mouse: left-drag orbits, right- or middle-drag pans, the wheel zooms, a double-click
    fits the clip.

    Parameters
    ----------
    parent : QWidget, optional
    title : str
        Drawn at the top-left corner of the view (empty: none).
    up : {"y", "z"}
        The clips' up axis.
    """

    gl_failed = Signal(str)
    """Emitted once with the message when no usable GL context could be made."""

    required_gl: tuple[int, int] = REQUIRED_GL

    def __init__(self, parent: QWidget | None = None, title: str = "", up: UpAxis = "y") -> None:
        super().__init__(parent)
        self.camera = OrbitCamera(up=up)
        self.error: str | None = None
        self._ctx = None
        self.renderer: SkeletonRenderer | None = None
        self._title = title
        self._parents: np.ndarray | None = None
        self._clip: np.ndarray | None = None
        self._colour: RGB = PALETTE.a
        self._ghost: np.ndarray | None = None
        self._ghost_source: object = None
        self._ghost_colour: RGB = PALETTE.ghost
        self._frame = 0
        self._track = 0
        self._clip_dirty = self._ghost_dirty = True
        self._label_dirty = True
        self._fitted = False
        self._untouched = True  # no orbit, pan or zoom since the last fit
        self._drag: tuple[Qt.MouseButton, QPointF] | None = None
        self._message = QLabel(self)
        self._message.setWordWrap(True)
        self._message.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self._message.setStyleSheet("color: #e6e8ec; background: #23262d; padding: 12px;")
        self._message.hide()
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        self.setMinimumSize(40, 40)

    # ----------------------------------------------------------------- the editor's API
    def set_title(self, title: str) -> None:
        self._title = title
        self._label_dirty = True
        self.update()

    def set_skeleton(self, parents: np.ndarray) -> None:
        """The parent of every point, shape (P,), ``-1`` for none (joints then End Sites)."""
        parents = np.asarray(parents, dtype=np.intp).reshape(-1)
        if self._parents is None or not np.array_equal(parents, self._parents):
            self._parents = parents
            self._clip_dirty = self._ghost_dirty = True
            if not self._fitted and self._clip is not None:
                self.fit()
            self.update()

    def set_clip(self, points: np.ndarray, colour: RGB | None = None) -> None:
        """Show ``points`` of shape (F, P, 3) (world, scene units) in ``colour``.

        The first clip is fitted into the view; later ones keep the camera (call
        :meth:`fit` to refit).
        """
        clip = np.ascontiguousarray(points, dtype=np.float32)
        if clip.ndim != 3 or clip.shape[2] != 3 or len(clip) == 0:
            raise ValueError(f"clip points must have shape (F, P, 3) with F > 0, got {clip.shape}")
        self._clip = clip
        if colour is not None:
            self._colour = colour
        self._clip_dirty = True
        if not self._fitted and self._parents is not None and len(self._parents) == clip.shape[1]:
            self.fit()
        self.update()

    def set_colour(self, colour: RGB) -> None:
        self._colour = colour
        self._clip_dirty = True
        self.update()

    def set_ghost(self, points: np.ndarray | None, colour: RGB | None = None) -> None:
        """A second clip (F2, P, 3) drawn translucent behind the first, or None for none.

        Passing the array already shown (the same object) changes nothing, so a caller may
        set the ghost on every slider move at no cost.
        """
        if points is self._ghost_source and (colour is None or colour == self._ghost_colour):
            return
        self._ghost_source = points
        self._ghost = None if points is None else np.ascontiguousarray(points, dtype=np.float32)
        if colour is not None:
            self._ghost_colour = colour
        self._ghost_dirty = True
        self.update()

    def set_frame(self, frame: int) -> None:
        """Show frame ``frame`` (clamped to the clip): stores it and schedules a repaint.

        Setting the frame shown already schedules nothing: every repaint of one viewport
        recomposes the whole window, which is most of a frame's cost under software GL.
        """
        frame = int(frame)
        if frame == self._frame:
            return
        self._frame = frame
        self.update()

    @property
    def frame(self) -> int:
        return self._frame

    def set_follow(self, follow: bool) -> None:
        """Keep the character's root in view as it walks (the target tracks its ground position).

        Switching it on centres the view on the root; asking for the mode already on keeps
        the camera where the user put it.
        """
        if bool(follow) == self.camera.follow:
            return
        self.camera.set_follow(follow, self._root_now())
        self.update()

    def fit(self) -> None:
        """Frame the clip: the whole of it, or (following) one pose around the root."""
        if self._clip is None or self._parents is None or len(self._parents) != self._clip.shape[1]:
            return
        fit_clip(self.camera, self._clip, self._parents, self._aspect(), frame=self._clamped(self._frame))
        self._fitted = True
        self._untouched = True
        self.update()

    # ----------------------------------------------------------------- GL lifetime
    def initializeGL(self) -> None:  # noqa: N802 - Qt override
        import moderngl

        qctx = self.context()
        fmt = qctx.format() if qctx is not None else None
        offered = (fmt.majorVersion(), fmt.minorVersion()) if fmt is not None else (0, 0)
        if qctx is None or not qctx.isValid() or offered < tuple(self.required_gl):
            self._fail(offered)
            return
        try:
            ctx = moderngl.create_context(require=self.required_gl[0] * 100 + self.required_gl[1] * 10)
        except Exception as exc:  # moderngl raises plain Exceptions naming what failed
            self._fail(offered, str(exc))
            return
        self._ctx = ctx
        if self.renderer is None:
            self.renderer = SkeletonRenderer(ctx, up=self.camera.up)
        else:
            self.renderer.rebind(ctx)
        self._clip_dirty = self._ghost_dirty = self._label_dirty = True
        qctx.aboutToBeDestroyed.connect(self._release_gl)

    def _release_gl(self) -> None:
        """Free every GPU object while the dying context can still be made current."""
        if self._ctx is None:
            return
        self.makeCurrent()
        if self.renderer is not None:
            self.renderer.release()
        release_programs(self._ctx)
        self._ctx.release()
        self._ctx = None
        self.doneCurrent()

    def _fail(self, offered: tuple[int, int], detail: str = "") -> None:
        need = "{}.{}".format(*self.required_gl)
        have = "no OpenGL context" if offered == (0, 0) else "OpenGL {}.{}".format(*offered)
        renderer = _gl_renderer(self.context())
        message = f"OpenGL {need} is required; this system offers {have}"
        if renderer:
            message += f" ({renderer})"
        if detail:
            message += f": {detail}"
        self.error = message
        self._message.setText(message + ".\nUpdate the graphics driver, or install Mesa (software GL).")
        self._message.setGeometry(self.rect())
        self._message.show()
        self.gl_failed.emit(message)

    # ----------------------------------------------------------------- painting
    def paintGL(self) -> None:  # noqa: N802 - Qt override
        if self._ctx is None or self.renderer is None:
            return
        ratio = self.devicePixelRatioF()
        size = (max(int(round(self.width() * ratio)), 1), max(int(round(self.height() * ratio)), 1))
        if self._clip_dirty or self._ghost_dirty:
            self._push_scene()
        if self._label_dirty:
            self.renderer.set_label(self._title_image(ratio) if self._title else None)
            self._label_dirty = False
        if self._clip is not None and "clip" in self.renderer.keys():
            i = self._clamped(self._frame)
            self.renderer.set_points("clip", self._clip[i])
            self.camera.track(self._clip[i, self._track])
            if self._ghost is not None and "ghost" in self.renderer.keys():
                self.renderer.set_points("ghost", self._ghost[min(i, len(self._ghost) - 1)])
        framebuffer = self._ctx.detect_framebuffer(self.defaultFramebufferObject())
        self.renderer.draw(self.camera, size, framebuffer)

    def _push_scene(self) -> None:
        # Skeletons are replaced under the same keys, so an unchanged topology (a new result
        # of the same skeleton) keeps its GPU buffers; the ghost is re-read only when it
        # changed, not on every slider move that replaces the clip.
        r = self.renderer
        clip, parents = self._clip, self._parents
        if clip is None or parents is None or len(parents) != clip.shape[1]:
            r.clear()
            self._clip_dirty = self._ghost_dirty = False
            return
        if self._clip_dirty or "clip" not in r.keys():
            r.set_floor(height=floor_height(clip, self.camera.up))
            self._track = analyse(clip, parents).track
            r.set_skeleton("clip", clip[self._clamped(self._frame)], parents, self._colour, clip=clip)
        if self._ghost_dirty or (self._ghost is not None and "ghost" not in r.keys()):
            ghost = self._ghost
            if ghost is not None and ghost.shape[1:] == clip.shape[1:]:
                r.set_skeleton("ghost", ghost[0], parents, self._ghost_colour, ghost=True, clip=ghost)
            else:
                r.remove("ghost")
        self._clip_dirty = self._ghost_dirty = False

    def _title_image(self, ratio: float) -> np.ndarray:
        """The title rasterised by Qt (the system font, HiDPI aware) as RGBA (h, w, 4)."""
        metrics = self.fontMetrics()
        w = int((metrics.horizontalAdvance(self._title) + 8) * ratio)
        h = int((metrics.height() + 4) * ratio)
        image = QImage(max(w, 1), max(h, 1), QImage.Format.Format_RGBA8888)
        image.setDevicePixelRatio(ratio)
        image.fill(QColor(0, 0, 0, 0))
        painter = QPainter(image)
        painter.setFont(self.font())
        painter.setPen(QColor(230, 232, 236))
        painter.drawText(4, 2 + metrics.ascent(), self._title)
        painter.end()
        return _rgba_array(image)

    # ----------------------------------------------------------------- helpers
    def _clamped(self, frame: int) -> int:
        n = 0 if self._clip is None else len(self._clip)
        return int(np.clip(frame, 0, max(n - 1, 0)))

    def _root_now(self) -> np.ndarray | None:
        if self._clip is None or self._parents is None or len(self._parents) != self._clip.shape[1]:
            return None
        return self._clip[self._clamped(self._frame), analyse(self._clip, self._parents).track]

    def _aspect(self) -> float:
        return max(self.width(), 1) / max(self.height(), 1)

    def grab_array(self) -> np.ndarray:
        """The rendered image as ``(h, w, 3)`` uint8 (device pixels), for tests and exports."""
        image = self.grabFramebuffer().convertToFormat(QImage.Format.Format_RGBA8888)
        return _rgba_array(image)[..., :3].copy()

    # ----------------------------------------------------------------- events
    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().resizeEvent(event)
        self._message.setGeometry(self.rect())
        # A tile is often filled before the layout has sized it: refit to the real shape
        # unless the user has moved the camera since.
        if self._fitted and self._untouched:
            self.fit()

    def mousePressEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._drag = (event.button(), event.position())
        event.accept()

    def mouseMoveEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        if self._drag is None:
            return
        button, last = self._drag
        delta = event.position() - last
        self._drag = (button, event.position())
        self._untouched = False
        if button == Qt.MouseButton.LeftButton:
            self.camera.orbit(-ORBIT_PER_PIXEL * delta.x(), ORBIT_PER_PIXEL * delta.y())
        elif button in (Qt.MouseButton.RightButton, Qt.MouseButton.MiddleButton):
            h = max(self.height(), 1)
            self.camera.pan(delta.x() / h, delta.y() / h)
        self.update()
        event.accept()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._drag = None
        event.accept()

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self.fit()
        event.accept()

    def wheelEvent(self, event: QWheelEvent) -> None:  # noqa: N802 - Qt override
        notches = event.angleDelta().y() / 120.0
        if notches:
            self._untouched = False
            self.camera.zoom(ZOOM_PER_NOTCH**notches)
            self.update()
        event.accept()


def _rgba_array(image: QImage) -> np.ndarray:
    """An RGBA8888 QImage as an (h, w, 4) uint8 array (a copy; rows may be padded)."""
    rows = np.frombuffer(image.constBits(), dtype=np.uint8).reshape(image.height(), image.bytesPerLine())
    return rows[:, : image.width() * 4].reshape(image.height(), image.width(), 4).copy()


def _gl_renderer(qctx) -> str:
    """The GL_RENDERER string of a Qt context, or "" when it cannot be had."""
    try:
        if qctx is None or not qctx.isValid():
            return ""
        value = qctx.functions().glGetString(0x1F01)  # GL_RENDERER
        return value if isinstance(value, str) else ""
    except Exception:  # a context that failed half-way may not answer; the message does without
        return ""
