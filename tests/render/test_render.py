"""The Qt-free renderer on a standalone software GL context.

As moderngl's own ``tests/conftest.py``: one context for the session, its error flag
checked before and after every test. Images are probed at a few pixels whose place is known
from the camera's projection.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from stylecomp.core.errors import StylecompError
from stylecomp.render import (
    PALETTE,
    GLUnavailableError,
    OrbitCamera,
    SkeletonRenderer,
    auto_camera,
    contact_sheet,
    create_standalone_context,
    display_parents,
    export_animation,
    programs,
    render_frames,
    track_index,
)
from stylecomp.render.geometry import bone_pairs, cylinder_mesh, joint_instances, sphere_mesh
from stylecomp.render.offscreen import OffscreenTarget

SIZE = (160, 120)
BACKGROUND = np.round(np.array(PALETTE.background) * 255)


@pytest.fixture(scope="session")
def gl():
    try:
        ctx = create_standalone_context()
    except GLUnavailableError as exc:
        pytest.skip(f"no OpenGL 3.3 on this machine: {exc}")
    yield ctx
    ctx.release()


@pytest.fixture
def ctx(gl):
    with gl:  # current again, whatever context another test made since
        assert gl.error == "GL_NO_ERROR"
        yield gl
        assert gl.error == "GL_NO_ERROR"


def figure() -> tuple[np.ndarray, np.ndarray]:
    """A hand-checkable stick figure, 180 units tall, facing +z, in the x-y plane.

    0 pelvis (0, 90, 0) -> 1 neck (0, 150, 0) -> 2 head (0, 180, 0); arms 3 (-50, 150, 0),
    4 (50, 150, 0) from the neck; legs 5 (-20, 0, 0), 6 (20, 0, 0) from the pelvis.
    """
    pts = np.array(
        [[0, 90, 0], [0, 150, 0], [0, 180, 0], [-50, 150, 0], [50, 150, 0], [-20, 0, 0], [20, 0, 0]],
        dtype=np.float64,
    )
    parents = np.array([-1, 0, 1, 1, 1, 0, 0])
    return pts, parents


def front_camera(**kw) -> OrbitCamera:
    # yaw 0 puts the eye on +z looking at -z: the figure's x-y plane faces it squarely.
    return OrbitCamera(target=np.array([0.0, 90.0, 0.0]), distance=400.0, yaw=0.0, pitch=0.0, **kw)


def draw(ctx, renderer: SkeletonRenderer, camera: OrbitCamera, size=SIZE) -> np.ndarray:
    target = OffscreenTarget(ctx, size)
    try:
        renderer.draw(camera, size, target.framebuffer)
        return target.read()
    finally:
        target.release()


def pixel(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    x, y = np.floor(xy).astype(int)
    return image[y, x].astype(float)


def looks_like(rgb: np.ndarray, colour) -> bool:
    """Shading scales a colour and adds a little white; its direction in RGB survives."""
    c = np.asarray(colour, dtype=float)
    cos = rgb @ c / (np.linalg.norm(rgb) * np.linalg.norm(c) + 1e-9)
    return cos > 0.97 and np.linalg.norm(rgb - BACKGROUND) > 40


# ---------------------------------------------------------------------------- camera (no GL)
def test_projection_of_known_points():
    cam = OrbitCamera(target=np.zeros(3), distance=10.0, yaw=0.0, pitch=0.0, fov_y=90.0)
    size = (200, 100)
    # The target is the image centre; with a 90-degree vertical field, a point at the target's
    # depth one distance up is at the top edge, and (aspect 2) two distances right at the right edge.
    px = cam.project(np.array([[0, 0, 0], [0, 10, 0], [10, 0, 0], [-20, 0, 0]]), size)
    np.testing.assert_allclose(px, [[100, 50], [100, 0], [150, 50], [0, 50]], atol=1e-9)


def test_orbit_pan_zoom():
    cam = front_camera()
    eye0 = cam.eye()
    cam.orbit(90.0, 0.0)  # a quarter turn anticlockwise seen from above: the eye moves from +z to +x
    np.testing.assert_allclose(cam.eye(), cam.target + [400.0, 0.0, 0.0], atol=1e-9)
    cam.orbit(0.0, 500.0)
    assert cam.pitch == pytest.approx(89.0)  # clamped short of the pole
    cam = front_camera()
    before = cam.project(np.array([0.0, 90.0, 0.0]), SIZE)
    cam.pan(0.25, 0.0)  # drag right by a quarter of the height: the scene follows the mouse
    after = cam.project(np.array([0.0, 90.0, 0.0]), SIZE)
    assert after[0] - before[0] == pytest.approx(0.25 * SIZE[1], rel=1e-6)
    assert after[1] == pytest.approx(before[1])
    cam.zoom(0.5)
    assert cam.distance == pytest.approx(200.0)
    assert np.linalg.norm(cam.eye() - eye0) > 0
    with pytest.raises(ValueError):
        cam.zoom(0.0)


def test_fit_keeps_every_point_in_view():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(50, 3)) * [300, 40, 80] + [1000, 0, -200]
    for up in ("y", "z"):
        cam = OrbitCamera(up=up, yaw=70.0, pitch=30.0)
        cam.fit(pts, aspect=SIZE[0] / SIZE[1])
        px = cam.project(pts, SIZE)
        assert np.all((px >= 0) & (px <= SIZE)), up


def test_follow_tracks_the_ground_position_only():
    cam = front_camera()
    cam.set_follow(True, np.array([0.0, 90.0, 0.0]))
    root = np.array([0.0, 90.0, 0.0])
    cam.track(root)
    seen = cam.project(root, SIZE)
    walked = root + [130.0, 7.0, -260.0]  # forward and a little up (the hips bob)
    cam.track(walked)
    np.testing.assert_allclose(cam.target, [130.0, 90.0, -260.0])  # height unchanged
    assert cam.project(walked - [0, 7.0, 0], SIZE) == pytest.approx(seen)
    cam.follow = False
    cam.track(root)
    np.testing.assert_allclose(cam.target, [130.0, 90.0, -260.0])


def test_follow_z_up():
    cam = OrbitCamera(target=np.array([0.0, 0.0, 90.0]), up="z", pitch=10.0)
    cam.set_follow(True, np.array([0.0, 0.0, 90.0]))
    cam.track(np.array([50.0, -30.0, 95.0]))
    np.testing.assert_allclose(cam.target, [50.0, -30.0, 90.0])


# ---------------------------------------------------------------------------- geometry (no GL)
def test_meshes_face_outwards():
    for (verts, idx), radial in ((cylinder_mesh(8), True), (sphere_mesh(1), False)):
        tri = verts[idx.reshape(-1, 3), :3].astype(float)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        outward = tri.mean(axis=1)
        if radial:  # a cylinder along z faces away from its axis
            outward[:, 2] = 0.0
        assert np.all(np.einsum("ij,ij->i", normal, outward) > 0)
    assert len(sphere_mesh(1)[1]) == 80 * 3


def test_zero_length_bones_and_ground_nodes_are_not_drawn():
    pts, parents = figure()
    # A zero-length joint (CMU's LHipJoint: OFFSET 0 0 0) between the pelvis and a new hip.
    pts = np.vstack([pts, pts[0]])
    parents = np.append(parents, 0)
    pairs = bone_pairs(parents, pts)
    assert [7, 0] not in pairs.tolist() and len(pairs) == 6
    # A ground node: a still root at the origin above a walking pelvis.
    clip = np.stack([pts + [0, 0, 10.0 * f] for f in range(5)])
    ground = np.concatenate([np.zeros((5, 1, 3)), clip], axis=1)
    par = np.concatenate([[-1], parents + 1])
    par[1] = 0
    cut = display_parents(ground, par)
    assert cut[1] == -1 and np.array_equal(cut[2:], par[2:])
    assert track_index(ground, par) == 1
    drawn = joint_instances(cut, bone_pairs(cut, ground))
    assert 0 not in drawn[:, 0]
    # A still clip has no ground node to cut: a single pose cannot tell.
    assert display_parents(ground[:1], par)[1] == 0


# ---------------------------------------------------------------------------- rendering
def test_skeleton_pixels_are_bone_colour_and_the_rest_background(ctx):
    pts, parents = figure()
    renderer = SkeletonRenderer(ctx, floor=False)
    renderer.set_skeleton("clip", pts, parents, PALETTE.b)
    cam = front_camera()
    image = draw(ctx, renderer, cam)
    px = cam.project(pts, SIZE)
    for child, parent in ((1, 0), (3, 1), (4, 1), (5, 0), (6, 0), (2, 1)):
        mid = 0.5 * (px[child] + px[parent])
        assert looks_like(pixel(image, mid), PALETTE.b), (child, parent)
    # Between the legs, beside the head, and the corners: nothing but background.
    for xy in (0.5 * (px[5] + px[6]) + [0, -2], px[2] + [25, 0], (1, 1), (SIZE[0] - 2, SIZE[1] - 2)):
        np.testing.assert_allclose(pixel(image, np.array(xy)), BACKGROUND, atol=1)
    renderer.release()


def test_new_points_move_the_image_and_colour_changes(ctx):
    pts, parents = figure()
    renderer = SkeletonRenderer(ctx, floor=False)
    renderer.set_skeleton("clip", pts, parents, PALETTE.a)
    cam = front_camera()
    first = draw(ctx, renderer, cam)
    raised = pts.copy()
    raised[3] = [-50, 210, 0]  # the right arm goes up
    renderer.set_points("clip", raised)
    second = draw(ctx, renderer, cam)
    up_arm = cam.project(0.5 * (raised[3] + raised[1]), SIZE)
    old_arm = cam.project(0.5 * (pts[3] + pts[1]) + [-10, 0, 0], SIZE)
    assert looks_like(pixel(second, up_arm), PALETTE.a) and not looks_like(pixel(first, up_arm), PALETTE.a)
    assert looks_like(pixel(first, old_arm), PALETTE.a) and not looks_like(pixel(second, old_arm), PALETTE.a)
    renderer.set_colour("clip", PALETTE.result)
    third = draw(ctx, renderer, cam)
    assert looks_like(pixel(third, up_arm), PALETTE.result)
    renderer.release()


def test_ghost_is_translucent_behind_and_without_shadow(ctx):
    pts, parents = figure()
    renderer = SkeletonRenderer(ctx, floor=False)
    renderer.set_skeleton("ghost", pts + [60, 0, 0], parents, PALETTE.ghost, ghost=True)
    renderer.set_skeleton("clip", pts, parents, PALETTE.result)
    cam = front_camera()
    image = draw(ctx, renderer, cam)
    ghost_spine = pixel(image, cam.project(np.array([60.0, 120.0, 0.0]), SIZE))
    solid_spine = pixel(image, cam.project(np.array([0.0, 120.0, 0.0]), SIZE))
    assert looks_like(solid_spine, PALETTE.result)
    # Blended 35 % over the background: between the two, nearer the background.
    lit = np.array(PALETTE.ghost) * 255
    assert (
        np.all(ghost_spine > BACKGROUND + 5)
        and np.linalg.norm(ghost_spine - BACKGROUND) < np.linalg.norm(lit - BACKGROUND) * 0.6
    )
    renderer.release()


def test_floor_grid_and_shadow(ctx):
    pts, parents = figure()
    renderer = SkeletonRenderer(ctx)
    renderer.set_skeleton("clip", pts, parents, PALETTE.a)
    renderer.set_floor(height=0.0, cell=50.0)
    cam = OrbitCamera(target=np.array([0.0, 60.0, 0.0]), distance=420.0, yaw=0.0, pitch=35.0)
    image = draw(ctx, renderer, cam, size=(240, 180))
    sky = pixel(image, np.array([120, 3]))
    np.testing.assert_allclose(sky, BACKGROUND, atol=1)  # above the faded floor
    floor_colour = np.array(PALETTE.floor) * 255
    # A floor point away from lines and shadow, near the centre where the floor is opaque.
    open_floor = pixel(image, cam.project(np.array([-125.0, 0.0, 125.0]), (240, 180)))
    assert np.linalg.norm(open_floor - floor_colour) < 12
    # A grid line, where x = 100 crosses the floor in front of the figure.
    line = pixel(image, cam.project(np.array([100.0, 0.0, 75.0]), (240, 180)))
    assert line.mean() > open_floor.mean() + 6
    # The shadow falls away from the light (which comes from -x, +z): behind-right of the feet.
    from stylecomp.render.renderer import _light

    light = _light("y")
    head_shadow = pts[2] - (pts[2][1] / light[1]) * light
    shadow = pixel(image, cam.project(head_shadow, (240, 180)))
    assert shadow.mean() < open_floor.mean() - 10
    renderer.release()


def test_z_up_scene(ctx):
    pts, parents = figure()
    zup = pts[:, [0, 2, 1]] * [1, -1, 1]  # y up -> z up, keeping the frame right-handed
    renderer = SkeletonRenderer(ctx, up="z", floor=False)
    renderer.set_skeleton("clip", zup, parents, PALETTE.a)
    cam = OrbitCamera(target=np.array([0.0, 0.0, 90.0]), distance=400.0, yaw=0.0, pitch=0.0, up="z")
    image = draw(ctx, renderer, cam)
    px = cam.project(zup, SIZE)
    assert px[2][1] < px[0][1]  # the head is above the pelvis on screen
    assert looks_like(pixel(image, 0.5 * (px[1] + px[0])), PALETTE.a)
    with pytest.raises(ValueError):
        renderer.draw(front_camera(), SIZE)  # a y-up camera on a z-up renderer


def test_programs_are_cached_per_context_and_release_is_reversible(ctx):
    assert programs(ctx) is programs(ctx)
    pts, parents = figure()
    renderer = SkeletonRenderer(ctx, floor=False)
    renderer.set_skeleton("clip", pts, parents, PALETTE.a)
    cam = front_camera()
    first = draw(ctx, renderer, cam)
    renderer.release()
    again = draw(ctx, renderer, cam)  # data kept, GPU objects recreated
    np.testing.assert_array_equal(first, again)
    renderer.remove("clip")
    empty = draw(ctx, renderer, cam)
    np.testing.assert_allclose(empty.reshape(-1, 3).max(axis=0), BACKGROUND, atol=1)
    renderer.release()


def test_label_is_drawn_top_left(ctx):
    renderer = SkeletonRenderer(ctx, floor=False)
    label = np.zeros((10, 30, 4), dtype=np.uint8)
    label[...] = (255, 255, 255, 255)
    renderer.set_label(label)
    image = draw(ctx, renderer, front_camera())
    assert np.all(image[6:16, 6:36] == 255)
    assert np.all(image[20:, :] == BACKGROUND)
    renderer.release()


def test_render_frames_auto_camera_follows_a_walk(ctx):
    pts, parents = figure()
    clip = np.stack([pts + [0, 0, 15.0 * f] for f in range(40)])  # 6 m along +z
    cam = auto_camera(clip, parents, SIZE[0] / SIZE[1])
    assert cam.follow
    frames = render_frames(clip, parents, SIZE, frames=[0, 39], ctx=ctx)
    assert len(frames) == 2 and frames[0].shape == (SIZE[1], SIZE[0], 3)

    # The figure stays in the same place on screen, the floor under it moves.
    def figure_mask(img):
        return np.array([[looks_like(p, PALETTE.a) for p in row] for row in img[::2, ::2].astype(float)])

    a, b = figure_mask(frames[0]), figure_mask(frames[1])
    assert a.sum() > 20 and (a & b).sum() > 0.7 * a.sum()
    assert not np.array_equal(frames[0], frames[1])


def test_gif_export_writes_a_multiframe_gif(tmp_path, ctx):
    from PIL import Image

    pts, parents = figure()
    clip = np.stack([pts + [0, 5.0 * np.sin(f / 3), 0] for f in range(12)])
    clip[:, 3, 1] += np.linspace(0, 60, 12)  # the arm rises
    out = export_animation(clip, parents, tmp_path / "wave.gif", fps=20, size=(96, 72), ctx=ctx)
    with Image.open(out) as gif:
        assert gif.format == "GIF" and gif.size == (96, 72)
        assert gif.n_frames == 12
        assert gif.info["duration"] == 50 and gif.info.get("loop") == 0  # 20 fps
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"))
        gif.seek(11)
        last = np.asarray(gif.convert("RGB"))
    assert not np.array_equal(first, last)
    # A 120 fps capture becomes a 40 fps GIF of the same duration: every third frame.
    fast = np.stack([pts] * 120)
    fast[:, 3, 1] += np.linspace(0, 120, 120)
    out = export_animation(fast, parents, tmp_path / "fast.gif", fps=120, size=(96, 72), ctx=ctx)
    with Image.open(out) as gif:
        durations = []
        for k in range(gif.n_frames):
            gif.seek(k)
            durations.append(gif.info["duration"])
    # Pillow merges a frame identical to the one before into it, adding up the delays.
    assert sum(durations) == 1000 and 20 <= len(durations) <= 40 and min(durations) >= 20


def test_gif_delays_keep_real_time():
    from stylecomp.render.offscreen import gif_delays

    delays = gif_delays(30, 30.0)
    assert sum(delays) == 1000 and set(delays) == {30, 40}
    assert gif_delays(4, 20.0) == [50, 50, 50, 50]


def test_export_rejects_bad_requests(tmp_path, monkeypatch, ctx):
    pts, parents = figure()
    with pytest.raises(StylecompError, match="unsupported animation format"):
        export_animation(pts[None], parents, tmp_path / "x.avi", fps=30, ctx=ctx)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if not installed
    with pytest.raises(StylecompError, match="imageio-ffmpeg"):
        export_animation(pts[None], parents, tmp_path / "x.mp4", fps=30, ctx=ctx)
    with pytest.raises(StylecompError, match="parents"):
        render_frames(pts[None], parents[:-1], ctx=ctx)


def test_contact_sheet_rows(tmp_path):
    from PIL import Image

    pts, parents = figure()
    a = np.stack([pts] * 10)
    b = np.stack([pts + [0, 0, 20.0 * f] for f in range(25)])
    try:
        sheet = contact_sheet(
            [("walk", a), ("sneak", b)], parents, tmp_path / "sheet.png", frames=4, size=(80, 96)
        )
    except GLUnavailableError as exc:
        pytest.skip(str(exc))
    with Image.open(tmp_path / "sheet.png") as png:
        assert png.size == (4 * 80, 2 * (96 + 20))
        np.testing.assert_array_equal(np.asarray(png.convert("RGB")), sheet)
    row_a = sheet[20 : 20 + 96].reshape(-1, 3).astype(float)
    row_b = sheet[2 * 20 + 96 :].reshape(-1, 3).astype(float)
    # Each row in its own palette colour (A, then B), and the label strip has text in it.
    assert any(looks_like(p, PALETTE.a) for p in row_a[::7]) and not any(
        looks_like(p, PALETTE.b) for p in row_a[::7]
    )
    assert any(looks_like(p, PALETTE.b) for p in row_b[::7])
    assert sheet[:20].max() > 200


def test_bandai_ground_root_is_not_drawn(ctx, mocap_dir):
    from stylecomp.core.kinematics import point_parents, world_positions
    from stylecomp.io.bvh import load_motion

    motion = load_motion(mocap_dir / "bandai1_walk_normal_001.bvh")
    pts = world_positions(motion, end_sites=True)
    parents = point_parents(motion.skeleton)
    hips = motion.skeleton.index("Hips")
    assert track_index(pts, parents) == hips
    last = len(pts) - 1
    size = (400, 300)
    cam = OrbitCamera(yaw=90.0, pitch=10.0)  # from the side: the stick would cross the view
    cam.fit(np.stack([pts[last], np.zeros_like(pts[last])]), size[0] / size[1])
    renderer = SkeletonRenderer(ctx, floor=False)
    renderer.set_skeleton("clip", pts[last], parents, PALETTE.a, clip=pts)
    image = draw(ctx, renderer, cam, size)
    spine = motion.skeleton.index("Spine")
    assert looks_like(pixel(image, cam.project(0.5 * (pts[last, hips] + pts[last, spine]), size)), PALETTE.a)
    # Halfway from the static root at the origin to the walked-away hips: empty space.
    np.testing.assert_allclose(pixel(image, cam.project(0.5 * pts[last, hips], size)), BACKGROUND, atol=1)
    renderer.release()
