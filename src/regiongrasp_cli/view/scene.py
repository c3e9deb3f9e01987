"""Read a generate output folder into what the viewer and the renderer draw.

Everything stays in the folder's own frame and units (the input mesh's). The condition
region is drawn on the mesh as a finer overlay patch: the object's faces near the region,
subdivided, with a per-vertex region weight in [0, 1] whose 0.5 level is the region's edge
(so a coarse mesh still shows the region's true outline).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.geometry.normals import vertex_normals
from regiongrasp_cli.rundir.format import GRASPS_NPZ
from regiongrasp_cli.rundir.check import check_run_counts
from regiongrasp_cli.rundir.read import read_arrays, read_doc, read_object

NPZ_KEYS = ("vertices", "faces", "object_points", "object_normals", "region_point_ids")
# Overlay patch: faces within PATCH_MARGIN_SPACING region-point spacings of the region, split
# to edges of at most PATCH_COARSE_SPACING spacings, then to PATCH_EDGE_SPACING where the
# region's outline crosses (weights within PATCH_BAND of 0.5), capped at PATCH_MAX_FACES.
PATCH_MARGIN_SPACING = 2.0
PATCH_EDGE_SPACING = 0.35
PATCH_COARSE_SPACING = 1.5
PATCH_BAND = 0.3
PATCH_MAX_FACES = 40_000
WEIGHT_NEIGHBOURS = 24
WEIGHT_SIGMA_SPACING = 1.5


@dataclass(frozen=True, eq=False)
class ViewScene:
    """One output folder, ready to draw (file frame and units throughout).

    object_vertices : (Vo, 3) float64, or None for a point-cloud input
    object_faces    : (Fo, 3) int64, or None;  object_closed : True when the mesh is watertight
    patch_vertices  : (Vp, 3) float64 the region overlay patch (empty for a point cloud)
    patch_faces     : (Fp, 3) int64
    patch_weight    : (Vp,) float32 region weight, >= 0.5 inside the region
    patch_source    : (Fo,) bool, the object faces the patch covers
    points          : (N, 3) float64 the resampled cloud;  normals (N, 3) float32
    region_ids      : (P,) int64 region points (indices into N)
    anchor          : (3,) the region centre;  region_normal : (3,) unit, mean region normal
    hand_vertices   : (K, V, 3) float64;  hand_faces : (F, 3) int64 (sealed when available)
    grasps          : K dicts from grasps.json (index, mesh, metrics, parameters)
    doc             : the whole grasps.json
    """

    folder: Path
    object_vertices: np.ndarray | None
    object_faces: np.ndarray | None
    patch_vertices: np.ndarray
    patch_faces: np.ndarray
    patch_weight: np.ndarray
    patch_source: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    region_ids: np.ndarray
    anchor: np.ndarray
    region_normal: np.ndarray
    hand_vertices: np.ndarray
    hand_faces: np.ndarray
    grasps: list
    doc: dict
    unit_scale: float = 1.0
    object_closed: bool = False

    @property
    def num_grasps(self) -> int:
        return len(self.hand_vertices)

    @property
    def units(self) -> str:
        return str(self.doc.get("mesh", {}).get("units", "m"))

    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of everything drawn."""
        parts = [self.points.reshape(-1, 3), self.hand_vertices.reshape(-1, 3)]
        if self.object_vertices is not None:
            parts.append(self.object_vertices)
        allp = np.concatenate(parts).astype(np.float64)
        return np.stack([allp.min(axis=0), allp.max(axis=0)])


def point_spacing(points: np.ndarray) -> float:
    """Median distance from each of (N, 3) points to its nearest neighbour."""
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(points).query(points, k=2)
    return float(np.median(dist[:, 1]))


