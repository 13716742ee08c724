"""Meshes and skeleton topology for the renderer (numpy only, no GL).

A skeleton is drawn from points ``(P, 3)`` (joints and End Sites) and a parents array
``(P,)``: every point with a parent gives a bone (a tapered cylinder from the parent to the
point) and every point at the end of a bone gives a joint (a sphere). The meshes here are unit
shapes that the vertex shader places per instance, so one skeleton is one draw call for its
bones and one for its joints whatever its size.
"""

from __future__ import annotations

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

        def mid(a: int, b: int) -> int:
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
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim == 2:
        pts = pts[None]
    if parents is not None:
        pts = pts[:, drawn_mask(pts, parents)]
    pts = np.where(np.isfinite(pts), pts, np.nan)
    extent = np.nanmax(pts, axis=1) - np.nanmin(pts, axis=1)
    size = float(np.nanmean(np.nanmax(extent, axis=1))) if np.isfinite(extent).any() else 0.0
    return size if size > 0 else 1.0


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
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[None] if pts.ndim == 2 else pts
    par = np.asarray(parents, dtype=np.intp).reshape(-1).copy()
    if par.shape[0] != pts.shape[1]:
        raise ValueError(f"parents has {par.shape[0]} entries for {pts.shape[1]} points")
    par[(par < 0) | (par >= len(par))] = -1
    if len(pts) > 1:
        tol = rel_tol * skeleton_size(pts)
        spread = np.nanmax(np.ptp(pts, axis=0), axis=1)  # (P,) largest coordinate range
        for child in np.flatnonzero(par >= 0):
            p = par[child]
            if par[p] < 0 and spread[p] <= tol and spread[child] > tol:
                par[child] = -1
    return par


def bone_pairs(parents: np.ndarray, points: np.ndarray | None = None, rel_tol: float = 1e-6) -> np.ndarray:
    """The bones to draw as ``(child, parent)`` index pairs, shape (B, 2), int32.

    Zero-length bones (CMU's ``OFFSET 0 0 0`` joints) are skipped when ``points`` shows them
    to be zero-length on every frame; the shader also hides a bone that degenerates on one
    frame only.
    """
    par = np.asarray(parents, dtype=np.intp).reshape(-1)
    child = np.flatnonzero(par >= 0)
    pairs = np.stack([child, par[child]], axis=1)
    if points is not None and len(pairs):
        pts = np.asarray(points, dtype=np.float64)
        pts = pts[None] if pts.ndim == 2 else pts
        length = np.linalg.norm(pts[:, pairs[:, 0]] - pts[:, pairs[:, 1]], axis=-1)
        keep = np.nanmax(length, axis=0) > rel_tol * skeleton_size(pts)
        pairs = pairs[keep]
    return pairs.astype(np.int32).reshape(-1, 2)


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
    par = display_parents(points, parents)
    has_child = np.zeros(len(par), dtype=bool)
    has_child[par[par >= 0]] = True
    roots = np.flatnonzero((par < 0) & has_child)
    return int(roots[0]) if len(roots) else 0


def drawn_mask(points: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Which points are drawn (end a bone after :func:`display_parents`), shape (P,) bool.

    Camera fitting uses these only, so a cut ground node at the origin does not count.
    """
    par = display_parents(points, parents)
    mask = par >= 0
    mask[par[par >= 0]] = True
    if not mask.any():
        mask[:] = True
    return mask
