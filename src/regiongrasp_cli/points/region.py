"""The condition region: the R patches nearest (over the surface) to a chosen centre point.

The paper takes the top-R patches by Euclidean distance; on thin parts (a knife blade, a
mug wall) that jumps to the other side. Here distances run over a kNN graph of the resampled
points whose edges join only points with compatible normals, so a region stays on the side
of the surface it was asked for. Unreachable patches (separate parts) fall back to Euclidean
order after all reachable ones.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from regiongrasp_cli.errors import InputError, RegionGraspWarning

WARN_OFF_SURFACE_M = 0.01
MAX_OFF_SURFACE_M = 0.05
GRAPH_K = 10
# Edges between points whose normals differ by more than ~107 degrees are cut (opposite walls).
MIN_NORMAL_DOT = -0.3


@dataclass(frozen=True, eq=False)
class Region:
    """A condition region on the N resampled points.

    anchor_index : index (into N) of the resampled point the centre snapped to
    center       : (3,) that point, metres, mesh frame
    requested    : (3,) the centre as asked, metres, mesh frame
    off_surface  : distance from `requested` to the surface, metres
    patch_ids    : (R,) patch indices, nearest first
    mask         : (G,) bool, True for region patches (the paper's b_c)
    point_ids    : (P,) sorted indices (into N) of the region's points: those whose nearest
                   patch centre over the surface is a region patch (a partition of the cloud,
                   so a region has no holes and never reaches through a thin wall, as the
                   members of kNN patches can)
    """

    anchor_index: int
    center: np.ndarray
    requested: np.ndarray
    off_surface: float
    patch_ids: np.ndarray
    mask: np.ndarray
    point_ids: np.ndarray


def surface_graph(points: np.ndarray, normals: np.ndarray | None, k: int = GRAPH_K):
    """The (N, N) sparse kNN graph of (N, 3) points, edge weights their distances.

    Edges join each point to its k nearest; with normals given, edges between points whose
    normals have a dot product below MIN_NORMAL_DOT are removed (opposite walls).
    """
    from scipy.sparse import coo_matrix
    from scipy.spatial import cKDTree

    n = len(points)
    k = min(k + 1, n)
    dist, idx = cKDTree(points).query(points, k=k)
    rows = np.repeat(np.arange(n), k - 1)
    cols = idx[:, 1:].reshape(-1)
    weights = dist[:, 1:].reshape(-1)
    keep = weights > 0
    if normals is not None:
        keep &= (normals[rows] * normals[cols]).sum(axis=1) >= MIN_NORMAL_DOT
    return coo_matrix((weights[keep], (rows[keep], cols[keep])), shape=(n, n)).tocsr()


def surface_graph_distances(points: np.ndarray, normals: np.ndarray | None, source: int, k: int = GRAPH_K,
                            graph=None) -> np.ndarray:
    """(N,) shortest-path distances from point `source` over `surface_graph` (or the given
    `graph`, built once by the caller); inf if unreachable."""
    from scipy.sparse.csgraph import dijkstra

    return dijkstra(surface_graph(points, normals, k) if graph is None else graph, directed=False, indices=source)


def region_patch_ids(
    points: np.ndarray,
    normals: np.ndarray | None,
    center_idx: np.ndarray,
    anchor: int,
    region_size: int,
    graph=None,
) -> np.ndarray:
    """The `region_size` patch ids whose centres are nearest to point `anchor` over the surface.

    points : (N, 3); normals : (N, 3) or None; center_idx : (G,) indices of patch centres in N;
    graph : `surface_graph(points, normals)` if the caller has it already.
    """
    graph = surface_graph_distances(points, normals, anchor, graph=graph)[center_idx]  # (G,)
    euclid = np.linalg.norm(points[center_idx] - points[anchor], axis=1)
    reachable = np.isfinite(graph)
    # Reachable patches first, by surface distance; then the rest by straight-line distance.
    order = np.lexsort((np.where(reachable, graph, euclid), ~reachable))
    return order[:region_size].astype(np.int64)


def nearest_point(points: np.ndarray, query: np.ndarray) -> tuple[int, float]:
    """Index of the (N, 3) point nearest to (3,) `query`, and the distance."""
    d = np.linalg.norm(points - query[None, :], axis=1)
    i = int(d.argmin())
    return i, float(d[i])


def distance_to_surface(loaded, point_m: np.ndarray) -> float:
    """Distance in metres from a point (mesh frame, metres) to the loaded mesh's surface
    (to its nearest vertex for a point cloud)."""
    vertices = loaded.vertices_m
    nearest_vertex = float(np.linalg.norm(vertices - point_m[None, :], axis=1).min())
    if loaded.is_point_cloud:
        return nearest_vertex
    return point_to_triangles_distance(vertices, loaded.faces, point_m, upper=nearest_vertex)


def point_to_triangles_distance(vertices: np.ndarray, faces: np.ndarray, point: np.ndarray,
                                upper: float | None = None) -> float:
    """Exact distance from (3,) `point` to the surface of (V, 3) vertices / (F, 3) faces.

    Only triangles whose bounding box is within `upper` (a known upper bound, e.g. the
    nearest vertex's distance) are measured exactly, so one query on a 2M-face mesh costs a
    few vectorised passes instead of building a spatial tree of every triangle."""
    lo = vertices[faces].min(axis=1)  # (F, 3)
    hi = vertices[faces].max(axis=1)
    box_gap = np.linalg.norm(np.maximum(0.0, np.maximum(lo - point, point - hi)), axis=1)  # (F,)
    if upper is None:  # the nearest vertex bounds the distance from above
        upper = float(np.linalg.norm(vertices - point[None, :], axis=1).min())
    candidates = np.flatnonzero(box_gap <= upper + 1e-12)
    tri = vertices[faces[candidates]]  # (C, 3, 3)
    closest = closest_point_on_triangles(tri, point)  # (C, 3)
    return float(np.linalg.norm(closest - point[None, :], axis=1).min())


def closest_point_on_triangles(tri: np.ndarray, point: np.ndarray) -> np.ndarray:
    """(C, 3) the point of each of (C, 3, 3) triangles nearest to (3,) `point`.

    Voronoi-region test of the point against the corners, then the edges, then the face
    (Ericson, Real-Time Collision Detection, 5.1.5), vectorised: the first region that holds
    wins, as in the sequential version. numpy only (no trimesh import on generate's path)."""
    tri = np.asarray(tri, dtype=np.float64)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac = b - a, c - a
    dot = lambda u, v: (u * v).sum(axis=1)  # noqa: E731
    ap, bp, cp = point - a, point - b, point - c
    d1, d2, d3, d4, d5, d6 = dot(ab, ap), dot(ac, ap), dot(ab, bp), dot(ac, bp), dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        face = a + ab * (vb / denom)[:, None] + ac * (vc / denom)[:, None]
        on_ab = a + ab * (d1 / (d1 - d3))[:, None]
        on_ac = a + ac * (d2 / (d2 - d6))[:, None]
        on_bc = b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None]
    # (region test, point) in Ericson's order; applied last to first so the first match wins.
    cases = [
        (((d1 <= 0) & (d2 <= 0)), a),
        (((d3 >= 0) & (d4 <= d3)), b),
        (((vc <= 0) & (d1 >= 0) & (d3 <= 0)), on_ab),
        (((d6 >= 0) & (d5 <= d6)), c),
        (((vb <= 0) & (d2 >= 0) & (d6 <= 0)), on_ac),
        (((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)), on_bc),
    ]
    out = face
    for hit, value in reversed(cases):
        out = np.where(hit[:, None], value, out)
    return out


def select_region(
    obj,
    *,
    center: tuple[float, float, float] | None = None,
    point_index: int | None = None,
    region_size: int = 16,
) -> Region:
    """Choose the condition region of a prepared object (`points.prepare.ObjectInput`) from a
    centre in the file's coordinates and units, or from a vertex index of the file."""
    loaded, sample = obj.mesh, obj.sample
    num_patches = len(obj.center_idx)
    if (center is None) == (point_index is None):
        raise InputError("give exactly one of --center or --point-index")
    if region_size <= 0:
        raise InputError(f"--region-size must be positive, got {region_size}")
    if region_size > num_patches:
        raise InputError(f"--region-size {region_size} is larger than the {num_patches} patches")
    if point_index is not None:
        count = len(loaded.vertices)
        if not 0 <= point_index < count:
            raise InputError(
                f"--point-index {point_index} is out of range: {loaded.path.name} has {count} vertices (0..{count - 1})"
            )
        requested = loaded.vertices_m[point_index]
        off = 0.0  # a vertex lies on the surface by definition
    else:
        requested = np.asarray(center, dtype=np.float64) * loaded.scale
        off = distance_to_surface(loaded, requested)
        shown = f"{off / loaded.scale:.4g} {loaded.units}"
        if off > MAX_OFF_SURFACE_M:
            raise InputError(
                f"--center is {shown} from the surface of {loaded.path.name} "
                f"(more than {MAX_OFF_SURFACE_M * 100:g} cm); pick a point on the object"
            )
        if off > WARN_OFF_SURFACE_M:
            warnings.warn(
                f"{loaded.path.name}, --center {','.join(f'{c:g}' for c in center)}: {shown} off the surface; "
                "snapped to the nearest surface point",
                RegionGraspWarning,
                stacklevel=2,
            )
    points = sample.points.astype(np.float64)
    anchor, _ = nearest_point(points, requested)
    normals = sample.normals if sample.face_ids is not None else None
    graph = surface_graph(points, normals)  # once, for the patches and the points
    patch_ids = region_patch_ids(points, normals, obj.center_idx, anchor, region_size, graph=graph)
    mask = np.zeros(num_patches, dtype=bool)
    mask[patch_ids] = True
    return Region(
        anchor_index=anchor,
        center=points[anchor].copy(),
        requested=np.asarray(requested, dtype=np.float64),
        off_surface=off,
        patch_ids=patch_ids,
        mask=mask,
        point_ids=region_point_ids(points, normals, obj.center_idx, patch_ids, graph=graph),
    )


def nearest_centers(points: np.ndarray, normals: np.ndarray | None, center_idx: np.ndarray,
                    graph=None) -> np.ndarray:
    """(N,) for each point, the patch (index into G) whose centre is nearest over the surface
    graph (`graph` if given, else built); points no centre reaches take the straight-line
    nearest centre."""
    from scipy.sparse.csgraph import dijkstra

    graph = surface_graph(points, normals) if graph is None else graph
    dist, _, sources = dijkstra(graph, directed=False, indices=center_idx, min_only=True, return_predecessors=True)
    slot = np.full(len(points), -1, dtype=np.int64)
    slot_of_source = {int(c): g for g, c in enumerate(center_idx)}
    reached = np.isfinite(dist) & (sources >= 0)
    slot[reached] = [slot_of_source[int(c)] for c in sources[reached]]
    if (~reached).any():
        d = np.linalg.norm(points[~reached, None, :] - points[center_idx][None], axis=-1)
        slot[~reached] = d.argmin(axis=1)
    return slot


def region_point_ids(points: np.ndarray, normals: np.ndarray | None, center_idx: np.ndarray,
                     patch_ids: np.ndarray, graph=None) -> np.ndarray:
    """Sorted ids of the (N, 3) points whose surface-nearest patch centre is one of `patch_ids`."""
    return np.flatnonzero(np.isin(nearest_centers(points, normals, center_idx, graph=graph), patch_ids))
