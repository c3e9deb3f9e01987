"""Resample an object's surface to N evenly spread points with normals.

Area-weighted random points (`oversample` x N of them, seeded), then farthest point sampling
(fpsample) down to N: even coverage, and the same points for the same mesh and seed.
A point cloud input is thinned by FPS alone; its normals are estimated if missing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from regiongrasp_cli.errors import InputError


@dataclass(frozen=True, eq=False)
class SurfaceSample:
    """points : (N, 3) float32 metres in the mesh frame; normals : (N, 3) unit, outward
    where the mesh is consistently wound; face_ids : (N,) int64 source face, or None."""

    points: np.ndarray
    normals: np.ndarray
    face_ids: np.ndarray | None


def _fps(points: np.ndarray, num_points: int) -> np.ndarray:
    import fpsample

    if len(points) == num_points:
        return np.arange(num_points)
    # kd-line bucket FPS: exact FPS order, O(n log n); start at index 0 for determinism.
    height = 5 if len(points) < 50_000 else 7
    idx = fpsample.bucket_fps_kdline_sampling(np.ascontiguousarray(points, dtype=np.float32), num_points, h=height, start_idx=0)
    return np.asarray(idx, dtype=np.int64)


def sample_surface(mesh, num_points: int = 2048, seed: int = 0, oversample: int = 8) -> SurfaceSample:
    """Sample `num_points` (N) points on a `trimesh.Trimesh` surface (area-weighted + FPS)."""
    import trimesh

    if num_points <= 0:
        raise InputError(f"--num-points must be positive, got {num_points}")
    if mesh.area <= 0:
        raise InputError("the mesh has zero surface area")
    candidates, face_ids = trimesh.sample.sample_surface(mesh, num_points * oversample, seed=seed)
    keep = _fps(candidates, num_points)
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[face_ids[keep]]
    return SurfaceSample(
        points=np.asarray(candidates[keep], dtype=np.float32),
        normals=np.asarray(normals, dtype=np.float32),
        face_ids=np.asarray(face_ids[keep], dtype=np.int64),
    )


def estimate_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """(M, 3) -> (M, 3) unit normals from the local PCA of k neighbours, pointing away from
    the cloud's centroid (right for roughly convex objects, a guess elsewhere)."""
    from scipy.spatial import cKDTree

    k = min(k, len(points))
    _, idx = cKDTree(points).query(points, k=k)
    nbrs = points[idx] - points[idx].mean(axis=1, keepdims=True)  # (M, k, 3)
    cov = np.einsum("mki,mkj->mij", nbrs, nbrs)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    outward = np.sign(((points - points.mean(axis=0)) * normals).sum(axis=1))
    outward[outward == 0] = 1.0
    return normals * outward[:, None]


def sample_point_cloud(points: np.ndarray, num_points: int = 2048, normals: np.ndarray | None = None) -> SurfaceSample:
    """Thin an (M, 3) point cloud in metres to N points by FPS (deterministic)."""
    if num_points <= 0:
        raise InputError(f"--num-points must be positive, got {num_points}")
    if len(points) < num_points:
        raise InputError(f"the point cloud has {len(points)} points, fewer than --num-points {num_points}")
    keep = _fps(points, num_points)
    if normals is None:
        normals = estimate_normals(points)
    return SurfaceSample(
        points=np.asarray(points[keep], dtype=np.float32),
        normals=np.asarray(normals[keep], dtype=np.float32),
        face_ids=None,
    )


def resample(loaded, num_points: int = 2048, seed: int = 0) -> SurfaceSample:
    """Resample a `LoadedMesh` (mesh or point cloud) to N points in metres, mesh frame."""
    if loaded.is_point_cloud:
        return sample_point_cloud(loaded.vertices_m, num_points)
    return sample_surface(loaded.trimesh, num_points, seed=seed)