def region_weight(query: np.ndarray, points: np.ndarray, in_region: np.ndarray, sigma: float,
                  query_normals: np.ndarray | None = None, normals: np.ndarray | None = None,
                  k: int = WEIGHT_NEIGHBOURS) -> np.ndarray:
    """(M,) float32 in [0, 1]: Gaussian-weighted (sigma) share of region points among the k
    nearest of (N, 3) points to each of (M, 3) query points; in_region is (N,) bool.

    The region's points are a sampled labelling with gaps (kNN patches do not cover every
    point); this smooths them into an area whose 0.5 level is the drawn outline. With (M, 3)
    query_normals and (N, 3) normals, neighbours facing the other way (the far side of a thin
    wall) are left out, unless all of them are."""
    dist, idx = _Neighbours(points, k)(query)
    return _weight_of_neighbours(dist, idx, in_region, sigma, query_normals, normals)


class _Neighbours:
    """The k nearest of fixed (N, 3) points to query points, remembering the answers for the
    queries seen so far: `split_long_edges` keeps old vertices in place and appends the new
    ones, so each refinement round asks only about the vertices it added."""

    def __init__(self, points: np.ndarray, k: int):
        from scipy.spatial import cKDTree

        self.k = min(k, len(points))
        self.tree = cKDTree(points)
        self.query = np.zeros((0, 3))
        self.dist = np.zeros((0, self.k))
        self.idx = np.zeros((0, self.k), dtype=np.int64)

    def __call__(self, query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        query = np.asarray(query, dtype=np.float64).reshape(-1, 3)
        known = len(self.query)
        if known > len(query) or not np.array_equal(query[:known], self.query):
            known = 0  # not an extension of what was asked before: start over
            self.query, self.dist, self.idx = self.query[:0], self.dist[:0], self.idx[:0]
        if len(query) > known:
            dist, idx = self.tree.query(query[known:], k=self.k)
            self.query = np.concatenate([self.query, query[known:]])
            self.dist = np.concatenate([self.dist, dist.reshape(-1, self.k)])
            self.idx = np.concatenate([self.idx, idx.reshape(-1, self.k)])
        return self.dist[:len(query)], self.idx[:len(query)]


def _weight_of_neighbours(dist: np.ndarray, idx: np.ndarray, in_region: np.ndarray, sigma: float,
                          query_normals: np.ndarray | None, normals: np.ndarray | None) -> np.ndarray:
    """`region_weight` from the (M, k) neighbour distances and indices."""
    w = np.exp(-0.5 * (dist / sigma) ** 2) + 1e-30
    if query_normals is not None and normals is not None:
        facing = np.einsum("mkc,mc->mk", normals[idx], query_normals) > 0.0
        facing[~facing.any(axis=1)] = True
        w = w * facing
    return ((w * in_region[idx]).sum(axis=1) / w.sum(axis=1)).astype(np.float32)


def region_patch(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, in_region: np.ndarray,
                 normals: np.ndarray | None = None):
    """The overlay patch: faces near the region, subdivided.

    Returns (Vp, 3) vertices, (Fp, 3) faces, (Vp,) weight and (F,) bool: the faces it covers."""
    from scipy.spatial import cKDTree

    spacing = point_spacing(points)
    region_pts = points[in_region]
    tree = cKDTree(region_pts)
    # A face is near when any corner or its centroid is within the margin of a region point.
    corners = vertices[faces]  # (F, 3, 3)
    edge = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)  # (F,)
    reach = PATCH_MARGIN_SPACING * spacing + 0.5 * edge
    # Only faces whose box comes within reach of the region's box can be near (on a
    # million-face mesh this skips the kNN query for almost every face).
    gap = np.maximum(0.0, np.maximum(region_pts.min(axis=0) - corners.max(axis=1),
                                     corners.min(axis=1) - region_pts.max(axis=0)))  # (F, 3)
    maybe = np.flatnonzero(np.linalg.norm(gap, axis=1) <= reach)
    c = corners[maybe]
    probe = np.concatenate([c, c.mean(axis=1, keepdims=True)], axis=1).reshape(-1, 3)
    near_probe = tree.query(probe, k=1)[0].reshape(len(maybe), 4)
    near = np.zeros(len(faces), dtype=bool)
    near[maybe] = near_probe.min(axis=1) <= reach[maybe]
    sub_faces = faces[near]
    if len(sub_faces) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.float32), near
    used, inverse = np.unique(sub_faces, return_inverse=True)
    v, f = vertices[used], inverse.reshape(-1, 3)
    sigma = WEIGHT_SIGMA_SPACING * spacing
    neighbours = _Neighbours(points, WEIGHT_NEIGHBOURS)  # one tree, each vertex asked once
    last: list = [None, None, None]  # (v, f, weight) of the latest call

    def weight(v, f):
        if v is last[0] and f is last[1]:  # the final round's mesh, weighed again at the end
            return last[2]
        vn = vertex_normals(v, f) if normals is not None else None
        dist, idx = neighbours(v)
        last[:] = [v, f, _weight_of_neighbours(dist, idx, in_region, sigma, vn, normals)]
        return last[2]

    def straddles(v, f):  # faces the region's outline may cross
        w = weight(v, f)[f]
        return (w.min(axis=1) < 0.5 + PATCH_BAND) & (w.max(axis=1) > 0.5 - PATCH_BAND)

    # Coarse everywhere (so no face is larger than the region's detail), fine on the outline.
    v, f = split_long_edges(v, f, PATCH_COARSE_SPACING * spacing)
    v, f = split_long_edges(v, f, PATCH_EDGE_SPACING * spacing, refine=straddles)
    return v, f, weight(v, f), near


