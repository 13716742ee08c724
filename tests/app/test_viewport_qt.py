"""The GL viewport under Xvfb with Mesa's software GL (pytest-qt).

Each viewport draws in a native GL window, which ``QT_QPA_PLATFORM=offscreen`` cannot give a
context, so these run on the ``xcb`` platform: under ``xvfb-run`` (scripts/test does that when
there is no display) or, with no display at all, on an Xvfb this module starts itself. Mouse
events go to the viewport's native window, as a user's do.
"""

from __future__ import annotations

import numpy as np
import pytest
from xdisplay import require_display

require_display("1280x1024x24")

from PySide6.QtCore import QEvent, QPoint, QPointF, Qt  # noqa: E402
from PySide6.QtGui import QMouseEvent, QSurfaceFormat, QWheelEvent  # noqa: E402
from PySide6.QtWidgets import QApplication, QLabel, QVBoxLayout, QWidget  # noqa: E402

from stylecomp.app.viewport import SkeletonViewport, configure_gl, grab_with_views  # noqa: E402
from stylecomp.render import PALETTE  # noqa: E402

configure_gl()  # before pytest-qt makes the QApplication (a no-op for sharing if it exists)

SIZE = (240, 180)
BACKGROUND = np.round(np.array(PALETTE.background) * 255)


@pytest.fixture(autouse=True)
def _xcb(qapp):
    if qapp.platformName() != "xcb":
        pytest.skip(f"the QApplication runs on {qapp.platformName()!r}; GL widgets need xcb")


