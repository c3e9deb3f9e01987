"""Signed distance of points to a triangle mesh, and inside tests (libigl).

Sign convention: signed distance is NEGATIVE INSIDE a mesh, positive outside, metres. The
magnitude is an exact point-to-triangle distance (libigl, AABB tree). The sign comes from one
of two inside tests, both libigl:
- "winding": fast winding number > 0.5; robust for meshes with holes or self-intersections
  (a posed hand whose fingers cross, a CAD object made of overlapping closed parts). Every
  metric uses it, and so does the remeshing of objects.repair;
- "pseudonormal": the angle-weighted pseudonormal at the closest point; exact only for
  closed meshes without self-intersections; 4-5x faster near thin walls (a mug: 2 vs 9
  microseconds a point) but measured wrong by 40 % of the IV on a fist, so not used by the
  metrics. The object SDF grids (objects.sdf), built on repaired closed solids, use it.
"""

from __future__ import annotations

import numpy as np

SIGNS = ("winding", "pseudonormal")


def signed_distance(
    points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, sign: str = "winding"
) -> np.ndarray:
    """Signed distance of points to a triangle mesh, negative inside.

    points : (Q, 3) float; vertices : (V, 3); faces : (F, 3) -> (Q,) float64 metres.
    sign : "winding" or "pseudonormal" (see the module docstring).
    """
    import igl

    if sign not in SIGNS:
        raise ValueError(f"sign must be one of {SIGNS}, got {sign!r}")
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


def closest_surface(mesh, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distance (M,), closest surface point (M, 3) and outward unit normal there (M, 3)
    for `points` (M, 3) against a closed mesh (anything with .vertices and .faces) (libigl, pseudonormal sign: the normal is the
    angle-weighted pseudonormal of the closest face, edge or vertex)."""
    import igl

    if len(points) == 0:
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    V = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    F = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    s, _, c, n = igl.signed_distance(np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3), V, F,
                                     sign_type=igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
    n = np.asarray(n, dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return np.asarray(s, dtype=np.float64), np.asarray(c, dtype=np.float64), n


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
