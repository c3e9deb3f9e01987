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
        self._fwn = None  # built on the first winding query (see `closest`)
        self._closest = None

    def closest(self) -> "ClosestSurface":
        """Closest points and pseudonormals on this mesh, sharing this AABB tree (one tree of a
        2 M-face mesh is some hundred MB). On 2 M faces the AABB tree holds 427 MB, the
        winding-number tree 422 MB, and these normals 229 MB after a build that needs 390 MB
        more for a moment: a caller that will need both asks for this first, before the
        winding tree exists, and peaks 390 MB lower."""
        if self._closest is None:
            self._closest = ClosestSurface(self.vertices, self.faces, aabb=self._aabb)
        return self._closest

    def _winding(self, q: np.ndarray) -> np.ndarray:
        if self._fwn is None:
            import igl

            self._fwn = igl.FastWindingNumberBVH()
            self._fwn.init(self.vertices, self.faces, 2)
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


class ClosestSurface:
    """Closest points and pseudonormals on one triangle mesh, its AABB tree and normals built once.

    `query(points)` equals `closest_surface` (libigl's pseudonormal `signed_distance`): the
    same tree query gives the same closest faces, points and distances bit for bit, and the
    sign and normal are picked as libigl's pseudonormal test picks them, vectorised here
    (`_pick_normals`), from the face, vertex (angle-weighted) and edge (uniform) normals
    that `signed_distance` computes on every call; those agree with its own to the last bit
    of a float64 (tests/geometry/test_closest.py). On a 2 M-face object that set-up costs
    seconds, which a run's grasps now share.

    vertices : (V, 3) float; faces : (F, 3) int.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, aabb=None) -> None:
        """aabb: an `igl.AABB` already built on these vertices and faces (`MeshDistance.closest`)."""
        import igl

        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        if aabb is None:
            aabb = igl.AABB()
            aabb.init(self.vertices, self.faces)
        self._aabb = aabb
        self._fn = igl.per_face_normals(self.vertices, self.faces, np.zeros(3))
        self._vn = igl.per_vertex_normals(self.vertices, self.faces, igl.PER_VERTEX_NORMALS_WEIGHTING_TYPE_ANGLE,
                                          self._fn)
        self._en, _, emap = igl.per_edge_normals(self.vertices, self.faces, igl.PER_EDGE_NORMALS_WEIGHTING_TYPE_UNIFORM)
        self._emap = np.asarray(emap, dtype=np.int64).reshape(3, -1)  # (3, F): edge opposite corner k of face f

    def query(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """points : (M, 3) -> signed distance (M,), closest point (M, 3), outward unit normal (M, 3)."""
        q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if len(q) == 0:
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        d2, face, closest = self._aabb.squared_distance(self.vertices, self.faces, q)
        face = np.asarray(face, dtype=np.int64)
        closest = np.asarray(closest, dtype=np.float64)
        normal = self._pick_normals(face, closest)
        sign = np.where(np.einsum("ij,ij->i", q - closest, normal) >= 0, 1.0, -1.0)
        normal = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        return sign * np.sqrt(np.asarray(d2, dtype=np.float64)), closest, normal

    def _pick_normals(self, face: np.ndarray, c: np.ndarray) -> np.ndarray:
        """(M, 3) pseudonormal at closest points c (M, 3) on faces (M,): a vertex's normal when c
        is on that corner, an edge's when on that edge, else the face's. On a face of double
        area > 1e-4 (m^2) "on" means a barycentric coordinate <= 1e-12, on a smaller one a
        distance < 1e-12 to the corner, then to the edge (libigl's rule)."""
        eps = 1e-12
        corners = self.faces[face]  # (M, 3)
        a, b, cc = (self.vertices[corners[:, k]] for k in range(3))
        normal = self._fn[face].copy()
        rx, ry = a - cc, b - cc
        area2 = np.sqrt(sum((rx[:, x] * ry[:, y] - rx[:, y] * ry[:, x]) ** 2 for x, y in ((0, 1), (1, 2), (2, 0))))
        big = area2 > 1e-4
        if big.any():
            v0, v1, v2 = b - a, cc - a, c - a
            d00, d01, d11 = (np.einsum("ij,ij->i", x, y) for x, y in ((v0, v0), (v0, v1), (v1, v1)))
            d20, d21 = np.einsum("ij,ij->i", v2, v0), np.einsum("ij,ij->i", v2, v1)
            denom = d00 * d11 - d01 * d01
            l1 = (d11 * d20 - d01 * d21) / denom
            l2 = (d00 * d21 - d01 * d20) / denom
            bary = np.stack([1.0 - l1 - l2, l1, l2], axis=1)
            low = bary <= eps
            zeros = low.sum(axis=1)
            at_vertex = big & (zeros == 2)
            k = np.argmax(~low, axis=1)  # the one corner c is at
            normal[at_vertex] = self._vn[corners[at_vertex, k[at_vertex]]]
            on_edge = big & (zeros == 1)
            k = np.argmax(low, axis=1)  # the corner opposite the edge c is on
            normal[on_edge] = self._en[self._emap[k[on_edge], face[on_edge]]]
        small = np.flatnonzero(~big)
        found = np.zeros(len(small), dtype=bool)
        for k in range(3):
            hit = ~found & (np.linalg.norm(c[small] - self.vertices[corners[small, k]], axis=1) < eps)
            normal[small[hit]] = self._vn[corners[small[hit], k]]
            found |= hit
        for k in range(3):
            s = self.vertices[corners[small, (k + 1) % 3]]
            d = self.vertices[corners[small, (k + 2) % 3]]
            hit = ~found & (_segment_distance(c[small], s, d) < eps)
            normal[small[hit]] = self._en[self._emap[k, face[small[hit]]]]
            found |= hit
        return normal


def _segment_distance(p: np.ndarray, s: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(M,) distance from points p (M, 3) to segments s-d (M, 3 each)."""
    v = d - s
    length2 = np.einsum("ij,ij->i", v, v)
    t = np.clip(np.einsum("ij,ij->i", p - s, v) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (s + t[:, None] * v), axis=1)


def closest_surface(mesh, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distance (M,), closest surface point (M, 3) and outward unit normal there (M, 3)
    for `points` (M, 3) against a closed mesh (anything with .vertices and .faces, or a
    `ClosestSurface` to reuse its tree) (libigl, pseudonormal sign: the normal is the
    angle-weighted pseudonormal of the closest face, edge or vertex)."""
    import igl

    if len(points) == 0:
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    if isinstance(mesh, ClosestSurface):
        return mesh.query(points)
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