def walk(frames: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """A stick figure (180 units tall, in the x-y plane) stepping along +z, arms swinging."""
    pose = np.array(
        [[0, 90, 0], [0, 150, 0], [0, 180, 0], [-50, 150, 0], [50, 150, 0], [-20, 0, 0], [20, 0, 0]],
        dtype=np.float64,
    )
    parents = np.array([-1, 0, 1, 1, 1, 0, 0])
    clip = np.repeat(pose[None], frames, axis=0)
    phase = np.linspace(0, 2 * np.pi, frames)
    clip[:, 3, 1] += 40 * np.sin(phase)
    clip[:, 4, 1] -= 40 * np.sin(phase)
    clip[:, :, 2] += np.linspace(0, 300, frames)[:, None]
    return clip, parents


def looks_like(rgb: np.ndarray, colour) -> bool:
    c = np.asarray(colour, dtype=float)
    rgb = np.asarray(rgb, dtype=float)
    cos = rgb @ c / (np.linalg.norm(rgb) * np.linalg.norm(c) + 1e-9)
    return bool(cos > 0.97 and np.linalg.norm(rgb - BACKGROUND) > 40)


def colour_mask(image: np.ndarray, colour) -> np.ndarray:
    rgb = image.astype(float)
    c = np.asarray(colour, dtype=float)
    cos = rgb @ c / (np.linalg.norm(rgb, axis=-1) * np.linalg.norm(c) + 1e-9)
    return (cos > 0.97) & (np.linalg.norm(rgb - BACKGROUND, axis=-1) > 40)


def make_viewport(qtbot, **kw) -> SkeletonViewport:
    view = SkeletonViewport(**kw)
    qtbot.addWidget(view)
    view.resize(*SIZE)
    view.show()
    qtbot.waitExposed(view)
    return view


def pixel(image, xy) -> np.ndarray:
    x, y = np.floor(xy).astype(int)
    return image[y, x]


def send_drag(view, button, start, end) -> None:
    """Press, move with the button held, release: as a user's drag delivers them (to the
    viewport's native window, which receives the user's input)."""
    for kind, pos, buttons in (
        (QEvent.Type.MouseButtonPress, start, button),
        (QEvent.Type.MouseMove, end, button),
        (QEvent.Type.MouseButtonRelease, end, Qt.MouseButton.NoButton),
    ):
        p = QPointF(*pos)
        event = QMouseEvent(kind, p, view.mapToGlobal(p), button, buttons, Qt.KeyboardModifier.NoModifier)
        QApplication.sendEvent(view.surface, event)


def test_configure_gl_asks_for_core_33_with_depth_and_no_msaa():
    fmt = QSurfaceFormat.defaultFormat()
    assert (fmt.majorVersion(), fmt.minorVersion()) == (3, 3)
    assert fmt.profile() == QSurfaceFormat.OpenGLContextProfile.CoreProfile
    assert fmt.depthBufferSize() >= 24 and fmt.samples() <= 0


def test_viewport_draws_the_clip_in_its_colour(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.b)
    image = view.grab_array()
    assert view.error is None
    assert image.shape == (SIZE[1], SIZE[0], 3)
    spine = view.camera.project(0.5 * (clip[0, 0] + clip[0, 1]), SIZE)
    assert looks_like(pixel(image, spine), PALETTE.b)
    np.testing.assert_allclose(image[2, SIZE[0] // 2], BACKGROUND, atol=1)  # sky at the top
    assert colour_mask(image, PALETTE.b).sum() > 100


def test_set_frame_changes_the_image(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)
    first = view.grab_array()
    view.set_frame(7)  # the right arm at its highest
    assert view.frame == 7
    later = view.grab_array()
    assert not np.array_equal(first, later)
    arm = view.camera.project(0.5 * (clip[7, 1] + clip[7, 3]), SIZE)
    assert looks_like(pixel(later, arm), PALETTE.a)
    view.set_frame(10_000)  # clamped to the last frame, no error
    assert view.grab_array().shape == first.shape


def test_follow_keeps_the_walker_in_place(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)
    view.set_follow(True)
    view.fit()
    start = colour_mask(view.grab_array(), PALETTE.a)
    view.set_frame(29)  # 3 m further on
    end = colour_mask(view.grab_array(), PALETTE.a)
    assert (start & end).sum() > 0.5 * start.sum()
    view.set_follow(False)
    view.set_frame(0)
    back = colour_mask(view.grab_array(), PALETTE.a)
    assert (back & end).sum() < 0.5 * end.sum()  # the camera stayed; the walker jumped back


def test_mouse_orbit_pan_zoom_and_fit(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)
    before = view.grab_array()
    yaw = view.camera.yaw
    send_drag(view, Qt.MouseButton.LeftButton, (100, 90), (160, 90))
    assert view.camera.yaw == pytest.approx((yaw - 60 * 0.4) % 360)
    orbited = view.grab_array()
    assert not np.array_equal(before, orbited)
    target = view.camera.target.copy()
    send_drag(view, Qt.MouseButton.RightButton, (100, 90), (100, 130))
    assert not np.allclose(view.camera.target, target)
    distance = view.camera.distance
    wheel = QWheelEvent(
        QPointF(120, 90),
        QPointF(view.mapToGlobal(QPoint(120, 90))),
        QPoint(0, 0),
        QPoint(0, 120),
        Qt.MouseButton.NoButton,
        Qt.KeyboardModifier.NoModifier,
        Qt.ScrollPhase.NoScrollPhase,
        False,
    )
    QApplication.sendEvent(view.surface, wheel)
    assert view.camera.distance < distance
    event = QMouseEvent(
        QEvent.Type.MouseButtonDblClick,
        QPointF(50, 50),
        view.mapToGlobal(QPointF(50, 50)),
        Qt.MouseButton.LeftButton,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    QApplication.sendEvent(view.surface, event)
    every_point = view.camera.project(clip.reshape(-1, 3), SIZE)
    assert np.all((every_point >= 0) & (every_point <= SIZE))


def test_ghost_is_drawn_behind(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.result)
    alone = view.grab_array()
    view.set_ghost(clip + [80.0, 0, 0], PALETTE.ghost)
    both = view.grab_array()
    ghost_spine = view.camera.project(0.5 * (clip[0, 0] + clip[0, 1]) + [80, 0, 0], SIZE)
    assert np.linalg.norm(pixel(both, ghost_spine).astype(float) - pixel(alone, ghost_spine)) > 8
    view.set_ghost(None)
    np.testing.assert_array_equal(view.grab_array(), alone)


def test_title_overlay(qtbot):
    view = make_viewport(qtbot, title="component 3")
    image = view.grab_array()
    corner = image[4:24, 4:90].astype(float)
    assert corner.max() > 180  # light text on the dark background
    assert image[60:, :].astype(float).max() < 120  # nothing else bright in an empty view


def test_moving_into_another_window_keeps_drawing(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)
    view.set_frame(5)
    view.grab_array()
    window = QWidget()
    qtbot.addWidget(window)
    QVBoxLayout(window).addWidget(view)  # a new top-level window (a floated dock is one)
    window.resize(*SIZE)
    window.show()
    qtbot.waitExposed(window)
    image = view.grab_array()
    assert view.error is None and view.frame == 5
    assert colour_mask(image, PALETTE.a).sum() > 50


def test_gpu_objects_are_freed_with_the_context(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)
    view.set_ghost(clip)
    view.grab_array()
    renderer, ctx = view.renderer, view._ctx
    assert renderer._gpu and all(sk.gpu for sk in renderer._skeletons.values())
    view.context().aboutToBeDestroyed.emit()  # what Qt sends before the context goes
    assert view._ctx is None and not renderer._gpu
    assert not any(sk.gpu for sk in renderer._skeletons.values())
    assert ctx.extra.get("stylecomp.render.programs") is None
    view.update()  # a later paint on a new context would rebuild; nothing crashes meanwhile


def test_no_usable_gl_shows_what_is_missing(qtbot):
    class Demanding(SkeletonViewport):
        required_gl = (9, 9)

    view = Demanding()
    qtbot.addWidget(view)
    with qtbot.waitSignal(view.gl_failed, timeout=5000) as blocker:
        view.resize(*SIZE)
        view.show()
        qtbot.waitExposed(view)
    message = blocker.args[0]
    assert message.startswith("OpenGL 9.9 is required; this system offers OpenGL ")
    assert view.error == message and view.renderer is None
    assert view._message.isVisible() and "OpenGL 9.9 is required" in view._message.text()
    clip, parents = walk()
    view.set_skeleton(parents)
    view.set_clip(clip)  # data still accepted; painting stays a no-op
    view.set_frame(3)
    view.repaint()


def test_unchanged_updates_schedule_no_repaint(qtbot):
    """Repeated settings (every tile gets them on every frame) must not cost a repaint."""
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)
    ghost = clip + [80.0, 0, 0]
    view.set_ghost(ghost)
    view.set_follow(True)
    view.set_frame(3)
    view.grab_array()
    qtbot.wait(50)
    painted = []
    original = view.paintGL
    view.paintGL = lambda: (painted.append(1), original())
    target = view.camera.target.copy()
    view.set_frame(3)
    view.set_skeleton(parents.copy())
    view.set_ghost(ghost)
    view.set_follow(True)  # already following: the camera stays where it is
    qtbot.wait(100)
    assert painted == []
    np.testing.assert_array_equal(view.camera.target, target)
    view.set_frame(4)
    qtbot.waitUntil(lambda: len(painted) > 0, timeout=2000)


def test_refits_to_its_real_shape_until_the_user_moves_the_camera(qtbot):
    clip, parents = walk()
    view = SkeletonViewport()
    qtbot.addWidget(view)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)  # fitted before the layout has sized it
    view.resize(120, 300)  # a tall, narrow tile
    view.show()
    qtbot.waitExposed(view)
    every_point = view.camera.project(clip.reshape(-1, 3), (120, 300))
    assert np.all((every_point >= 0) & (every_point <= (120, 300)))
    distance = view.camera.distance
    send_drag(view, Qt.MouseButton.LeftButton, (60, 150), (80, 150))
    view.resize(300, 120)
    qtbot.wait(20)
    assert view.camera.distance == distance  # the user's view is kept


def test_one_view_repaints_alone_and_swaps_its_window(qtbot):
    """A frame step of one view draws that view only: no other view (or window) repaints."""
    clip, parents = walk()
    window = QWidget()
    qtbot.addWidget(window)
    layout = QVBoxLayout(window)
    views = [SkeletonViewport(window) for _ in range(2)]
    for view in views:
        layout.addWidget(view)
        view.set_skeleton(parents)
        view.set_clip(clip, PALETTE.a)
    window.resize(240, 360)
    window.show()
    qtbot.waitExposed(window)
    qtbot.waitUntil(lambda: all(v.renderer is not None for v in views), timeout=3000)
    qtbot.wait(50)
    painted = {0: 0, 1: 0}
    for i, view in enumerate(views):
        original = view.paintGL
        view.paintGL = lambda i=i, original=original: (painted.__setitem__(i, painted[i] + 1), original())
    with qtbot.waitSignal(views[1].frameSwapped, timeout=2000):
        views[1].set_frame(12)
    qtbot.wait(50)
    assert painted == {0: 0, 1: 1}


def test_a_pose_replaces_the_current_frame_until_the_next_clip(qtbot):
    clip, parents = walk()
    view = make_viewport(qtbot)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.a)
    view.set_frame(7)
    clip_image = view.grab_array()
    view.set_pose(clip[7] + [0.0, 0.0, 120.0])  # the same pose, 1.2 m further on
    assert view.has_pose() and not view.has_pose(8)
    moved = view.grab_array()
    assert not np.array_equal(moved, clip_image)
    shifted = view.camera.project(0.5 * (clip[7, 0] + clip[7, 1]) + [0, 0, 120.0], SIZE)
    assert looks_like(pixel(moved, shifted), PALETTE.a)
    view.set_frame(8)  # another frame shows the clip's own pose
    view.set_frame(7)
    assert view.has_pose()  # ... and coming back shows the pose again
    view.set_clip(clip, PALETTE.a)
    assert not view.has_pose()
    np.testing.assert_array_equal(view.grab_array(), clip_image)
    with pytest.raises(ValueError, match="pose must have shape"):
        view.set_pose(clip[7, :3])


def test_a_widgets_grab_shows_its_viewports(qtbot):
    """QWidget.grab leaves native windows empty; grab_with_views paints them in place."""
    clip, parents = walk()
    window = QWidget()
    qtbot.addWidget(window)
    layout = QVBoxLayout(window)
    layout.setContentsMargins(0, 0, 0, 0)
    layout.addWidget(QLabel("header", window))
    view = SkeletonViewport(window)
    layout.addWidget(view, 1)
    view.set_skeleton(parents)
    view.set_clip(clip, PALETTE.b)
    window.resize(*SIZE)
    window.show()
    qtbot.waitExposed(window)
    image = grab_with_views(window).toImage()
    rgb = np.array(
        [[image.pixelColor(x, y).getRgb()[:3] for x in range(0, SIZE[0], 2)] for y in range(0, SIZE[1], 2)],
        dtype=np.uint8,
    )
    assert colour_mask(rgb, PALETTE.b).sum() > 20
    top = view.mapTo(window, view.rect().topLeft()).y()
    assert top > 5  # the label above it kept its own pixels
