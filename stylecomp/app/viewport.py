"""The skeleton viewport: a native GL window hosting one :class:`SkeletonRenderer`.

Before the QApplication exists
------------------------------
Call :func:`configure_gl` first. It sets the default surface format (OpenGL 3.3 core
profile, a 24-bit depth buffer, no multisampling: under Mesa's software GL, 4x MSAA cut a
probe of 8 viewports from 61 to 19 fps) and ``Qt.AA_ShareOpenGLContexts``. Both only take
effect when set before ``QApplication(...)``.

Why native windows and not ``QOpenGLWidget``
--------------------------------------------
A window holding a ``QOpenGLWidget`` is composed through GL as a whole on every update of any
widget in it: Qt draws the raster backing store as a texture, then every GL widget's
framebuffer texture, then swaps the whole window. Under software GL that cost most of a
frame's budget at 1600x1000 before a single skeleton was drawn (docs/performance.md),
and a move of the frame line in the curves panel or a timeline label paid it too. Here each viewport draws into its own
native child window (a ``QWindow`` of OpenGL surface type, embedded with
``QWidget.createWindowContainer``): a repaint swaps only that view's pixels, and the ordinary
widgets around it flush only their dirty rectangles through the raster backing store.

One context for every viewport
------------------------------
A single :class:`QOpenGLContext` (and the moderngl context wrapping it) is made current on
each viewport's window in turn; the renderer's programs are compiled once for it (cached per
context by :mod:`stylecomp.render`). Switching the surface of one context is cheaper than
switching contexts, and the context does not depend on any window, so a viewport moved into
another top-level window (a floated dock) keeps its GPU objects. Viewports that need a
repaint are drawn together in one pass, on a zero-length timer, after the events that asked
for it: a frame step that moves eight viewports costs one pass.

- ``set_frame`` and the other setters only store data and schedule a repaint; the new pose
  is uploaded in :meth:`SkeletonViewport.paintGL`.
- When the context goes (its ``aboutToBeDestroyed`` signal, e.g. at exit) every viewport's GPU
  objects are freed first, with the context current on an offscreen surface; the data
  (clip, ghost, frame, camera) live on the viewport and survive.
- :meth:`SkeletonViewport.grab_array` draws the view into an offscreen framebuffer of the
  view's size, so it works for views that are hidden or not yet exposed.
  :func:`grab_with_views` composes a widget's own image with its viewports' (``QWidget.grab``
  does not see native child windows).

If no OpenGL 3.3 context can be had, the viewport shows what is missing ("OpenGL 3.3 is
required; this system offers ...") instead of drawing, keeps it in :attr:`error` and emits
:attr:`SkeletonViewport.gl_failed`, so the window can show it too.
"""

from __future__ import annotations

import atexit
import weakref
from functools import partial

import numpy as np
import shiboken6
from PySide6.QtCore import QCoreApplication, QEvent, QObject, QPointF, Qt, QTimer, Signal
from PySide6.QtGui import (
    QColor,
    QImage,
    QMouseEvent,
    QOffscreenSurface,
    QOpenGLContext,
    QPainter,
    QPixmap,
    QSurface,
    QSurfaceFormat,
    QWheelEvent,
    QWindow,
)
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget

from stylecomp.render import OrbitCamera, SkeletonRenderer, release_programs
from stylecomp.render.camera import UpAxis
from stylecomp.render.decor import Decor
from stylecomp.render.framing import ClipBounds, clip_bounds, fit_bounds, floor_height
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


