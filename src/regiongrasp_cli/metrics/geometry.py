"""The object as the metrics see it (mesh, resampled cloud, region) and mesh validation.

Signed distance and inside tests are the geometry package's (`geometry.distance`: negative
inside, the "winding" sign for every metric); the lattice occupancy for IV is metrics.
penetration's (`ObjectGeometry.occupancy` builds it once; penetration does not import this
module).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import check_npz
from regiongrasp_cli.outputs import save_cache_npz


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


@dataclass(frozen=True)
class ObjectGeometry:
    """One object as the metrics see it: its mesh, its resampled cloud and the condition region.

    vertices : (Vo, 3) float64 metres; faces : (Fo, 3) int64; points : (N, 3) the resampled
    cloud the region is defined on; region_point_ids : (P,) indices into `points`; sign: the
    inside test for this mesh (see the module docstring).
    """

    vertices: np.ndarray
    faces: np.ndarray
    points: np.ndarray
    region_point_ids: np.ndarray
    sign: str = "winding"
    _tree: object = field(default=None, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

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
        return cls(v, f, pts, ids.astype(np.int64), "winding", cKDTree(pts))

    @property
    def distance(self):
        """The mesh's winding-number signed distances (`geometry.distance.MeshDistance`), its
        trees built on first use and kept: the values of `signed_distance(..., "winding")`."""
        key = ("distance",)
        if key not in self._cache:
            from regiongrasp_cli.geometry.distance import MeshDistance

            self._cache[key] = MeshDistance(self.vertices, self.faces)
        return self._cache[key]

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """points : (Q, 3) -> (Q,) float64 metres, negative inside, by `sign`."""
        if self.sign == "winding":
            return self.distance.signed_distance(points)
        from regiongrasp_cli.geometry.distance import signed_distance

        return signed_distance(points, self.vertices, self.faces, self.sign)

    @property
    def tree(self):
        """scipy cKDTree over `points` (built once)."""
        return self._tree

    def occupancy(self, pitch: float = 1e-3, cache_file=None):
        """The object's lattice occupancy for IV (metrics.penetration.ObjectOccupancy), built once.

        cache_file: an npz path to reuse between processes and runs (read if present, else
        written atomically after building); the caller keys it by the object's content.
        """
        from regiongrasp_cli.metrics.penetration import ObjectOccupancy

        key = ("occupancy", pitch)
        if key in self._cache:
            return self._cache[key]
        occ = None
        if cache_file is not None and os.path.isfile(cache_file):
            try:
                check_npz(cache_file)
                with np.load(cache_file, allow_pickle=False) as z:
                    occ = ObjectOccupancy.from_arrays({k: z[k] for k in z.files})
                if occ.pitch != pitch:
                    occ = None
            except Exception:  # zipfile/zlib/numpy errors, a refused pickle: a damaged cache is rebuilt
                occ = None
        if occ is None:
            occ = ObjectOccupancy.build(self.vertices, self.faces, pitch, sign=self.sign,
                                        distance=self.distance if self.sign == "winding" else None)
            if cache_file is not None:
                save_cache_npz(cache_file, occ.to_arrays())
        self._cache[key] = occ
        return occ

    def region_mask(self) -> np.ndarray:
        """(N,) bool: which cloud points are in the region."""
        mask = np.zeros(len(self.points), dtype=bool)
        mask[self.region_point_ids] = True
        return mask

    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the mesh."""
        return np.stack([self.vertices.min(0), self.vertices.max(0)])
