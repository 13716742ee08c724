"""Meshes and skeleton topology for the renderer (numpy only, no GL).

A skeleton is drawn from points ``(P, 3)`` (joints and End Sites) and a parents array
``(P,)``: every point with a parent gives a bone (a tapered cylinder from the parent to the
point) and every point at the end of a bone gives a joint (a sphere). The meshes here are unit
shapes that the vertex shader places per instance, so one skeleton is one draw call for its
bones and one for its joints whatever its size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A bone is thinner at its child end so the skeleton reads its hierarchy at a glance.
BONE_TAPER = 0.7
# Joint spheres are a little wider than the bones so they cap the cylinders' open ends.
JOINT_SCALE = 1.3
LEAF_SCALE = 1.0
# Bone radius relative to the skeleton's size (the largest extent of its bounding box).
RADIUS_PER_SIZE = 0.016


def cylinder_mesh(segments: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """An open unit cylinder along +z from ``z = 0`` to ``z = 1`` with radius 1.

    Returns
    -------
    vertices : ndarray of float32, shape (2 * segments, 6)
        Position ``(x, y, z)`` and outward normal ``(nx, ny, nz)`` (radial; the shader tilts
        it for the taper).
    indices : ndarray of int32, shape (6 * segments,)
        Triangles, counter-clockwise seen from outside.
    """
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    verts = np.zeros((2 * segments, 6), dtype=np.float32)
    for k, z in enumerate((0.0, 1.0)):
        sl = slice(k * segments, (k + 1) * segments)
        verts[sl, 0:2] = ring
        verts[sl, 2] = z
        verts[sl, 3:5] = ring
    i = np.arange(segments)
    j = (i + 1) % segments
    lo_i, lo_j, hi_i, hi_j = i, j, i + segments, j + segments
    tris = np.stack([lo_i, lo_j, hi_j, lo_i, hi_j, hi_i], axis=1).reshape(-1)
    return verts, tris.astype(np.int32)


def sphere_mesh(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """A unit icosphere: an icosahedron with each triangle split ``subdivisions`` times.

    An icosphere spreads its triangles evenly, so level 1 (80 triangles) already looks round
    at joint size, where a UV sphere wastes triangles at its poles.

    Returns
    -------
    vertices : ndarray of float32, shape (V, 3)
        Unit positions, which are also the normals.
    indices : ndarray of int32, shape (3 * T,)
    """
    t = (1.0 + 5.0**0.5) / 2.0
    verts = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    pts = [np.array(v, dtype=np.float64) / np.linalg.norm(v) for v in verts]
    for _ in range(subdivisions):
        midpoint: dict[tuple[int, int], int] = {}

        def mid(a: int, b: int, midpoint: dict[tuple[int, int], int] = midpoint) -> int:
            key = (min(a, b), max(a, b))
            if key not in midpoint:
                m = pts[a] + pts[b]
                pts.append(m / np.linalg.norm(m))
                midpoint[key] = len(pts) - 1
            return midpoint[key]

        new_faces = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return np.array(pts, dtype=np.float32), np.array(faces, dtype=np.int32).reshape(-1)


def disc_mesh(
    segments: int = 48, rings=(0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
) -> tuple[np.ndarray, np.ndarray]:
    """A unit disc as a centre and concentric rings, for the floor.

    The floor's colour is computed per vertex and fades between ``r = 0.3`` and ``1``, so
    the rings sit there, close enough for the linear interpolation to look smooth.

    Returns
    -------
    vertices : ndarray of float32, shape (1 + segments * len(rings), 2)
    indices : ndarray of int32, shape (3 * T,)
        Triangles, counter-clockwise seen from above (+z of the disc's plane).
    """
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    verts = np.concatenate([np.zeros((1, 2))] + [r * ring for r in rings]).astype(np.float32)
    i = np.arange(segments)
    j = (i + 1) % segments
    tris = [np.stack([np.zeros(segments, dtype=int), 1 + i, 1 + j], axis=1)]
    for k in range(len(rings) - 1):
        inner, outer = 1 + k * segments, 1 + (k + 1) * segments
        tris.append(np.stack([inner + i, outer + i, outer + j], axis=1))
        tris.append(np.stack([inner + i, outer + j, inner + j], axis=1))
    return verts, np.concatenate(tris).astype(np.int32).reshape(-1)


GRID_HALF = 12
"""The grid mesh reaches this many cells from its origin each way."""


def grid_lines(half: int = GRID_HALF, step: int = 2) -> np.ndarray:
    """Grid lines ``x = k`` and ``y = k`` for ``|k| <= half``, in cells, for ``GL_LINES``.

    Each line is split every ``step`` cells so its per-vertex fade follows the floor's;
    two cells are smooth enough and keep the vertex count (llvmpipe shades vertices on
    one thread) at 1,200.

    Returns
    -------
    ndarray of float32, shape (S, 2)
        Segment end points, two per segment.
    """
    k = np.arange(-half, half + 1, dtype=np.float32)
    cuts = np.arange(-half, half + 1, step, dtype=np.float32)
    segs = []
    for line in k:
        for a, b in zip(cuts[:-1], cuts[1:]):
            segs += [(line, a), (line, b), (a, line), (b, line)]
    return np.array(segs, dtype=np.float32)


# Clip statistics (size, which points move, which bones have length) read this many
# evenly spaced frames, not all of them: they are properties of the skeleton and of the
# clip's overall motion, and a slider move recomputes them for every result viewport.
SAMPLE_FRAMES = 32


def sample_frames(points: np.ndarray, count: int = SAMPLE_FRAMES) -> np.ndarray:
    """Up to ``count`` evenly spaced frames of ``points`` (first and last included), float64.

    Points ``(P, 3)`` become one frame ``(1, P, 3)``; non-finite values become NaN.
    """
    pts = np.asarray(points)
    pts = pts[None] if pts.ndim == 2 else pts
    if len(pts) > count:
        pts = pts[np.linspace(0, len(pts) - 1, count).round().astype(np.intp)]
    pts = np.asarray(pts, dtype=np.float64)
    if not np.isfinite(pts).all():
        pts = np.where(np.isfinite(pts), pts, np.nan)
    return pts


def _pose_size(pts: np.ndarray) -> float:
    """Mean over frames of the largest bounding-box extent, for sampled (F, P, 3) points."""
    if pts.shape[1] == 0:
        return 1.0
    with np.errstate(invalid="ignore"):
        extent = (
            np.nanmax(pts, axis=1) - np.nanmin(pts, axis=1) if np.isnan(pts).any() else np.ptp(pts, axis=1)
        )
    extent = extent.max(axis=1)
    extent = extent[np.isfinite(extent)]
    size = float(extent.mean()) if len(extent) else 0.0
    return size if size > 0 else 1.0


def _cut_ground_nodes(pts: np.ndarray, parents: np.ndarray, rel_tol: float) -> np.ndarray:
    par = np.asarray(parents, dtype=np.intp).reshape(-1).copy()
    if par.shape[0] != pts.shape[1]:
        raise ValueError(f"parents has {par.shape[0]} entries for {pts.shape[1]} points")
    par[(par < 0) | (par >= len(par))] = -1
    if len(pts) > 1:
        tol = rel_tol * _pose_size(pts)
        spread = np.nan_to_num(np.ptp(pts, axis=0), nan=0.0).max(axis=1)  # (P,) largest range
        child = np.flatnonzero(par >= 0)
        p = par[child]
        ground = (par[p] < 0) & (spread[p] <= tol) & (spread[child] > tol)
        par[child[ground]] = -1
    return par


def _drawn(par: np.ndarray) -> np.ndarray:
    mask = par >= 0
    mask[par[par >= 0]] = True
    if not mask.any():
        mask[:] = True
    return mask


@dataclass(frozen=True)
class Topology:
    """What the renderer and the camera need to know about a clip's skeleton.

    Attributes
    ----------
    parents : ndarray of int, shape (P,)
        The parents as drawn (see :func:`display_parents`).
    pairs : ndarray of int32, shape (B, 2)
        The bones drawn, ``(child, parent)`` (see :func:`bone_pairs`).
    joints : ndarray of float32, shape (N, 2)
        The joints drawn, ``(point index, radius scale)`` (see :func:`joint_instances`).
    drawn : ndarray of bool, shape (P,)
        Points at the end of a drawn bone.
    size : float
        The body's size (see :func:`skeleton_size`), scene units.
    track : int
        The point a following camera tracks (see :func:`track_index`).
    """

    parents: np.ndarray
    pairs: np.ndarray
    joints: np.ndarray
    drawn: np.ndarray
    size: float
    track: int


def analyse(points: np.ndarray, parents: np.ndarray) -> Topology:
    """Everything :class:`Topology` holds, for a clip ``(F, P, 3)`` or a pose ``(P, 3)``.

    Reads at most :data:`SAMPLE_FRAMES` frames, so its cost does not grow with the clip.
    """
    pts = sample_frames(points)
    par = _cut_ground_nodes(pts, parents, 1e-3)
    drawn = _drawn(par)
    size = _pose_size(pts[:, drawn])
    pairs = _bone_pairs(par, pts, 1e-6 * size)
    has_child = np.zeros(len(par), dtype=bool)
    has_child[par[par >= 0]] = True
    roots = np.flatnonzero((par < 0) & has_child)
    return Topology(
        parents=par,
        pairs=pairs,
        joints=joint_instances(par, pairs),
        drawn=drawn,
        size=size,
        track=int(roots[0]) if len(roots) else 0,
    )


def skeleton_size(points: np.ndarray, parents: np.ndarray | None = None) -> float:
    """The largest extent of the bounding box of one pose, averaged over frames.

    Parameters
    ----------
    points : ndarray of shape (P, 3) or (F, P, 3)
    parents : ndarray of int, shape (P,), optional
        With it, only the drawn points count (see :func:`drawn_mask`): a ground node at the
        origin is no part of the body's size.

    Returns
    -------
    float
        Scene units; 1.0 when the points are degenerate.
    """
    if parents is not None:
        return analyse(points, parents).size
    return _pose_size(sample_frames(points))


def bone_radius(points: np.ndarray, parents: np.ndarray | None = None) -> float:
    """The default bone radius for a skeleton of these points (scene units)."""
    return RADIUS_PER_SIZE * skeleton_size(points, parents)


def display_parents(points: np.ndarray, parents: np.ndarray, rel_tol: float = 1e-3) -> np.ndarray:
    """Parents with the links that are not bones cut (set to -1).

    Cut are links to a parent outside ``[0, P)`` and the link from a *ground node*: a root
    that never moves while its child does (Bandai-Namco's ``joint_Root`` at the origin, whose
    child ``Hips`` carries the translation). Drawn, it would be a stick from the floor to the
    walking character's hips.

    Parameters
    ----------
    points : ndarray of shape (F, P, 3) or (P, 3)
        The clip the skeleton will show (a single pose cannot reveal a ground node).
    parents : ndarray of int, shape (P,)
    rel_tol : float
        Movement below ``rel_tol * skeleton_size`` counts as still.

    Returns
    -------
    ndarray of int, shape (P,)
    """
    return _cut_ground_nodes(sample_frames(points), parents, rel_tol)


def _bone_pairs(par: np.ndarray, pts: np.ndarray | None, min_length: float) -> np.ndarray:
    child = np.flatnonzero(par >= 0)
    pairs = np.stack([child, par[child]], axis=1)
    if pts is not None and len(pairs):
        length = np.linalg.norm(pts[:, pairs[:, 0]] - pts[:, pairs[:, 1]], axis=-1)
        pairs = pairs[np.nan_to_num(length, nan=0.0).max(axis=0) > min_length]
    return pairs.astype(np.int32).reshape(-1, 2)


def bone_pairs(parents: np.ndarray, points: np.ndarray | None = None, rel_tol: float = 1e-6) -> np.ndarray:
    """The bones to draw as ``(child, parent)`` index pairs, shape (B, 2), int32.

    Zero-length bones (CMU's ``OFFSET 0 0 0`` joints) are skipped when ``points`` shows them
    to be zero-length on every (sampled) frame; the shader also hides a bone that degenerates
    on one frame only.
    """
    par = np.asarray(parents, dtype=np.intp).reshape(-1)
    if points is None:
        return _bone_pairs(par, None, 0.0)
    pts = sample_frames(points)
    return _bone_pairs(par, pts, rel_tol * _pose_size(pts))


def joint_instances(parents: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """The joints to draw as ``(point index, radius scale)``, shape (N, 2), float32.

    Every end of a drawn bone is a joint; points that end no bone (a cut ground node) are
    not drawn. Leaves (no drawn child) are a little smaller.
    """
    n = len(np.asarray(parents).reshape(-1))
    used = np.zeros(n, dtype=bool)
    has_child = np.zeros(n, dtype=bool)
    used[pairs[:, 0]] = True
    used[pairs[:, 1]] = True
    has_child[pairs[:, 1]] = True
    idx = np.flatnonzero(used)
    scale = np.where(has_child[idx], JOINT_SCALE, LEAF_SCALE)
    return np.stack([idx, scale], axis=1).astype(np.float32)


def track_index(points: np.ndarray, parents: np.ndarray) -> int:
    """The point a following camera tracks: the skeleton's root as drawn.

    That is the first root that has bones after :func:`display_parents`: the BVH root, or
    the translation joint below a static ground node (Bandai-Namco's ``Hips`` under
    ``joint_Root``). Points ``(F, P, 3)`` or ``(P, 3)``; 0 when no point has a child.
    """
    return analyse(points, parents).track


def drawn_mask(points: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Which points are drawn (end a bone after :func:`display_parents`), shape (P,) bool.

    Camera fitting uses these only, so a cut ground node at the origin does not count.
    """
    return _drawn(display_parents(points, parents))
