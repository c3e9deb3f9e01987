"""Shared geometry queries for the metrics: signed distance and winding-number inside tests.

Sign convention: signed distance is NEGATIVE INSIDE a mesh, positive outside, metres. The
magnitude is an exact point-to-triangle distance (libigl, AABB tree). The sign comes from one
of two inside tests, both libigl:
- "winding" (used by every metric): fast winding number > 0.5; robust for meshes with holes
  or self-intersections (a posed hand whose fingers cross, a CAD object made of overlapping
  closed parts);
- "pseudonormal": the angle-weighted pseudonormal at the closest point; exact only for
  closed meshes without self-intersections; 4-5x faster near thin walls (a mug: 2 vs 9
  microseconds a point) but measured wrong by 40 % of the IV on a fist, so not used.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from regiongrasp_cli.errors import InputError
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


SIGNS = ("winding", "pseudonormal")


def signed_distance(
    points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, sign: str = "winding"
) -> np.ndarray:
    """Signed distance of points to a triangle mesh, negative inside.

    points : (Q, 3) float; vertices : (V, 3); faces : (F, 3) -> (Q,) float64 metres.
    sign : "winding" or "pseudonormal" (see the module docstring).
    """
    import igl

    q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(q) == 0:
        return np.zeros(0)
    kind = igl.SIGNED_DISTANCE_TYPE_FAST_WINDING_NUMBER if sign == "winding" else igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL
    s, _, _, _ = igl.signed_distance(
        q,
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        sign_type=kind,
    )
    return np.asarray(s, dtype=np.float64)


class MeshDistance:
    """Winding-number signed distances to one triangle mesh, its two trees built once.

    `signed_distance(q)` equals `signed_distance(q, vertices, faces, "winding")` bit for bit:
    libigl's fast-winding-number signed distance is sqrt(d^2) x (1 - 2|w|), with d^2 from its
    AABB tree and w the fast winding number (expansion order 2, accuracy 2) in single
    precision, and that is what is computed here from the same two trees, kept between calls
    (tests/metrics/test_geometry.py checks the equality). The IV queries one hand mesh 3-4
    times (one octree level each), which rebuilt both trees every time.

    vertices : (V, 3) float; faces : (F, 3) int.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        import igl

        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self._aabb = igl.AABB()
        self._aabb.init(self.vertices, self.faces)
        self._fwn = igl.FastWindingNumberBVH()
        self._fwn.init(self.vertices, self.faces, 2)

    def _winding(self, q: np.ndarray) -> np.ndarray:
        return self._fwn.winding_number(q, 2.0).astype(np.float32).astype(np.float64)

    def _squared(self, q: np.ndarray) -> np.ndarray:
        d2, _, _ = self._aabb.squared_distance(self.vertices, self.faces, q)
        return np.asarray(d2, dtype=np.float64)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """points : (Q, 3) -> (Q,) float64 metres, negative inside."""
        q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if len(q) == 0:
            return np.zeros(0)
        return np.sqrt(self._squared(q)) * (1.0 - 2.0 * np.abs(self._winding(q)))

    def negative(self, points: np.ndarray) -> np.ndarray:
        """points : (Q, 3) -> (Q,) bool: `signed_distance(points) < 0`, i.e. |w| > 0.5 and
        d > 0; the distance is only computed for the points with |w| > 0.5."""
        q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(q), dtype=bool)
        if len(q) == 0:
            return out
        cand = np.flatnonzero(np.abs(self._winding(q)) > 0.5)
        if cand.size:
            out[cand] = self._squared(q[cand]) > 0.0
        return out


def inside(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, sign: str = "winding") -> np.ndarray:
    """Whether points lie inside a mesh: fast winding number > 0.5, or the pseudonormal test.

    points : (Q, 3) -> (Q,) bool.
    """
    import igl

    q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(q) == 0:
        return np.zeros(0, dtype=bool)
    if sign == "pseudonormal":
        return signed_distance(q, vertices, faces, sign) < 0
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
                with np.load(cache_file, allow_pickle=False) as z:
                    occ = ObjectOccupancy.from_arrays({k: z[k] for k in z.files})
                if occ.pitch != pitch:
                    occ = None
            except Exception:  # zipfile/zlib/numpy errors, a refused pickle: a damaged cache is rebuilt
                occ = None
        if occ is None:
            occ = ObjectOccupancy.build(self.vertices, self.faces, pitch, sign=self.sign)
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
