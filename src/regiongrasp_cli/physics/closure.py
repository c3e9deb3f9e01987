"""Force closure of a grasp: the Ferrari-Canny epsilon from its contacts.

Definitions (Ferrari & Canny 1992, "Planning optimal grasps", ICRA; the L1 quality of GraspIt):

- Contacts: the hand vertices within `threshold` (3 mm) of the object's surface or inside it,
  at most `max_contacts` (64) of them, picked by farthest point sampling from the first (in
  vertex order: deterministic). Each contact acts at the closest point of the object's
  surface with the object's inward unit normal there (libigl, `geometry.distance.closest_surface`).
- Friction cone: Coulomb, coefficient mu (0.5), approximated by a pyramid of `sides` (8)
  edges f_k = n + mu (cos(a_k) t1 + sin(a_k) t2), a_k = 2 pi k / sides, t1, t2 a tangent
  basis. The edges are NOT normalised: each has unit normal component, so a unit of grip
  is a unit sum of normal forces (Ferrari-Canny's L1 bound).
- Wrenches: w = (f, (p - c) x f / r), c the object's centre of mass, r its largest radius
  from c (torques in force units).
- epsilon: the distance from the origin to the nearest facet of the convex hull of all w
  (scipy / Qhull in 6-D) when the origin is strictly inside it, else 0. A wrench set of rank
  below 6, or one Qhull refuses (degenerate), has epsilon 0. `wrench_epsilon` finds that
  facet exactly without building the whole hull (see there).
- Force closure: epsilon > `CLOSURE_EPSILON` (0.001).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MU = 0.5
SIDES = 8
THRESHOLD = 0.003
MAX_CONTACTS = 64
CLOSURE_EPSILON = 1e-3


@dataclass(frozen=True)
class Contacts:
    """points (N, 3) on the object's surface, inward unit normals (N, 3), and the hand vertex
    indices (N,) they came from; `depth` (N,) the vertices' signed distances (negative inside)."""

    points: np.ndarray
    normals: np.ndarray
    vertex_ids: np.ndarray
    depth: np.ndarray


