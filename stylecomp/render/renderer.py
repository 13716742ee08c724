"""The skeleton renderer: points in, shaded skeletons on a floor out, on a moderngl context.

The caller owns the context (a Qt widget's, or a standalone one from
:mod:`stylecomp.render.offscreen`); the renderer only creates objects in it. Setting data is
cheap and does no GL work: arrays are copied into float32 buffers and marked dirty, and
:meth:`SkeletonRenderer.draw` uploads what changed (pyqtgraph's ``GLLinePlotItem`` does the
same), so a slider burst or a seek costs nothing until the next paint.

Drawing order: floor (opaque, coloured per vertex, fading into the background), grid lines
(aliased, low contrast), planar shadows (opaque, so overlapping shadows never double up), skeletons
(depth tested), translucent ghosts (bones only), then the label; only the skeletons use the
depth buffer.
No multisampling: under software GL it costs several times the frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from . import geometry
from .camera import OrbitCamera, UpAxis, ground_basis
from .palette import PALETTE, Palette, as_rgba
from .shaders import PROGRAMS, SCENE_BLOCK, SCENE_LAYOUT

# Programs live per context, never on the class: a Qt widget re-parented into a floating
# dock gets a new context, and a program from the old one would be invalid there (pyqtgraph
# issues #2618 and #3455). They are kept in the context's own ``extra`` slot, so they go
# when the context goes.
_CACHE_KEY = "stylecomp.render.programs"

SCENE_BINDING = 0
GHOST_ALPHA = 0.35
SHADOW_STRENGTH = 0.45
# Towards the light: high and a little to the front-left, so shadows fall back and right.
LIGHT_DIRECTION = np.array([-0.35, 1.0, 0.55])


def _context_store(ctx: moderngl.Context) -> dict:
    if ctx.extra is None:
        ctx.extra = {}
    if not isinstance(ctx.extra, dict):
        raise TypeError("the moderngl context's 'extra' slot is in use by something else")
    return ctx.extra


def programs(ctx: moderngl.Context) -> dict[str, moderngl.Program]:
    """The renderer's compiled programs for ``ctx``, compiled on first use.

    Each program's ``Scene`` uniform block reads binding point :data:`SCENE_BINDING`.
    """
    store = _context_store(ctx)
    cache = store.get(_CACHE_KEY)
    if cache is None:
        cache = {}
        for name, (vs, fs) in PROGRAMS.items():
            prog = ctx.program(vertex_shader=vs, fragment_shader=fs)
            block = prog.get(SCENE_BLOCK, None)
            if block is not None:
                block.binding = SCENE_BINDING
            cache[name] = prog
        store[_CACHE_KEY] = cache
    return cache


def release_programs(ctx: moderngl.Context) -> None:
    """Free the programs compiled for ``ctx`` (call while it is current, before it goes)."""
    cache = _context_store(ctx).pop(_CACHE_KEY, None)
    for prog in (cache or {}).values():
        prog.release()


def _set_uniform(prog: moderngl.Program, name: str, value) -> None:
    """Set a uniform if the linker kept it (GLSL drops unused ones, moderngl then raises)."""
    member = prog.get(name, None)
    if member is None:
        return
    if isinstance(value, bytes):
        member.write(value)
    else:
        member.value = value


def _scene_offsets() -> dict[str, slice]:
    offsets, at = {}, 0
    for name, count in SCENE_LAYOUT:
        offsets[name] = slice(at, at + count)
        at += count
    return offsets


_SCENE_SLICES = _scene_offsets()
_SCENE_FLOATS = sum(count for _, count in SCENE_LAYOUT)


def _light(up: UpAxis) -> np.ndarray:
    """The light direction in world axes: ``LIGHT_DIRECTION`` is given Y-up."""
    g1, upv, g2 = ground_basis(up)
    d = LIGHT_DIRECTION[0] * g1 + LIGHT_DIRECTION[1] * upv + LIGHT_DIRECTION[2] * g2
    return d / np.linalg.norm(d)


@dataclass(eq=False)
class _Skeleton:
    """One skeleton's data (CPU) and GPU objects (created lazily in ``draw``)."""

    points: np.ndarray  # (P, 3) float32, the current frame
    pairs: np.ndarray  # (B, 2) int32 (child, parent)
    joints: np.ndarray  # (N,) structured: index int32, scale float32
    colour: tuple[float, float, float, float]
    radius: float
    ghost: bool
    tints: np.ndarray  # (P, 3) float32: every point's colour
    custom_tints: bool = False  # False: every point has ``colour``
    dirty_points: bool = True
    dirty_tints: bool = True
    dirty_topology: bool = True
    gpu: dict = field(default_factory=dict)

    def release(self) -> None:
        for obj in self.gpu.values():
            obj.release()
        self.gpu.clear()
        self.dirty_points = self.dirty_topology = self.dirty_tints = True