# ============================================================================ the painter
class _Painter(QObject):
    """The GL context every viewport draws with, and the pass that repaints them.

    One per QApplication (its child, so it goes with it). ``error`` holds why no usable
    context could be made, "" while none was tried.
    """

    def __init__(self, app: QCoreApplication) -> None:
        super().__init__(app)
        self.qctx: QOpenGLContext | None = None
        self.ctx = None  # the moderngl context wrapping qctx
        self.offered: tuple[int, int] = (0, 0)
        self.error = ""
        self._offscreen: QOffscreenSurface | None = None
        self._screen = None  # moderngl's wrapper of framebuffer 0 (every window's)
        self._pending: dict[int, SkeletonViewport] = {}
        self._views: weakref.WeakSet = weakref.WeakSet()
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(0)
        self._timer.timeout.connect(self.paint_pending)

    # ------------------------------------------------------------------ scheduling
    def schedule(self, view: SkeletonViewport) -> None:
        self._pending[id(view)] = view
        if not self._timer.isActive():
            self._timer.start()

    def paint_pending(self) -> None:
        """Draw and swap every viewport that asked for it and can be seen."""
        views, self._pending = list(self._pending.values()), {}
        for view in views:
            try:
                visible = view.surface.isExposed() and view.isVisible()
            except RuntimeError:  # deleted on the C++ side since it asked
                continue
            if visible:
                self.paint(view)

    def paint(self, view: SkeletonViewport) -> bool:
        """Draw one viewport into its window and swap it; False when it cannot draw."""
        if not self.make_current(view.surface) or not view._ready(self):
            return False
        view.paintGL()
        self.qctx.swapBuffers(view.surface)
        view.frameSwapped.emit()
        return True

    # ------------------------------------------------------------------ the context
    def make_current(self, surface: QSurface | None = None) -> bool:
        """Make the context current on ``surface`` (the offscreen one when None)."""
        if self.error:
            return False
        if surface is None:
            surface = self._offscreen_surface()
        if self.qctx is None and not self._create():
            return False
        if not self.qctx.makeCurrent(surface):
            return False
        if self.ctx is None:
            return self._wrap()
        return True

    def _create(self) -> bool:
        qctx = QOpenGLContext(self)
        qctx.setFormat(surface_format())
        share = QOpenGLContext.globalShareContext()
        if share is not None:
            qctx.setShareContext(share)
        if not qctx.create():
            self.error = "no OpenGL context"
            return False
        fmt = qctx.format()
        self.offered = (fmt.majorVersion(), fmt.minorVersion())
        self.qctx = qctx
        qctx.aboutToBeDestroyed.connect(self.release)
        return True

    def _wrap(self) -> bool:
        import moderngl

        try:
            self.ctx = moderngl.create_context(require=REQUIRED_GL[0] * 100 + REQUIRED_GL[1] * 10)
        except Exception as exc:  # noqa: BLE001 - moderngl raises plain Exceptions naming what failed
            self.error = str(exc)
            return False
        self._screen = self.ctx.detect_framebuffer(0)
        return True

    def _offscreen_surface(self) -> QOffscreenSurface:
        if self._offscreen is None:
            self._offscreen = QOffscreenSurface()
            self._offscreen.setFormat(surface_format())
            self._offscreen.create()
        return self._offscreen

    def screen(self):
        """Framebuffer 0: the back buffer of the window the context is current on."""
        return self._screen

    def register(self, view: SkeletonViewport) -> None:
        self._views.add(view)

    def discard(self, renderer: SkeletonRenderer) -> None:
        """Free a dead viewport's GPU objects (its data went with it)."""
        try:
            if self.ctx is not None and renderer.ctx is self.ctx and self.make_current():
                renderer.release()
        except RuntimeError:  # the application (and the context) is being torn down
            pass

    def release(self) -> None:
        """Free every GPU object while the dying context can still be made current."""
        if self.ctx is None:
            return
        qctx, ctx = self.qctx, self.ctx
        current = qctx.makeCurrent(self._offscreen_surface())
        for view in list(self._views):
            view._forget_gl(release=current)
        if current:
            release_programs(ctx)
            ctx.release()
            qctx.doneCurrent()
        self.ctx = self._screen = None
        # The next paint makes a new context; this one goes when Qt (or we) delete it.
        self.qctx = None
        qctx.aboutToBeDestroyed.disconnect(self.release)

    def shutdown(self) -> None:
        """Free the GPU objects, the context and the offscreen surface while Qt's platform
        layer is alive. Run when the application quits and at interpreter exit: objects
        left to be deleted with the QApplication outlive its platform integration, and
        deleting a GL context or an offscreen surface then crashes."""
        qctx = self.qctx
        self.release()
        self._timer.stop()
        self._pending.clear()
        # PySide leaves each viewport's QWindow owned by Python although its container owns
        # it in C++: deleted from Python during finalisation, it would leave the container
        # a dangling pointer that ~QApplication follows. Deleting the containers now lets
        # them delete their windows the C++ way.
        for view in list(self._views):
            container = getattr(view, "_container", None)
            if container is not None and shiboken6.isValid(container):
                shiboken6.delete(container)
        for obj in (qctx, self._offscreen):
            if obj is not None:
                shiboken6.delete(obj)
        self._offscreen = None
        self.error = "the application is shutting down"


