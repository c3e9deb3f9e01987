"""Resample an object's surface to N evenly spread points with normals.

Area-weighted random points (`oversample` x N of them, seeded), then farthest point sampling
(fpsample) down to N: even coverage, and the same points for the same mesh and seed.
A point cloud input is thinned by FPS alone; its normals are estimated if missing
(`cloud_normals`: local PCA, oriented by a walk over the neighbour graph).

A kept point's normal is the mean of the face normals of its `NORMAL_NEIGHBOURS` nearest
candidates (`surface_normals`), not its own face's: the candidates are area-uniform, so this
is the surface's area-weighted normal over about one point spacing. A scanned mesh has
sub-millimetre faces whose normals scatter by tens of degrees with the scanner's noise
(0.3 mm of noise on 0.7 mm faces: 30-40 degrees); the screen's tangent planes and the
contacts' friction cones need the surface's normal at the hand's scale. Neighbours whose
face turns more than `CREASE_DEGREES` from the point's first estimate are left out, so a
box's edge stays sharp.

Where the object sits does not matter: the geometry is moved to its bounding box's centre in
float64 (`centred`) before sampling and FPS (which works in float32), and the points are moved
back in float64; a mesh 1,000 km from its origin gives its points at the origin's precision.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from regiongrasp_cli.errors import InputError


OVERSAMPLE = 8  # area-weighted candidates (or, for a cloud, spread points) drawn per kept point
NORMAL_NEIGHBOURS = 16  # candidates averaged per kept point: with OVERSAMPLE a point, about one spacing
THIN_WALL_SLOPE = 0.5  # the far side of a wall lies this far off the tangent plane per unit distance, or more
CREASE_DEGREES = 60.0  # a neighbour's face turned further than this from the point's estimate is another side


@dataclass(frozen=True, eq=False)
class SurfaceSample:
    """points : (N, 3) float64 metres in the mesh frame; normals : (N, 3) float32 unit, outward
    where the mesh is consistently wound; face_ids : (N,) int64 source face, or None."""

    points: np.ndarray
    normals: np.ndarray
    face_ids: np.ndarray | None


def centred(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) points -> ((M, 3) float64 points minus their bounding box's centre, (3,) that
    centre): what float32 maths may take without losing the points' precision."""
    points = np.asarray(points, dtype=np.float64)
    origin = (points.min(axis=0) + points.max(axis=0)) / 2.0
    return points - origin, origin


def _fps(points: np.ndarray, num_points: int) -> np.ndarray:
    """FPS indices of (M, 3) points near the origin (`centred`: fpsample works in float32)."""
    import fpsample

    if len(points) == num_points:
        return np.arange(num_points)
    # kd-line bucket FPS: exact FPS order, O(n log n); start at index 0 for determinism.
    height = 5 if len(points) < 50_000 else 7
    idx = fpsample.bucket_fps_kdline_sampling(np.ascontiguousarray(points, dtype=np.float32), num_points, h=height, start_idx=0)
    return np.asarray(idx, dtype=np.int64)


def triangle_areas_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) areas and (F, 3) unit normals (zero for zero-area faces) of (V, 3) / (F, 3) triangles,
    in float64 (right-hand rule: counter-clockwise faces point outward)."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]  # (F, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1])  # (F, 3), length = 2 area
    length = np.sqrt((cross ** 2).sum(axis=1))
    inverse = np.divide(1.0, length, out=np.zeros_like(length), where=length > 0)
    return length / 2.0, cross * inverse[:, None]