def _is_closed(faces: np.ndarray) -> bool:
    """True when every edge of (F, 3) faces is shared by exactly two faces, once each way."""
    faces = np.asarray(faces, dtype=np.int64)
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])  # (3F, 2)
    base = int(faces.max()) + 1 if faces.size else 1
    key = np.sort(directed[:, 0] * base + directed[:, 1])  # one int64 per edge: a 1-D sort, not axis=0
    if (key[1:] == key[:-1]).any():
        return False
    lo, hi = directed.min(axis=1), directed.max(axis=1)
    _, counts = np.unique(lo * base + hi, return_counts=True)
    return bool((counts == 2).all())


def load_view_scene(folder: str | Path) -> ViewScene:
    """Read grasps.json, grasps.npz and object.obj of an output folder (`rundir.read`);
    InputError if not one."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder")
    doc = read_doc(folder)
    arrays = read_arrays(folder, NPZ_KEYS)
    hands = np.asarray(arrays["vertices"], dtype=np.float64)  # float64: a mesh far out keeps its detail
    points = np.asarray(arrays["object_points"], dtype=np.float64)
    normals = np.asarray(arrays["object_normals"], dtype=np.float32)
    region_ids = np.asarray(arrays["region_point_ids"], dtype=np.int64)
    faces = np.asarray(arrays.get("sealed_faces", arrays["faces"]), dtype=np.int64)
    if hands.ndim != 3 or hands.shape[2] != 3:
        raise InputError(f"{folder / GRASPS_NPZ}: vertices must be (K, V, 3), got {hands.shape}")
    check_run_counts(doc, arrays, folder)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise InputError(f"{folder / GRASPS_NPZ}: object_points must be (N, 3), got {points.shape}")
    if len(region_ids) == 0 or region_ids.min() < 0 or region_ids.max() >= len(points):
        raise InputError(f"{folder / GRASPS_NPZ}: region_point_ids are empty or out of range")
    if faces.size and (faces.min() < 0 or faces.max() >= hands.shape[1]):
        raise InputError(f"{folder / GRASPS_NPZ}: hand faces index past the {hands.shape[1]} vertices")
    in_region = np.zeros(len(points), dtype=bool)
    in_region[region_ids] = True
    anchor_id = doc.get("region", {}).get("center_point_id")
    if isinstance(anchor_id, int) and 0 <= anchor_id < len(points):
        anchor = points[anchor_id].astype(np.float64)
    elif "region_center" in arrays:
        anchor = np.asarray(arrays["region_center"], dtype=np.float64).reshape(3)
    else:
        anchor = points[region_ids].mean(axis=0).astype(np.float64)
    normal = normals[region_ids].astype(np.float64).sum(axis=0)
    norm = np.linalg.norm(normal)
    normal = normal / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])

    obj = read_object(folder, doc)  # None: a point cloud (an unreadable mesh is an InputError)
    if obj is None:
        ov = of = None
        pv, pf, pw, ps = np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.float32), np.zeros(0, bool)
    else:
        ov, of = obj
        pv, pf, pw, ps = region_patch(ov, of, points.astype(np.float64), in_region, normals.astype(np.float64))
    scale = float(arrays["unit_scale"]) if "unit_scale" in arrays else 1.0
    return ViewScene(
        folder=folder, object_vertices=ov, object_faces=of,
        patch_vertices=pv, patch_faces=pf, patch_weight=pw, patch_source=ps,
        points=points, normals=normals, region_ids=region_ids, anchor=anchor, region_normal=normal,
        hand_vertices=hands, hand_faces=faces, grasps=doc["grasps"], doc=doc,
        unit_scale=scale if np.isfinite(scale) and scale > 0 else 1.0,
        object_closed=bool(obj is not None and _is_closed(of)),
    )


def split_long_edges(vertices: np.ndarray, faces: np.ndarray, max_edge: float,
                     max_faces: int = PATCH_MAX_FACES, rounds: int = 24,
                     refine=None) -> tuple[np.ndarray, np.ndarray]:
    """Refine (V, 3) vertices / (F, 3) faces until no edge is longer than max_edge.

    Each round splits every long edge at its midpoint and re-triangulates each face by which
    of its edges were split (1, 2 or 3), so the mesh stays conforming (no T-junctions) and
    long thin faces are cut across their length only. Stops early rather than pass max_faces.
    refine: optional function (vertices, faces) -> (F,) bool, the faces whose long edges may
    be split this round (all faces when None).
    """
    v, f = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
    for _ in range(rounds):
        edges = np.sort(np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2), axis=1)
        base = len(v) + 1  # one int64 key per edge: a 1-D unique, same (lexicographic) order as axis=0
        keys, inverse = np.unique(edges[:, 0] * base + edges[:, 1], return_inverse=True)
        unique = np.stack([keys // base, keys % base], axis=1)
        inverse = inverse.reshape(-1)
        long_edge = np.linalg.norm(v[unique[:, 0]] - v[unique[:, 1]], axis=1) > max_edge
        if refine is not None:
            wanted = np.zeros(len(unique), dtype=bool)
            wanted[inverse.reshape(-1, 3)[refine(v, f)].reshape(-1)] = True
            long_edge &= wanted
        if not long_edge.any():
            break
        split_faces = long_edge[inverse.reshape(-1, 3)].any(axis=1).sum()
        if len(f) + 3 * split_faces > max_faces:
            break
        mid_id = np.full(len(unique), -1, dtype=np.int64)
        mid_id[long_edge] = len(v) + np.arange(long_edge.sum())
        v = np.concatenate([v, 0.5 * (v[unique[long_edge, 0]] + v[unique[long_edge, 1]])])
        m = mid_id[inverse.reshape(-1, 3)]  # (F, 3): midpoint of edge ab, bc, ca or -1
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        m0, m1, m2 = m[:, 0], m[:, 1], m[:, 2]
        s0, s1, s2 = m0 >= 0, m1 >= 0, m2 >= 0
        templates = [  # (which edges split) -> triangles, counter-clockwise like the input
            ((False, False, False), [(a, b, c)]),
            ((True, False, False), [(a, m0, c), (m0, b, c)]),
            ((False, True, False), [(a, b, m1), (a, m1, c)]),
            ((False, False, True), [(a, b, m2), (m2, b, c)]),
            ((True, True, False), [(m0, b, m1), (a, m0, m1), (a, m1, c)]),
            ((False, True, True), [(m1, c, m2), (a, b, m1), (a, m1, m2)]),
            ((True, False, True), [(a, m0, m2), (m0, b, c), (m0, c, m2)]),
            ((True, True, True), [(a, m0, m2), (m0, b, m1), (m2, m1, c), (m0, m1, m2)]),
        ]
        pieces = []
        for (t0, t1, t2), tris in templates:
            sel = (s0 == t0) & (s1 == t1) & (s2 == t2)
            if sel.any():
                pieces += [np.stack([p[sel], q[sel], r[sel]], axis=1) for p, q, r in tris]
        f = np.concatenate(pieces)
    return v, f