_PAINTER: _Painter | None = None


def painter() -> _Painter:
    """The viewports' painter for the running QApplication."""
    global _PAINTER
    app = QCoreApplication.instance()
    if app is None:
        raise RuntimeError("viewports need a QApplication")
    if _PAINTER is None or _PAINTER.parent() is not app:
        _PAINTER = _Painter(app)
        app.aboutToQuit.connect(_PAINTER.shutdown)
    return _PAINTER


@atexit.register
def _shutdown() -> None:
    if _PAINTER is not None:
        try:
            _PAINTER.shutdown()
        except RuntimeError:  # the QApplication went first: nothing of ours is left
            pass


# ============================================================================ the window
class _Surface(QWindow):
    """The native window a viewport draws in; it hands input and exposure to its viewport."""

    def __init__(self, view: SkeletonViewport) -> None:
        super().__init__()
        self.setSurfaceType(QSurface.SurfaceType.OpenGLSurface)
        self.setFormat(surface_format())
        # Keyboard focus stays with the main window, so its shortcuts (Space, arrows) work
        # after a click in a view.
        self.setFlag(Qt.WindowType.WindowDoesNotAcceptFocus, True)
        self._view = weakref.ref(view)

    def _forward(self, name: str, event) -> None:
        view = self._view()
        if view is not None:
            getattr(view, name)(event)

    def exposeEvent(self, event) -> None:  # noqa: N802 - Qt override
        view = self._view()
        if view is not None and self.isExposed():
            view.update()

    def mousePressEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._forward("mousePressEvent", event)

    def mouseMoveEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._forward("mouseMoveEvent", event)

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._forward("mouseReleaseEvent", event)

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._forward("mouseDoubleClickEvent", event)

    def event(self, event) -> bool:
        # Drags over the picture reach this native window, not the widgets around it: they go
        # to the viewport. A resize changes the pixels drawn; Qt's expose for it may come
        # later or not at all.
        kind = event.type()
        if kind in (QEvent.Type.DragEnter, QEvent.Type.DragMove, QEvent.Type.DragLeave, QEvent.Type.Drop):
            view = self._view()
            if view is not None:
                view._surface_drag(event)
                return True
        if kind == QEvent.Type.Resize:
            view = self._view()
            if view is not None:
                view.update()
        return QWindow.event(self, event)

    def wheelEvent(self, event: QWheelEvent) -> None:  # noqa: N802 - Qt override
        self._forward("wheelEvent", event)