def sample_triangles(vertices: np.ndarray, faces: np.ndarray, count: int, seed: int,
                     areas: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """`count` (M) area-weighted random points on (V, 3) / (F, 3) triangles: ((M, 3) float64, (M,) face ids).

    A face is picked by inverting the cumulative area with one uniform draw per point; the
    point is origin + u * edge1 + v * edge2 with (u, v) uniform on the unit square, folded
    back into the triangle (u, v -> 1 - u, 1 - v) when u + v > 1 (triangle point picking,
    mathworld.wolfram.com/TrianglePointPicking.html). The draws (M face picks, then (M, 2)
    lengths from numpy's default_rng(seed)) follow trimesh.sample.sample_surface's order, so
    the points are the ones trimesh gives for the same seed (tests/points/test_sample.py)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if areas is None:
        areas, _ = triangle_areas_normals(vertices, faces)
    cumulative = np.cumsum(areas)
    rng = np.random.default_rng(seed)
    face_ids = np.searchsorted(cumulative, rng.random(count) * cumulative[-1])
    origin = vertices[faces[face_ids, 0]]  # (M, 3)
    edges = vertices[faces[face_ids, 1:]] - origin[:, None, :]  # (M, 2, 3)
    lengths = rng.random((count, 2, 1))
    folded = lengths.sum(axis=1).reshape(-1) > 1.0
    lengths[folded] = 1.0 - lengths[folded]
    return (edges * lengths).sum(axis=1) + origin, face_ids


def surface_normals(candidates: np.ndarray, candidate_normals: np.ndarray, keep: np.ndarray,
                    neighbours: int = NORMAL_NEIGHBOURS) -> np.ndarray:
    """(K, 3) float32 unit normals of the kept candidates `keep` (K,) of (M, 3) area-uniform
    candidates with (M, 3) unit face normals: the mean face normal of each one's nearest
    `neighbours` candidates, over those within CREASE_DEGREES of a reference, twice (the
    second time about the first mean). The reference is the point's own face normal, unless
    that points away from the plain mean of its neighbours (a face folded over by noise), then
    that mean; the far side of a thin wall has no vote in it. Where a mean vanishes the point
    keeps its face's normal."""
    from scipy.spatial import cKDTree

    own = np.asarray(candidate_normals[keep], dtype=np.float64)
    k = min(neighbours, len(candidates))
    if k < 2:
        return own.astype(np.float32)
    _, idx = cKDTree(candidates).query(candidates[keep], k=k)
    near = np.asarray(candidate_normals, dtype=np.float64)[idx]  # (K, k, 3)
    limit = np.cos(np.radians(CREASE_DEGREES))

    def mean_of(weight: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        mean = np.einsum("kn,kni->ki", weight, near)
        length = np.linalg.norm(mean, axis=1, keepdims=True)
        return np.where(length > 1e-9, mean / np.maximum(length, 1e-12), fallback)

    # a neighbour facing away, each behind the other's face, is the far side of a thin wall (a
    # 1 mm plate): it has no vote on whether the point's own face is folded over
    offset = candidates[idx] - candidates[keep][:, None]  # (K, k, 3)
    off = THIN_WALL_SLOPE * np.linalg.norm(offset, axis=-1)  # (K, k): beyond noise off the tangent plane
    across = ((np.einsum("kni,ki->kn", near, own) < 0) & (np.einsum("kni,ki->kn", offset, own) < -off)
              & (np.einsum("kni,kni->kn", offset, near) > off))
    plain = mean_of((~across).astype(np.float64), own)
    estimate = np.where((np.einsum("ki,ki->k", own, plain) >= 0.0)[:, None], own, plain)
    for _ in range(2):
        estimate = mean_of((np.einsum("kni,ki->kn", near, estimate) >= limit).astype(np.float64), estimate)
    return estimate.astype(np.float32)


def sample_surface(mesh, num_points: int = 2048, seed: int = 0, oversample: int = OVERSAMPLE) -> SurfaceSample:
    """Sample `num_points` (N) points on a triangle surface (area-weighted + FPS).

    mesh : anything with (V, 3) `vertices` and (F, 3) `faces` in metres (a `trimesh.Trimesh`,
    a `LoadedMesh` surface via `resample`); no trimesh import is needed here."""
    if num_points <= 0:
        raise InputError(f"--num-points must be positive, got {num_points}")
    vertices, origin = centred(mesh.vertices)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    areas, face_normals = triangle_areas_normals(vertices, faces)
    if not areas.sum() > 0:
        raise InputError("the mesh has zero surface area")
    candidates, face_ids = sample_triangles(vertices, faces, num_points * oversample, seed, areas=areas)
    keep = _fps(candidates, num_points)
    return SurfaceSample(
        points=candidates[keep] + origin,
        normals=surface_normals(candidates, face_normals[face_ids], keep),
        face_ids=np.asarray(face_ids[keep], dtype=np.int64),
    )


def estimate_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """(M, 3) -> (M, 3) unit normals of a point cloud: the local PCA of k neighbours, oriented
    consistently by propagation (Hoppe et al. 1992, "Surface reconstruction from unorganized
    points"): over a minimum spanning tree of the k-neighbour graph, each point takes the side
    of the one before it. An edge costs 1 - |n_i . n_j|, plus a little of its length, plus its
    slope out of the two tangent planes (an edge straight through a thin wall joins parallel
    unsigned normals: without the slope the walk crossed a mug's 4 mm wall and turned its
    inside out). Each connected part is then turned as a whole so that the sum of (p - c) . n
    over it is positive (3 x the volume for a closed surface; no single point, an outlier
    say, decides). Pointing each normal away from the centroid turned a mug cloud's inner wall
    inward (43 % of its normals). Walls thinner than about half the neighbour spacing (a 1 mm
    plate in a 16k-point spread) are not told apart: half their normals may face the other
    side."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree
    from scipy.spatial import cKDTree

    k = min(k, len(points))
    centre = points.mean(axis=0)
    if k < 2:  # a single point: no neighbourhood, no walk
        return np.tile([0.0, 0.0, 1.0], (len(points), 1))
    dist, idx = cKDTree(points).query(points, k=k)
    nbrs = points[idx] - points[idx].mean(axis=1, keepdims=True)  # (M, k, 3)
    cov = np.einsum("mki,mkj->mij", nbrs, nbrs)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    rows = np.repeat(np.arange(len(points)), k - 1)
    cols = idx[:, 1:].reshape(-1)
    step = points[cols] - points[rows]
    length = dist[:, 1:].reshape(-1)
    unit = step / np.where(length > 0, length, 1.0)[:, None]
    # an edge's slope out of both tangent planes: ~0 along the surface, ~1 straight through a
    # thin wall, whose two sides' unsigned normals agree (1 - |n_i . n_j| ~ 0 there)
    slope = 0.5 * (np.abs(np.einsum("mi,mi->m", unit, normals[rows])) + np.abs(np.einsum("mi,mi->m", unit, normals[cols])))
    cost = 1.0 - np.abs(np.einsum("mi,mi->m", normals[rows], normals[cols]))
    scale = float(length.mean()) or 1.0
    cost = cost + 0.1 * length / scale + slope + 1e-9  # > 0: a zero weight is no edge
    tree = minimum_spanning_tree(coo_matrix((cost, (rows, cols)), shape=(len(points),) * 2).tocsr())
    tree = tree + tree.T
    parts, label = connected_components(tree, directed=False)
    flip = np.zeros(len(points), dtype=bool)
    firsts = np.unique(label, return_index=True)[1]
    for seed in firsts.tolist():  # each part's walk from its first point, in the seed's own sign
        order, parent = breadth_first_order(tree, seed, directed=False, return_predecessors=True)
        agree = np.einsum("mi,mi->m", normals[order[1:]], normals[parent[order[1:]]]) >= 0
        for node, up, same in zip(order[1:].tolist(), parent[order[1:]].tolist(), agree.tolist()):
            flip[node] = flip[up] if same else not flip[up]
    oriented = np.where(flip[:, None], -normals, normals)
    # each part turned as a whole so that sum (p - c) . n > 0: 3 x the volume for a closed
    # surface of any shape, and not one point's (an outlier's) say
    flux = np.bincount(label, weights=np.einsum("mi,mi->m", points - centre, oriented), minlength=parts)
    return np.where((flux[label] < 0)[:, None], -oriented, oriented)


def sample_point_cloud(points: np.ndarray, num_points: int = 2048, normals: np.ndarray | None = None) -> SurfaceSample:
    """Thin an (M, 3) point cloud in metres to N points by FPS (deterministic)."""
    if num_points <= 0:
        raise InputError(f"--num-points must be positive, got {num_points}")
    if len(points) < num_points:
        raise InputError(f"the point cloud has {len(points)} points, fewer than --num-points {num_points}")
    points, origin = centred(points)
    keep = _fps(points, num_points)
    return SurfaceSample(
        points=points[keep] + origin,
        normals=np.asarray(normals[keep] if normals is not None else cloud_normals(points, keep), dtype=np.float32),
        face_ids=None,
    )


def cloud_normals(points: np.ndarray, keep: np.ndarray, oversample: int = OVERSAMPLE) -> np.ndarray:
    """(K, 3) normals of the kept points `keep` (K,) of an (M, 3) cloud near the origin,
    estimated (`estimate_normals`) over an even spread of `oversample` x K of its points (FPS)
    and the kept ones: the same scale as a mesh's candidates (`surface_normals`), and the
    orientation walk over a million points would take seconds."""
    spread = np.union1d(_fps(points, min(len(points), oversample * len(keep))), keep)
    return estimate_normals(points[spread])[np.searchsorted(spread, keep)]


def resample(loaded, num_points: int = 2048, seed: int = 0) -> SurfaceSample:
    """Resample a `LoadedMesh` (mesh or point cloud) to N points in metres, mesh frame."""
    if loaded.is_point_cloud:
        return sample_point_cloud(loaded.vertices_m, num_points)
    return sample_surface(_Surface(loaded.vertices_m, loaded.faces), num_points, seed=seed)


@dataclass(frozen=True, eq=False)
class _Surface:
    vertices: np.ndarray  # (V, 3) metres
    faces: np.ndarray  # (F, 3)
