"""Contact metrics: condition hit rate (CR), strict region contact, contact area, finger contact.

All take precomputed per-vertex signed distances where they need them, so one distance query
per grasp serves every metric. Signed distance is negative inside the object, metres.
"""

from __future__ import annotations

import numpy as np

from regiongrasp_cli.tolerances import CONTACT_M


def nearest_point_ids(query: np.ndarray, tree) -> np.ndarray:
    """Index of the nearest cloud point for each query point: (n, 3) -> (n,) int64."""
    q = np.asarray(query, dtype=np.float64).reshape(-1, 3)
    if len(q) == 0:
        return np.zeros(0, dtype=np.int64)
    _, idx = tree.query(q, k=1)
    return np.asarray(idx, dtype=np.int64)


def condition_ratio(thumb_pulp: np.ndarray, tree, region_mask: np.ndarray) -> float:
    """The paper's CR for one grasp, as a fraction in [0, 1].

    thumb_pulp : (n, 3) thumb-pulp vertex positions; tree : cKDTree over the object cloud
    (N, 3); region_mask : (N,) bool. Each pulp vertex picks its nearest cloud point; the set
    P_o2t of picked points (duplicates counted once) is compared with the region:
    CR = |P_c intersect P_o2t| / |P_o2t|.
    """
    return share_in_region(nearest_point_ids(thumb_pulp, tree), region_mask)


def share_in_region(picked: np.ndarray, region_mask: np.ndarray) -> float:
    """CR from the thumb pulp's nearest cloud point ids (n,): the share of the distinct ones
    that lie in the region (N,) bool; NaN for none."""
    picked = np.unique(picked)
    if picked.size == 0:
        return float("nan")
    return float(np.count_nonzero(region_mask[picked]) / picked.size)


def region_contact(
    thumb_pulp: np.ndarray,
    thumb_pulp_sd: np.ndarray,
    tree,
    region_mask: np.ndarray,
    threshold: float = CONTACT_M,
) -> bool:
    """Strict region contact: some pulp vertex is in contact AND its nearest cloud point is in the region.

    thumb_pulp : (n, 3); thumb_pulp_sd : (n,) signed distances to the object mesh (negative
    inside); a vertex is in contact when sd <= threshold.
    """
    sd = np.asarray(thumb_pulp_sd).reshape(-1)
    near = sd <= threshold
    if not near.any():
        return False
    ids = nearest_point_ids(np.asarray(thumb_pulp)[near], tree)
    return bool(region_mask[ids].any())


def vertex_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Barycentric vertex areas: each triangle gives a third of its area to each vertex.

    vertices : (V, 3); faces : (F, 3) -> (V,) in the square of the input unit.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tri = v[f]  # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    out = np.zeros(len(v))
    np.add.at(out, f.reshape(-1), np.repeat(area / 3.0, 3))
    return out


def contact_area(
    hand_sd: np.ndarray, areas: np.ndarray, threshold: float = CONTACT_M
) -> float:
    """Contact area in cm^2: the vertex areas (m^2, from `vertex_areas`) of vertices in contact.

    hand_sd : (V,) signed distances of the hand vertices; areas : (V,) m^2.
    """
    mask = np.asarray(hand_sd) <= threshold
    return float(np.asarray(areas)[mask].sum() * 1e4)


def finger_contact(
    hand_sd: np.ndarray, groups: dict[str, np.ndarray], threshold: float = CONTACT_M
) -> dict[str, bool]:
    """Per vertex group (e.g. finger_thumb ... finger_little, palm): any vertex in contact.

    hand_sd : (V,); groups : name -> (n,) vertex ids. Returns name -> bool.
    """
    sd = np.asarray(hand_sd)
    return {
        name: bool(len(ids) and (sd[np.asarray(ids, dtype=np.int64)] <= threshold).any())
        for name, ids in groups.items()
    }
