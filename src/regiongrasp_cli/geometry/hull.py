"""Convex hulls capped at a vertex count, for the simulator (pybullet's cost grows with hull
size: an uncapped part of 564 vertices costs about 10x one of 64).

The cap keeps a farthest-point subset of the hull's vertices: the first is the vertex
farthest from their centroid, each next one the vertex farthest from those already kept, so
the extremes stay and the capped hull is a close inner approximation. Hulls are computed
with qhull (scipy) under the options trimesh uses ("Qt QbB Pp"), so that a trimesh hull of
`capped_hull_points(...)` (what objects.convex and metrics.shapes build) is the capped hull.
"""

from __future__ import annotations

import numpy as np

QHULL_OPTIONS = "Qt QbB Pp"


def _hull_vertex_ids(points: np.ndarray) -> np.ndarray:
    """Sorted indices of the convex hull's vertices among `points` (P, 3)."""
    from scipy.spatial import ConvexHull

    return np.sort(ConvexHull(points, qhull_options=QHULL_OPTIONS).vertices)


def farthest_first(vertices: np.ndarray, count: int) -> np.ndarray:
    """Sorted unique indices of `count` farthest-point picks among vertices (n, 3), the first
    pick the vertex farthest from their centroid."""
    chosen = [int(np.argmax(np.linalg.norm(vertices - vertices.mean(0), axis=1)))]
    dist = np.linalg.norm(vertices - vertices[chosen[0]], axis=1)
    for _ in range(count - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(vertices - vertices[nxt], axis=1))
    return np.array(sorted(set(chosen)), dtype=np.int64)


def capped_hull_points(points: np.ndarray, max_vertices: int) -> np.ndarray:
    """Points whose convex hull is that of `points` (P, 3) capped at `max_vertices` vertices:
    `points` itself when its hull has no more (or when the cap is below 4), else a
    farthest-point subset of the hull's vertices (in their order in `points`). Should the
    subset's hull still have too many vertices (round-off), the subset shrinks by two and
    is picked again, down to 4."""
    points = np.asarray(points, dtype=np.float64)
    if max_vertices < 4:
        return points
    verts = points[_hull_vertex_ids(points)]
    if len(verts) <= max_vertices:
        return points
    keep = max_vertices
    while True:
        subset = verts[farthest_first(verts, keep)]
        keep -= 2
        if len(_hull_vertex_ids(subset)) <= max_vertices or keep < 4:
            return subset


def outward_hull(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The convex hull of points (P, 3) as (vertices (H, 3), faces (F, 3)): only the hull's
    vertices (in their order in `points`), each face wound outward (normal away from the
    vertices' mean)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(np.asarray(points, dtype=np.float64), qhull_options=QHULL_OPTIONS)
    ids = np.sort(hull.vertices)
    remap = np.zeros(len(hull.points), dtype=np.int64)
    remap[ids] = np.arange(len(ids))
    vertices = hull.points[ids]
    faces = remap[hull.simplices]
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = (n * (tri.mean(1) - vertices.mean(0))).sum(1) < 0
    faces[flip] = faces[flip][:, ::-1]
    return vertices, faces