def _tints(count: int, colour, tints) -> np.ndarray:
    if tints is None:
        return np.tile(np.asarray(colour[:3], dtype=np.float32), (count, 1))
    out = np.array(tints, dtype=np.float32, copy=True, order="C")
    if out.shape != (count, 3):
        raise ValueError(f"tints must have shape ({count}, 3), got {out.shape}")
    return np.clip(out, 0.0, 1.0)


class SkeletonRenderer:
    """Draws skeletons as shaded bones and joints on a fading ground grid.

    Parameters
    ----------
    ctx : moderngl.Context
        The context to draw with; it must be current whenever :meth:`draw` or
        :meth:`release` runs. Nothing GL happens in the constructor.
    up : {"y", "z"}
        The world's up axis (the floor is perpendicular to it).
    palette : Palette
        Scene colours (background, floor, grid).
    floor, shadows : bool
        Draw the ground grid, and the skeletons' planar shadows on it.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        up: UpAxis = "y",
        palette: Palette = PALETTE,
        floor: bool = True,
        shadows: bool = True,
    ) -> None:
        ground_basis(up)
        self.ctx = ctx
        self.up: UpAxis = up
        self.palette = palette
        self.floor = floor
        self.shadows = shadows
        self.floor_height = 0.0
        self.floor_cell: float | None = None
        self._skeletons: dict[str, _Skeleton] = {}
        self._scene = np.zeros(_SCENE_FLOATS, dtype=np.float32)
        self._scene_constant: Palette | None = None  # the palette the block's colours are from
        self._trash: list = []
        self._label: np.ndarray | None = None
        self._label_dirty = False
        self._gpu: dict = {}

    # ----------------------------------------------------------------- data (no GL)
    def set_skeleton(
        self,
        key: str,
        points: np.ndarray,
        parents: np.ndarray,
        colour,
        *,
        ghost: bool = False,
        radius: float | None = None,
        clip: np.ndarray | None = None,
        tints: np.ndarray | None = None,
        joint_scales: np.ndarray | None = None,
    ) -> None:
        """Add or replace a skeleton.

        Parameters
        ----------
        key : str
            Name of the skeleton in this renderer (e.g. ``"clip"``, ``"ghost"``).
        points : ndarray of shape (P, 3)
            Its pose now: joints and End Sites, world coordinates (scene units).
        parents : ndarray of int, shape (P,)
            Parent point of every point, ``-1`` for none. Bones of zero length are skipped.
        colour : (r, g, b) or (r, g, b, a) floats in [0, 1], or ``"#rrggbb"``
        ghost : bool
            Draw translucent, after the solid skeletons and without a shadow.
        radius : float, optional
            Bone radius in scene units; by default from the skeleton's size.
        clip : ndarray of shape (F, P, 3), optional
            The whole clip these points come from: finds the bones that are zero-length on
            every frame and the ground node link to cut (see
            :func:`stylecomp.render.geometry.display_parents`), and sizes the bones for the
            clip rather than for one pose.
        tints : ndarray of shape (P, 3), optional
            A colour per point (RGB floats); a bone takes its child point's. By default
            every point has ``colour``.
        joint_scales : ndarray of shape (P,), optional
            Multiplies each point's joint sphere (1 = as usual).
        """
        pts = self._as_points(points)
        whole = pts if clip is None else clip
        if np.shape(whole)[-2] != len(pts):
            raise ValueError(f"clip has {np.shape(whole)[-2]} points per frame, points has {len(pts)}")
        topo = geometry.analyse(whole, parents)
        joints = np.zeros(len(topo.joints), dtype=[("index", "i4"), ("scale", "f4")])
        joints["index"], joints["scale"] = topo.joints[:, 0], topo.joints[:, 1]
        if joint_scales is not None:
            scales = np.asarray(joint_scales, dtype=np.float32).reshape(-1)
            if len(scales) != len(pts):
                raise ValueError(f"joint_scales has {len(scales)} entries for {len(pts)} points")
            joints["scale"] *= scales[joints["index"]]
        rgba = as_rgba(colour, GHOST_ALPHA if ghost else 1.0)
        new = _Skeleton(
            points=pts,
            pairs=topo.pairs,
            joints=joints,
            colour=rgba,
            radius=float(radius) if radius is not None else geometry.RADIUS_PER_SIZE * topo.size,
            ghost=ghost,
            tints=_tints(len(pts), rgba, tints),
            custom_tints=tints is not None,
        )
        old = self._skeletons.get(key)
        if old is not None and _same_topology(old, new):
            new.gpu, new.dirty_topology = old.gpu, old.dirty_topology  # reuse the buffers
            if not new.dirty_topology and np.array_equal(old.tints, new.tints):
                new.dirty_tints = old.dirty_tints  # a new result of the same look: no upload
        elif old is not None:
            self._discard(old)
        self._skeletons[key] = new

    def set_points(self, key: str, points: np.ndarray) -> None:
        """Move skeleton ``key`` to a new pose ``(P, 3)``: a copy and a flag, no GL work."""
        sk = self._skeletons[key]
        if np.shape(points) != sk.points.shape:
            raise ValueError(f"skeleton {key!r} has {len(sk.points)} points, got shape {np.shape(points)}")
        np.copyto(sk.points, points, casting="unsafe")
        sk.dirty_points = True

    def set_colour(self, key: str, colour) -> None:
        """Recolour skeleton ``key``."""
        sk = self._skeletons[key]
        sk.colour = as_rgba(colour, GHOST_ALPHA if sk.ghost else 1.0)
        if not sk.custom_tints:
            sk.tints = _tints(len(sk.points), sk.colour, None)
            sk.dirty_tints = True

    def set_tints(self, key: str, tints: np.ndarray | None) -> None:
        """Give skeleton ``key``'s points their own colours ``(P, 3)``, or None for its colour."""
        sk = self._skeletons[key]
        sk.tints = _tints(len(sk.points), sk.colour, tints)
        sk.custom_tints = tints is not None
        sk.dirty_tints = True

    def remove(self, key: str) -> None:
        """Forget skeleton ``key``; its GPU objects go at the next draw or release."""
        sk = self._skeletons.pop(key, None)
        if sk is not None:
            self._discard(sk)

    def _discard(self, sk: _Skeleton) -> None:
        # GL objects can only be freed with the context current, which it need not be now.
        self._trash.extend(sk.gpu.values())
        sk.gpu = {}
        sk.dirty_topology = True

    def keys(self) -> list[str]:
        return list(self._skeletons)

    def clear(self) -> None:
        for key in list(self._skeletons):
            self.remove(key)

    def set_floor(self, height: float | None = None, cell: float | None = None) -> None:
        """Floor height along the up axis and grid cell size (scene units; None = automatic)."""
        if height is not None:
            self.floor_height = float(height)
        self.floor_cell = None if cell is None else float(cell)

    def set_label(self, image: np.ndarray | None) -> None:
        """An RGBA image ``(h, w, 4)`` uint8 drawn at the top-left corner (a title), or None."""
        if image is not None:
            image = np.ascontiguousarray(image, dtype=np.uint8)
            if image.ndim != 3 or image.shape[2] != 4:
                raise ValueError(f"label must be an (h, w, 4) RGBA image, got shape {image.shape}")
        self._label = image
        self._label_dirty = True

    @staticmethod
    def _as_points(points: np.ndarray) -> np.ndarray:
        pts = np.array(points, dtype=np.float32, copy=True, order="C")
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (P, 3), got {pts.shape}")
        return pts

    # ----------------------------------------------------------------- drawing
    def draw(
        self, camera: OrbitCamera, size: tuple[int, int], framebuffer: moderngl.Framebuffer | None = None
    ) -> None:
        """Clear and draw the scene into ``framebuffer`` (the context's current one if None).

        Parameters
        ----------
        camera : OrbitCamera
        size : (int, int)
            Width and height of the drawing area in device pixels.
        framebuffer : moderngl.Framebuffer, optional
            In a Qt widget: ``ctx.detect_framebuffer(widget.defaultFramebufferObject())``.
        """
        if camera.up != self.up:
            raise ValueError(f"camera is {camera.up}-up but the renderer is {self.up}-up")
        w, h = max(int(size[0]), 1), max(int(size[1]), 1)
        ctx = self.ctx
        fb = framebuffer if framebuffer is not None else ctx.fbo
        fb.use()
        ctx.viewport = (0, 0, w, h)
        bg = self.palette.background
        fb.clear(bg[0], bg[1], bg[2], 1.0, depth=1.0, viewport=(0, 0, w, h))
        self._empty_trash()
        progs = programs(ctx)
        self._ensure_static(progs)
        self._gpu["scene"].write(self._scene_block(camera, (w, h)))
        self._gpu["scene"].bind_to_uniform_block(SCENE_BINDING)
        for sk in self._skeletons.values():
            self._upload(sk, progs)
        solid = [s for s in self._skeletons.values() if not s.ghost]
        if self.floor:
            self._draw_floor(solid)
        self._draw_skeletons(solid, [s for s in self._skeletons.values() if s.ghost])
        self._draw_label(progs, (w, h))

    def _draw_floor(self, casters: list[_Skeleton]) -> None:
        ctx = self.ctx
        ctx.enable_only(moderngl.NOTHING)
        self._gpu["floor_vao"].render(moderngl.TRIANGLES)
        # Plain one-pixel lines, low in contrast so their stairs do not show:
        # GL_LINE_SMOOTH cost five times as much under llvmpipe (docs/performance.md).
        self._gpu["grid_vao"].render(moderngl.LINES)
        if self.shadows:
            ctx.enable_only(moderngl.CULL_FACE)
            for sk in casters:
                self._render(sk, "shadow")

    def _draw_skeletons(self, solid: list[_Skeleton], ghosts: list[_Skeleton]) -> None:
        ctx = self.ctx
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        for sk in solid:
            self._render(sk, "lit")
        if ghosts:
            ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
            ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
            for sk in ghosts:
                self._render(sk, "lit")

    def _scene_block(self, camera: OrbitCamera, size: tuple[int, int]) -> bytes:
        """The ``Scene`` uniform block for this draw (see :data:`SCENE_LAYOUT`).

        The constant part (axes, light, colours) is written once; a draw fills in the camera
        and the floor's placement only (this runs per viewport per frame).
        """
        g1, upv, g2 = ground_basis(self.up)
        block, put = self._scene, _SCENE_SLICES
        if self._scene_constant is not self.palette:  # first draw, or a new palette
            block[put["u_light"]] = _light(self.up)
            block[put["u_g1"]], block[put["u_g2"]], block[put["u_up"]] = g1, g2, upv
            block[put["u_shadow_strength"]] = SHADOW_STRENGTH
            block[put["u_taper"]] = geometry.BONE_TAPER
            block[put["u_background"]] = self.palette.background
            block[put["u_floor_colour"]] = self.palette.floor
            block[put["u_grid_colour"]] = self.palette.grid
            self._scene_constant = self.palette
        target = camera.target
        centre = np.array([target @ g1, target @ g2])
        scale = self._scene_size()
        extent = max(3.0 * scale, 0.8 * camera.distance)
        cell = _grid_cell(self.floor_cell or _nice_cell(scale), extent)
        eye = camera.eye()
        block[put["u_view_proj"]] = camera.view_projection(size[0] / size[1], eye).T.ravel()
        block[put["u_eye"]] = eye
        block[put["u_floor_height"]] = self.floor_height
        block[put["u_floor_extent"]] = extent
        block[put["u_cell"]] = cell
        block[put["u_floor_centre"]] = centre
        block[put["u_grid_origin"]] = np.round(centre / cell) * cell
        return block.tobytes()

    def _scene_size(self) -> float:
        radii = [s.radius for s in self._skeletons.values()]
        return max(radii) / geometry.RADIUS_PER_SIZE if radii else 100.0

    def _ensure_static(self, progs: dict[str, moderngl.Program]) -> None:
        """Meshes shared by every skeleton of this renderer, created on the first draw."""
        if self._gpu:
            return
        ctx = self.ctx
        cyl_v, cyl_i = geometry.cylinder_mesh()
        sph_v, sph_i = geometry.sphere_mesh(1)
        # A shadow is a dark blot: an icosahedron's (12 vertices, not 42) is round enough,
        # and llvmpipe shades vertices on one thread.
        ico_v, ico_i = geometry.sphere_mesh(0)
        disc_v, disc_i = geometry.disc_mesh()
        unit = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.float32)
        self._gpu["cyl_vbo"] = ctx.buffer(cyl_v.tobytes())
        self._gpu["cyl_ibo"] = ctx.buffer(cyl_i.tobytes())
        self._gpu["sph_vbo"] = ctx.buffer(sph_v.tobytes())
        self._gpu["sph_ibo"] = ctx.buffer(sph_i.tobytes())
        self._gpu["ico_vbo"] = ctx.buffer(ico_v.tobytes())
        self._gpu["ico_ibo"] = ctx.buffer(ico_i.tobytes())
        self._gpu["disc_vbo"] = ctx.buffer(disc_v.tobytes())
        self._gpu["disc_ibo"] = ctx.buffer(disc_i.tobytes())
        self._gpu["grid_vbo"] = ctx.buffer(geometry.grid_lines().tobytes())
        self._gpu["unit"] = ctx.buffer(unit.tobytes())
        self._gpu["scene"] = ctx.buffer(reserve=4 * _SCENE_FLOATS)
        self._gpu["floor_vao"] = ctx.vertex_array(
            progs["floor"],
            [(self._gpu["disc_vbo"], "2f", "in_pos")],
            index_buffer=self._gpu["disc_ibo"],
            index_element_size=4,
        )
        self._gpu["grid_vao"] = ctx.vertex_array(progs["grid"], [(self._gpu["grid_vbo"], "2f", "in_pos")])
        self._gpu["label_vao"] = ctx.vertex_array(progs["label"], [(self._gpu["unit"], "2f", "in_pos")])

    def _upload(self, sk: _Skeleton, progs: dict[str, moderngl.Program]) -> None:
        ctx = self.ctx
        if sk.dirty_topology:
            sk.release()
            n = max(len(sk.points), 1)
            sk.gpu["points"] = ctx.texture((n, 1), 3, dtype="f4")
            sk.gpu["points"].filter = (moderngl.NEAREST, moderngl.NEAREST)
            sk.gpu["tints"] = ctx.texture((n, 1), 3, dtype="f4")
            sk.gpu["tints"].filter = (moderngl.NEAREST, moderngl.NEAREST)
            # A buffer of zero bytes is an error in GL; an empty skeleton gets one dummy
            # instance that is never drawn.
            sk.gpu["bones"] = ctx.buffer(sk.pairs.tobytes() or bytes(8))
            sk.gpu["joints"] = ctx.buffer(sk.joints.tobytes() or bytes(8))
            for mode, suffix, sphere in (("lit", "", "sph"), ("shadow", "_shadow", "ico")):
                sk.gpu[f"bone_vao_{mode}"] = ctx.vertex_array(
                    progs["bone" + suffix],
                    [
                        (self._gpu["cyl_vbo"], "3f 3f", "in_pos", "in_normal"),
                        (sk.gpu["bones"], "2i/i", "in_bone"),
                    ],
                    index_buffer=self._gpu["cyl_ibo"],
                    index_element_size=4,
                    skip_errors=True,
                )
                sk.gpu[f"joint_vao_{mode}"] = ctx.vertex_array(
                    progs["joint" + suffix],
                    [
                        (self._gpu[f"{sphere}_vbo"], "3f", "in_pos"),
                        (sk.gpu["joints"], "1i 1f/i", "in_index", "in_scale"),
                    ],
                    index_buffer=self._gpu[f"{sphere}_ibo"],
                    index_element_size=4,
                    skip_errors=True,
                )
            sk.dirty_topology = False
            sk.dirty_points = sk.dirty_tints = True
        if sk.dirty_points and len(sk.points):
            sk.gpu["points"].write(sk.points)
            sk.dirty_points = False
        if sk.dirty_tints and len(sk.points):
            sk.gpu["tints"].write(sk.tints)
            sk.dirty_tints = False

    def _render(self, sk: _Skeleton, mode: str) -> None:
        sk.gpu["points"].use(0)
        sk.gpu["tints"].use(2)
        # A ghost is drawn as bones only: its joint spheres would double its cost (blended,
        # under software GL) and add nothing a translucent stick figure does not show.
        joints = 0 if sk.ghost else len(sk.joints)
        for kind, count in (("bone", len(sk.pairs)), ("joint", joints)):
            if count == 0:
                continue
            vao = sk.gpu[f"{kind}_vao_{mode}"]
            prog = vao.program
            _set_uniform(prog, "u_points", 0)
            _set_uniform(prog, "u_tints", 2)
            _set_uniform(prog, "u_radius", sk.radius)
            _set_uniform(prog, "u_colour", sk.colour)
            vao.render(moderngl.TRIANGLES, instances=count)

    def _draw_label(self, progs: dict[str, moderngl.Program], size: tuple[int, int]) -> None:
        if self._label_dirty:
            old = self._gpu.pop("label_tex", None)
            if old is not None:
                old.release()  # draw runs with the context current
            if self._label is not None:
                h, w = self._label.shape[:2]
                tex = self.ctx.texture((w, h), 4, self._label.tobytes())
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
                self._gpu["label_tex"] = tex
            self._label_dirty = False
        tex = self._gpu.get("label_tex")
        if tex is None:
            return
        w, h = size
        lw, lh = tex.size
        # Pixel-exact placement at the top-left corner: NDC of a 6-pixel inset.
        x0, y1 = -1.0 + 2.0 * 6 / w, 1.0 - 2.0 * 6 / h
        rect = (x0, y1 - 2.0 * lh / h, x0 + 2.0 * lw / w, y1)
        self.ctx.enable_only(moderngl.BLEND)
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        tex.use(1)
        _set_uniform(progs["label"], "u_image", 1)
        _set_uniform(progs["label"], "u_rect", rect)
        self._gpu["label_vao"].render(moderngl.TRIANGLE_STRIP)

    # ----------------------------------------------------------------- lifetime
    def release(self) -> None:
        """Free every GPU object this renderer made (the context must be current).

        Data stays, so the next :meth:`draw` (possibly on a new context, after
        :meth:`rebind`) recreates what it needs.
        """
        self._empty_trash()
        for sk in self._skeletons.values():
            sk.release()
        for obj in self._gpu.values():
            obj.release()
        self._gpu.clear()
        self._label_dirty = self._label is not None

    def _empty_trash(self) -> None:
        for obj in self._trash:
            obj.release()
        self._trash.clear()

    def rebind(self, ctx: moderngl.Context) -> None:
        """Use a new context from now on (after :meth:`release` on the old one)."""
        self.ctx = ctx


def _same_topology(a: _Skeleton, b: _Skeleton) -> bool:
    return (
        a.points.shape == b.points.shape
        and np.array_equal(a.pairs, b.pairs)
        and np.array_equal(a.joints, b.joints)
    )


def _grid_cell(cell: float, extent: float) -> float:
    """The grid cell to draw: ``cell``, coarsened 1-2-5 until the grid mesh spans ``extent``.

    Zoomed out, the fine grid would need more lines than the mesh has and would only make
    moire at the horizon.
    """
    steps = (2.0, 2.5, 2.0)
    k = 0
    while extent / cell > geometry.GRID_HALF - 1:
        cell *= steps[k % 3]
        k += 1
    return cell


def _nice_cell(size: float) -> float:
    """A 1-2-5 grid cell of about a quarter of the skeleton's size: 50 cm for a person in cm."""
    raw = max(size / 4.0, 1e-9)
    power = 10.0 ** np.floor(np.log10(raw))
    for step in (1.0, 2.0, 5.0, 10.0):
        if raw <= step * power * 1.5:
            return float(step * power)
    return float(10.0 * power)