# ============================================================================ the viewport
class SkeletonViewport(QWidget):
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

    frameSwapped = Signal()  # noqa: N815 - the name QOpenGLWidget and QOpenGLWindow use
    """Emitted after each repaint reached the view's window."""

    double_clicked = Signal()
    """A double-click on the picture (it also fits the view while :attr:`double_click_fits`)."""

    camera_moved = Signal(float, float, float)
    """The user orbited or zoomed: (degrees of yaw, degrees of pitch, zoom factor)."""

    drag_hover = Signal(bool)
    """Files that can be dropped are over the picture (True) or left it (False)."""

    files_dropped = Signal(list)
    """BVH or session files were dropped on the picture (their paths)."""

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
        self._pose: tuple[int, np.ndarray] | None = None
        self._decor: Decor | None = None
        self._shown: np.ndarray | None = None  # the clip with the decorations' points
        self._ghost_shown: np.ndarray | None = None
        self._floor = 0.0
        self._size = 1.0
        self._track = 0
        self._clip_dirty = self._ghost_dirty = True
        self._label_dirty = True
        self._fitted = False
        self._untouched = True  # no orbit, pan or zoom since the last fit
        self._bounds: tuple[np.ndarray, np.ndarray, str, ClipBounds] | None = None  # framing's
        self._drag: tuple[Qt.MouseButton, QPointF] | None = None
        self.double_click_fits = True
        self._build()
        self.setMinimumSize(40, 40)
        painter().register(self)

    def _build(self) -> None:
        self.surface = _Surface(self)
        self._container = QWidget.createWindowContainer(self.surface, self)
        self._container.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self._container.setMinimumSize(1, 1)
        self._message = QLabel(self)
        self._message.setWordWrap(True)
        self._message.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self._message.setStyleSheet("color: #e6e8ec; background: #23262d; padding: 12px;")
        self._message.hide()
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self._container)
        layout.addWidget(self._message)

    # ----------------------------------------------------------------- the editor's API
    def update(self, *args) -> None:
        """Schedule a repaint of the view (drawn with the other pending views in one pass)."""
        if self.error is None:
            painter().schedule(self)

    def context(self) -> QOpenGLContext | None:
        """The GL context the view draws with (shared by every viewport), None before the first paint."""
        return painter().qctx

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

    def set_clip(self, points: np.ndarray, colour: RGB | None = None, fit: bool | None = None) -> None:
        """Show ``points`` of shape (F, P, 3) (world, scene units) in ``colour``.

        The first clip is fitted into the view; later ones keep the camera (call
        :meth:`fit` to refit). ``fit=False``: not even the first, the caller frames it (a
        long take's framing reads every frame: once is enough). A pose set by
        :meth:`set_pose` is dropped.
        """
        clip = np.ascontiguousarray(points, dtype=np.float32)
        if clip.ndim != 3 or clip.shape[2] != 3 or len(clip) == 0:
            raise ValueError(f"clip points must have shape (F, P, 3) with F > 0, got {clip.shape}")
        self._clip = clip
        self._pose = None
        self._bounds = None  # another clip's (and its points) need not be kept
        if colour is not None:
            self._colour = colour
        self._clip_dirty = True
        if (
            fit is not False
            and not self._fitted
            and self._parents is not None
            and len(self._parents) == clip.shape[1]
        ):
            self.fit()
        self.update()

    def clear(self) -> None:
        """Show no skeleton (the floor and the camera stay) until the next :meth:`set_clip`:
        what the view showed is no longer what it stands for, and its content is on its way."""
        if self._clip is None:
            return
        self._clip = None
        self._pose = None
        self._bounds = None
        self._clip_dirty = True
        self.update()

    def set_pose(self, points: np.ndarray, frame: int | None = None) -> None:
        """Show ``points`` (P, 3) at ``frame`` (the current one when None) instead of the clip's.

        The editor's slider path: a new result is shown at the frame on screen before the
        whole clip is evaluated. The clip's other frames, its floor and framing stay; the
        next :meth:`set_clip` replaces the pose.
        """
        if self._clip is None:
            return
        pose = np.asarray(points, dtype=np.float32)
        if pose.shape != self._clip.shape[1:]:
            raise ValueError(f"pose must have shape {self._clip.shape[1:]}, got {pose.shape}")
        self._pose = (self._clamped(self._frame if frame is None else frame), pose.copy())
        self.update()

    def has_pose(self, frame: int | None = None) -> bool:
        """Whether a :meth:`set_pose` pose is shown at ``frame`` (the current one when None)."""
        return self._pose is not None and self._pose[0] == self._clamped(
            self._frame if frame is None else frame
        )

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

    def set_decor(self, decor: Decor | None) -> None:
        """Tints, joint scales, a facing cue and foot pins for the clip (None: plain).

        Its ``points`` must match the clip's; the decorations apply to the ghost too (its
        pins stay folded).
        """
        if decor is self._decor:
            return
        self._decor = decor
        self._clip_dirty = self._ghost_dirty = True
        self.update()

    def set_frame(self, frame: int) -> None:
        """Show frame ``frame`` (clamped to the clip): stores it and schedules a repaint.

        Setting the frame shown already schedules nothing.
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
        clip, parents, up = self._clip, self._parents, self.camera.up
        cached = self._bounds
        if cached is None or cached[0] is not clip or cached[1] is not parents or cached[2] != up:
            # Read once per clip: the refits at every new shape of the tile cost nothing.
            cached = self._bounds = (clip, parents, up, clip_bounds(clip, parents, up))
        fit_bounds(self.camera, cached[3], self._aspect(), frame=self._clamped(self._frame))
        self._fitted = True
        self._untouched = True
        self.update()

    # ----------------------------------------------------------------- GL lifetime
    def _ready(self, p: _Painter) -> bool:
        """With the shared context current: check its version and make the renderer."""
        if self.error is not None:
            return False
        if p.offered < tuple(self.required_gl):
            self._fail(p.offered)
            return False
        if self._ctx is not p.ctx:
            self._ctx = p.ctx
            if self.renderer is None:
                self.renderer = SkeletonRenderer(p.ctx, up=self.camera.up)
                # The data go with the widget; its GPU objects must be freed explicitly.
                self.destroyed.connect(partial(p.discard, self.renderer))
            else:
                self.renderer.rebind(p.ctx)
            self._clip_dirty = self._ghost_dirty = self._label_dirty = True
        return True

    def _forget_gl(self, release: bool) -> None:
        """The shared context is going: free this view's GPU objects (it is current)."""
        if self.renderer is not None and release:
            self.renderer.release()
        self._ctx = None

    def _fail(self, offered: tuple[int, int], detail: str = "") -> None:
        need = "{}.{}".format(*self.required_gl)
        have = "no OpenGL context" if offered == (0, 0) else "OpenGL {}.{}".format(*offered)
        renderer = _gl_renderer(painter().qctx)
        message = f"OpenGL {need} is required; this system offers {have}"
        if renderer:
            message += f" ({renderer})"
        if detail:
            message += f": {detail}"
        self.error = message
        self._message.setText(message + ".\nUpdate the graphics driver, or install Mesa (software GL).")
        self._container.hide()  # a native window would cover the message
        self._message.show()
        self.gl_failed.emit(message)

    def _check_gl(self) -> None:
        """Try the shared context now (it may never have been made); fail if it cannot be had."""
        p = painter()
        if self.error is None and not p.make_current():
            self._fail(p.offered, p.error if p.error != "no OpenGL context" else "")

    # ----------------------------------------------------------------- painting
    def paintGL(self) -> None:  # noqa: N802 - the name QOpenGLWidget uses
        """Draw the view into the window the shared context is current on."""
        self._draw(painter().screen(), self._device_size())

    def _draw(self, framebuffer, size: tuple[int, int]) -> None:
        if self._ctx is None or self.renderer is None:
            return
        if self._clip_dirty or self._ghost_dirty:
            self._push_scene()
        if self._label_dirty:
            self.renderer.set_label(self._title_image(self.devicePixelRatioF()) if self._title else None)
            self._label_dirty = False
        if self._shown is not None and "clip" in self.renderer.keys():
            i = self._clamped(self._frame)
            if self._pose is not None and self._pose[0] == i:
                pose = self._decorated(self._pose[1][None], [i])[0]
            else:
                pose = self._shown[i]
            self.renderer.set_points("clip", pose)
            self.camera.track(pose[self._track])
            if self._ghost_shown is not None and "ghost" in self.renderer.keys():
                self.renderer.set_points("ghost", self._ghost_shown[min(i, len(self._ghost_shown) - 1)])
        self.renderer.draw(self.camera, size, framebuffer)

    def _push_scene(self) -> None:
        # Skeletons are replaced under the same keys, so an unchanged topology (a new result
        # of the same skeleton) keeps its GPU buffers; the ghost is re-read only when it
        # changed, not on every slider move that replaces the clip.
        r = self.renderer
        clip, parents = self._clip, self._parents
        if clip is None or parents is None or len(parents) != clip.shape[1]:
            r.clear()
            self._shown = self._ghost_shown = None
            self._clip_dirty = self._ghost_dirty = False
            return
        decor = self._decor if self._decor is not None and self._decor.points == clip.shape[1] else None
        shown_parents = parents if decor is None else decor.parents(parents)
        if self._clip_dirty or "clip" not in r.keys():
            self._floor = floor_height(clip, self.camera.up)
            r.set_floor(height=self._floor)
            self._size = analyse(clip, parents).size
            self._shown = self._decorated(clip)
            self._track = analyse(self._shown, shown_parents).track
            tints = None if decor is None else decor.tints_for(self._colour)
            scales = None if decor is None else decor.scales()
            r.set_skeleton(
                "clip",
                self._shown[self._clamped(self._frame)],
                shown_parents,
                self._colour,
                clip=self._shown,
                tints=tints,
                joint_scales=scales,
            )
            self._ghost_dirty = True  # its decorations follow the clip's
        if self._ghost_dirty or (self._ghost is not None and "ghost" not in r.keys()):
            ghost = self._ghost
            if ghost is not None and ghost.shape[1:] == clip.shape[1:]:
                self._ghost_shown = self._decorated(ghost, pins=False)
                r.set_skeleton(
                    "ghost",
                    self._ghost_shown[0],
                    shown_parents,
                    self._ghost_colour,
                    ghost=True,
                    clip=self._ghost_shown,
                )
            else:
                self._ghost_shown = None
                r.remove("ghost")
        self._clip_dirty = self._ghost_dirty = False

    def _decorated(self, poses: np.ndarray, frames=None, pins: bool = True) -> np.ndarray:
        decor = self._decor
        if decor is None or decor.points != poses.shape[1] or not decor.extra:
            return poses
        return decor.apply(poses, frames, floor=self._floor, size=self._size, pins=pins)

    def _title_image(self, ratio: float) -> np.ndarray:
        """The title rasterised by Qt (the system font, HiDPI aware) as RGBA (h, w, 4)."""
        metrics = self.fontMetrics()
        w = int((metrics.horizontalAdvance(self._title) + 8) * ratio)
        h = int((metrics.height() + 4) * ratio)
        image = QImage(max(w, 1), max(h, 1), QImage.Format.Format_RGBA8888)
        image.setDevicePixelRatio(ratio)
        image.fill(QColor(0, 0, 0, 0))
        qp = QPainter(image)
        qp.setFont(self.font())
        qp.setPen(QColor(230, 232, 236))
        qp.drawText(4, 2 + metrics.ascent(), self._title)
        qp.end()
        return _rgba_array(image)

    # ----------------------------------------------------------------- helpers
    def _device_size(self) -> tuple[int, int]:
        ratio = self.devicePixelRatioF()
        return max(int(round(self.width() * ratio)), 1), max(int(round(self.height() * ratio)), 1)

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
        """The view as drawn now, ``(h, w, 3)`` uint8 (device pixels), for tests and exports.

        Drawn into an offscreen framebuffer of the view's size with the same renderer, so a
        hidden view can be grabbed too; a view without GL gives its message's pixels.
        """
        if self.error is None:
            self._check_gl()
        p = painter()
        if self.error is not None or not p.make_current() or not self._ready(p):
            image = self.grab().toImage().convertToFormat(QImage.Format.Format_RGBA8888)
            return _rgba_array(image)[..., :3].copy()
        size = self._device_size()
        ctx = p.ctx
        fbo = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer(size)], depth_attachment=ctx.depth_renderbuffer(size)
        )
        try:
            self._draw(fbo, size)
            pixels = np.frombuffer(fbo.read(components=3, alignment=1), dtype=np.uint8)
        finally:
            for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                attachment.release()
            fbo.release()
        return pixels.reshape(size[1], size[0], 3)[::-1].copy()  # GL rows run bottom-up

    # ----------------------------------------------------------------- events
    def showEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().showEvent(event)
        self._check_gl()
        self.update()

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().resizeEvent(event)
        # A tile is often filled before the layout has sized it: refit to the real shape
        # unless the user has moved the camera since.
        if self._fitted and self._untouched:
            self.fit()
        self.update()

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
            d_yaw, d_pitch = -ORBIT_PER_PIXEL * delta.x(), ORBIT_PER_PIXEL * delta.y()
            self.camera.orbit(d_yaw, d_pitch)
            self.camera_moved.emit(d_yaw, d_pitch, 1.0)
        elif button in (Qt.MouseButton.RightButton, Qt.MouseButton.MiddleButton):
            h = max(self.height(), 1)
            self.camera.pan(delta.x() / h, delta.y() / h)
        self.update()
        event.accept()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._drag = None
        event.accept()

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        if self.double_click_fits:
            self.fit()
        self.double_clicked.emit()
        event.accept()

    def wheelEvent(self, event: QWheelEvent) -> None:  # noqa: N802 - Qt override
        notches = event.angleDelta().y() / 120.0
        if notches:
            self._untouched = False
            self.camera.zoom(ZOOM_PER_NOTCH**notches)
            self.camera_moved.emit(0.0, 0.0, ZOOM_PER_NOTCH**notches)
            self.update()
        event.accept()

    def follow_camera(self, d_yaw: float, d_pitch: float, zoom: float) -> None:
        """Turn and zoom the camera as another (linked) viewport's was: its own target and
        distance stay its own, only the change is copied."""
        if d_yaw or d_pitch:
            self.camera.orbit(d_yaw, d_pitch)
        if zoom != 1.0:
            self.camera.zoom(zoom)
        self._untouched = False
        self.update()

    def _surface_drag(self, event) -> None:
        """A drag over the picture (from the native window): highlight, then offer the files."""
        from .viewgrid import dropped_paths

        kind = event.type()
        if kind == QEvent.Type.DragLeave:
            self.drag_hover.emit(False)
            return
        paths = dropped_paths(event.mimeData())
        if not paths:
            event.ignore()
            return
        event.acceptProposedAction()
        if kind == QEvent.Type.Drop:
            self.drag_hover.emit(False)
            self.files_dropped.emit(paths)
        else:
            self.drag_hover.emit(True)


def grab_with_views(widget: QWidget) -> QPixmap:
    """``widget.grab()`` with every visible viewport inside it drawn in place.

    ``QWidget.grab`` renders widgets through the raster engine and leaves native child
    windows (the viewports) empty; this paints each one's :meth:`SkeletonViewport.grab_array`
    over its place, for screenshots.
    """
    pixmap = widget.grab()
    qp = QPainter(pixmap)
    for view in widget.findChildren(SkeletonViewport):
        if not view.isVisibleTo(widget):
            continue
        rgb = np.ascontiguousarray(view.grab_array())
        image = QImage(rgb.data, rgb.shape[1], rgb.shape[0], 3 * rgb.shape[1], QImage.Format.Format_RGB888)
        image.setDevicePixelRatio(view.devicePixelRatioF())
        qp.drawImage(view.mapTo(widget, view.rect().topLeft()), image)
    qp.end()
    return pixmap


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
    except Exception:  # noqa: BLE001 - a context that failed half-way may not answer; the message does without
        return ""