def tangent_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (N, 3), (N, 3) orthogonal to each unit normal (N, 3) and to each other."""
    n = np.asarray(normals, dtype=np.float64)
    # the coordinate axis least aligned with n, so the cross product is well conditioned
    helper = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(n, t1)


def friction_pyramid(normals: np.ndarray, mu: float = MU, sides: int = SIDES) -> np.ndarray:
    """Edges of each contact's friction pyramid: (N, 3) unit normals -> (N, sides, 3), each
    edge n + mu * (unit tangent), not normalised."""
    if sides < 3:
        raise ValueError(f"a friction pyramid needs at least 3 sides, got {sides}")
    n = np.asarray(normals, dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    t1, t2 = tangent_basis(n)
    a = 2.0 * np.pi * np.arange(sides) / sides
    tang = np.cos(a)[None, :, None] * t1[:, None] + np.sin(a)[None, :, None] * t2[:, None]
    return n[:, None] + mu * tang


def contact_wrenches(points: np.ndarray, normals: np.ndarray, centre: np.ndarray, radius: float,
                     mu: float = MU, sides: int = SIDES) -> np.ndarray:
    """Primitive wrenches of the contacts: points (N, 3), inward normals (N, 3) -> (N * sides, 6)
    rows (f, (p - c) x f / r)."""
    if radius <= 0:
        raise ValueError(f"the torque length must be positive, got {radius}")
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    f = friction_pyramid(normals, mu, sides)  # (N, S, 3)
    arm = (p - np.asarray(centre, dtype=np.float64))[:, None]  # (N, 1, 3)
    torque = np.cross(np.broadcast_to(arm, f.shape), f) / radius
    return np.concatenate([f, torque], axis=-1).reshape(-1, 6)


def _hull(points: np.ndarray):
    from scipy.spatial import ConvexHull, QhullError

    try:
        return ConvexHull(points, qhull_options="Qt Q12")
    except QhullError:  # nearly degenerate subsets: joggle (changes facets by ~1e-11)
        return ConvexHull(points, qhull_options="QJ")


def wrench_epsilon(wrenches: np.ndarray, rank_tol: float = 1e-9, tol: float = 1e-10,
                   batch: int = 4, max_rounds: int = 500, enough: float | None = None) -> float:
    """Distance from the origin to the nearest facet of the convex hull of `wrenches` (M, 6)
    when the origin is strictly inside, else 0 (also for a set of rank < 6 or one Qhull
    refuses).

    enough: stop as soon as the inner polytope below already has every facet farther than
    `enough` from the origin, and return that distance: a lower bound on epsilon, above
    `enough`, which is all a pass/fail test against `enough` needs (the screen's check).

    Computed without the whole hull (in 6-D, 512 wrenches have 10^4-10^5 facets: 0.2-2.5 s
    with Qhull here), by expanding an inner polytope (the expanding-polytope idea of GJK/EPA):
    start from the support points of the +-axis directions; each round take the hull of the
    points so far and, for its `batch` facets nearest the origin, the wrench farthest along
    each facet's normal; when no wrench lies beyond the nearest facet, that facet supports
    the whole set, so its distance is exact (the inner hull lies inside the whole one, and
    the whole one reaches no further along that normal): epsilon, or 0 when the origin is
    on or beyond it. Matches the whole hull to 1e-15 on the grasps tried. Each round's hull is
    rebuilt from scratch: an incremental Qhull ("Qt", points added) returned a facet nearer
    than the whole hull's on a real grasp.
    """
    from scipy.spatial import QhullError

    w = np.asarray(wrenches, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 6 or len(w) < 7 or not np.isfinite(w).all():
        return 0.0
    sv = np.linalg.svd(w, compute_uv=False)
    if sv[-1] <= rank_tol * max(sv[0], 1e-300):
        return 0.0  # the wrenches span less than 6-D: the origin cannot be interior
    dirs = np.concatenate([np.eye(6), -np.eye(6)])
    chosen = set(np.argmax(w @ dirs.T, axis=0).tolist())
    rng = np.random.default_rng(0)  # fixed seed: deterministic extra directions
    while len(chosen) < 7:
        chosen |= set(np.argmax(w @ rng.normal(size=(6, 6)).T, axis=0).tolist())
    dist = 0.0
    for _ in range(max_rounds):
        try:
            hull = _hull(w[np.array(sorted(chosen))])
        except (QhullError, ValueError):
            return 0.0
        eq = hull.equations  # unit normals; inside means normal . x + offset <= 0
        near = np.argsort(-eq[:, -1], kind="stable")[:batch]  # nearest facets first
        dist = float(-eq[near[0], -1])
        if enough is not None and dist > enough:
            break  # the inner hull lies inside the whole one: epsilon >= dist > enough
        reach = w @ eq[near, :6].T  # (M, batch)
        best = reach.argmax(0)
        beyond = reach[best, np.arange(len(near))] > -eq[near, -1] + tol
        new = {int(b) for b, out in zip(best, beyond) if out} - chosen
        if not beyond[0] or not new:
            break
        chosen |= new
    return dist if dist > 0 else 0.0


def grasp_epsilon(points: np.ndarray, normals: np.ndarray, centre: np.ndarray, radius: float,
                  mu: float = MU, sides: int = SIDES, enough: float | None = None) -> float:
    """Ferrari-Canny epsilon of contacts at `points` (N, 3) with inward `normals` (N, 3) on an
    object with centre of mass `centre` (3,) and largest radius `radius` (metres); with
    `enough`, a lower bound once it exceeds that (`wrench_epsilon`)."""
    if len(points) == 0:
        return 0.0
    return wrench_epsilon(contact_wrenches(points, normals, centre, radius, mu, sides), enough=enough)


def _farthest_points(points: np.ndarray, k: int) -> np.ndarray:
    """Indices of k farthest-point picks from (N, 3), the first pick index 0 (ops.fps)."""
    from regiongrasp_cli.ops.fps import farthest_point_indices

    return np.sort(farthest_point_indices(points, k, 0))


def find_contacts(hand_vertices: np.ndarray, mesh, threshold: float = THRESHOLD,
                  max_contacts: int = MAX_CONTACTS, sdf=None) -> Contacts:
    """Contacts of a posed hand (V, 3) against a closed object mesh (trimesh, metres): the
    vertices within `threshold` of the surface or inside it, at most `max_contacts` of them
    (farthest point subset), at their closest surface points with inward normals.

    sdf: the object's `objects.sdf.SDFGrid` (its cache has one), to skip the exact query for
    vertices the grid puts farther than threshold + 2 grid steps away (the same contacts,
    4-10x faster)."""
    from regiongrasp_cli.geometry.distance import closest_surface

    v = np.asarray(hand_vertices, dtype=np.float64).reshape(-1, 3)
    cand = np.arange(len(v))
    if sdf is not None:
        import torch

        from regiongrasp_cli.objects.sdf import query_sdf

        with torch.no_grad():
            rough = query_sdf(sdf, torch.as_tensor(v, dtype=torch.float32)).numpy()
        cand = np.flatnonzero(rough < threshold + 2.0 * sdf.spacing)
    sd, closest, outward = closest_surface(mesh, v[cand])
    keep = np.flatnonzero(sd < threshold)
    if len(keep) > max_contacts:
        keep = keep[_farthest_points(v[cand[keep]], max_contacts)]
    return Contacts(closest[keep], -outward[keep], cand[keep], sd[keep])


def object_frame(mesh) -> tuple[np.ndarray, float]:
    """Centre of mass (3,) of a closed mesh (uniform density) and its largest vertex radius from it."""
    c = np.asarray(mesh.center_mass if mesh.is_volume else mesh.vertices.mean(0), dtype=np.float64)
    r = float(np.linalg.norm(np.asarray(mesh.vertices) - c, axis=1).max())
    return c, r


def hand_epsilon(hand_vertices: np.ndarray, mesh, mu: float = MU, sides: int = SIDES,
                 threshold: float = THRESHOLD, max_contacts: int = MAX_CONTACTS,
                 frame: tuple[np.ndarray, float] | None = None, sdf=None) -> float:
    """Ferrari-Canny epsilon of a posed hand (V, 3) on a closed mesh; `frame` = (centre,
    radius) from `object_frame` when the caller has it; `sdf` as `find_contacts`."""
    c, r = object_frame(mesh) if frame is None else frame
    con = find_contacts(hand_vertices, mesh, threshold, max_contacts, sdf)
    return grasp_epsilon(con.points, con.normals, c, r, mu, sides)


def force_closure(epsilon: float) -> bool:
    """Whether an epsilon counts as force closure (> 0.001)."""
    return epsilon > CLOSURE_EPSILON
