"""Shared geometry queries for the metrics: signed distance and winding-number inside tests.

Sign convention: signed distance is NEGATIVE INSIDE a mesh, positive outside, metres. The sign
comes from libigl's fast winding number (robust for meshes with small holes), the magnitude
from an exact point-to-triangle distance (AABB tree).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from regiongrasp_cli.errors import InputError


def as_mesh_arrays(vertices: np.ndarray, faces: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Validate and convert a triangle mesh to the (float64, int64) C arrays libigl expects.

    vertices : (V, 3) float; faces : (F, 3) int. Raises InputError naming `name` otherwise.
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise InputError(f"{name}: vertices must have shape (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise InputError(
            f"{name}: needs triangle faces of shape (F, 3), got {f.shape} "
            "(a point cloud cannot be used for surface metrics)"
        )
    if not np.issubdtype(f.dtype, np.integer):
        raise InputError(f"{name}: faces must be integers, got {f.dtype}")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(f"{name}: face index out of range 0..{len(v) - 1}")
    if not np.isfinite(v).all():
        raise InputError(f"{name}: vertices contain NaN or infinity")
    return v, np.ascontiguousarray(f, dtype=np.int64)


def signed_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed distance of points to a triangle mesh, negative inside.

    points : (Q, 3) float; vertices : (V, 3); faces : (F, 3) -> (Q,) float64 metres.
    """
    import igl

    q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(q) == 0:
        return np.zeros(0)
    s, _, _, _ = igl.signed_distance(
        q,
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        sign_type=igl.SIGNED_DISTANCE_TYPE_FAST_WINDING_NUMBER,
    )
    return np.asarray(s, dtype=np.float64)


def inside(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Whether points lie inside a (closed) mesh: fast winding number > 0.5.

    points : (Q, 3) -> (Q,) bool.
    """
    import igl

    q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(q) == 0:
        return np.zeros(0, dtype=bool)
    w = igl.fast_winding_number(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        q,
    )
    return np.asarray(w) > 0.5


@dataclass(frozen=True)
class ObjectGeometry:
    """One object as the metrics see it: its mesh, its resampled cloud and the condition region.

    vertices : (Vo, 3) float64 metres; faces : (Fo, 3) int64; points : (N, 3) the resampled
    cloud the region is defined on; region_point_ids : (P,) indices into `points`.
    """

    vertices: np.ndarray
    faces: np.ndarray
    points: np.ndarray
    region_point_ids: np.ndarray
    _tree: object = field(default=None, repr=False, compare=False)

    @classmethod
    def build(
        cls,
        vertices: np.ndarray,
        faces: np.ndarray,
        points: np.ndarray,
        region_point_ids: np.ndarray,
    ) -> "ObjectGeometry":
        from scipy.spatial import cKDTree

        v, f = as_mesh_arrays(vertices, faces, "object mesh")
        pts = np.ascontiguousarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
            raise InputError(f"object_points must have shape (N, 3), got {pts.shape}")
        ids = np.asarray(region_point_ids).reshape(-1)
        if ids.size and (not np.issubdtype(ids.dtype, np.integer) or ids.min() < 0 or ids.max() >= len(pts)):
            raise InputError(f"region_point_ids must be integers in 0..{len(pts) - 1}")
        return cls(v, f, pts, ids.astype(np.int64), cKDTree(pts))

    @property
    def tree(self):
        """scipy cKDTree over `points` (built once)."""
        return self._tree

    def region_mask(self) -> np.ndarray:
        """(N,) bool: which cloud points are in the region."""
        mask = np.zeros(len(self.points), dtype=bool)
        mask[self.region_point_ids] = True
        return mask

    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the mesh."""
        return np.stack([self.vertices.min(0), self.vertices.max(0)])
