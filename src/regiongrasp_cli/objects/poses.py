"""Resting poses: an object as it comes to lie on a table, standing, on its side or upside down.

`stable_poses(mesh)` lists the ways a solid can rest on a plane (its convex hull's faces that
hold it, with trimesh's quasi-static probability of landing on each when dropped, less the
poses a slight tilt topples);
`rest_pose(mesh, seed)` picks one of them at random weighted by that probability, turns the
object by a random angle about the vertical, and places it like a family object: resting
on z = 0, centred in x/y. Both are deterministic (same mesh and seed -> same bytes).

The library names a posed object `<id>@p<K>` (`hammer-0003@p2`: pose seed K of hammer-0003,
see `objects.library`).
"""

from __future__ import annotations

import zlib
from typing import Sequence

import numpy as np
import trimesh


MIN_TIP_DEG = 10.0  # a pose that a smaller tilt topples is dropped, unless it is a low one:
LOW_POSE = 1.25  # centre of mass at most this times the lowest pose's height


def _tip_angle(points: np.ndarray, centre: np.ndarray) -> float:
    """Degrees of tilt that topple a solid resting on the support points (z ~ 0) of its
    (V, 3) hull `points` with centre of mass `centre`: atan(distance from the centre's
    footprint to the support polygon's edge / centre height)."""
    from scipy.spatial import ConvexHull

    foot = points[points[:, 2] < 1e-6 + points[:, 2].min()][:, :2]
    if len(foot) < 3:
        return 0.0
    try:
        ring = foot[ConvexHull(foot).vertices]
    except Exception:  # collinear support: an edge, not a face
        return 0.0
    edges = np.roll(ring, -1, axis=0) - ring
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1, keepdims=True)
    margin = float(np.min(np.abs(((centre[:2] - ring) * normals).sum(1))))
    return float(np.degrees(np.arctan2(margin, max(centre[2] - points[:, 2].min(), 1e-9))))


def stable_poses(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """((P, 4, 4) transforms, (P,) probabilities summing to 1), most likely first; each
    transform sets the mesh down on z = 0 on one of its stable faces. A mesh that is not a
    closed solid is weighted by its convex hull's centre of mass.

    trimesh's quasi-static model lets tall thin things stand on end (a screwdriver on its
    butt, ~2%); poses that a tilt under MIN_TIP_DEG topples are dropped unless their centre
    of mass is as low as the lowest pose's (within LOW_POSE; those include the lowest, so
    one is always left), and the rest renormalised."""
    centre = mesh.center_mass if mesh.is_watertight and mesh.volume > 0 else mesh.convex_hull.center_mass
    transforms, probs = trimesh.poses.compute_stable_poses(mesh, center_mass=centre)
    transforms, probs = np.asarray(transforms), np.asarray(probs, dtype=np.float64)
    hull = np.asarray(mesh.convex_hull.vertices)
    angles = np.array([_tip_angle(hull @ t[:3, :3].T + t[:3, 3], t[:3, :3] @ centre + t[:3, 3]) for t in transforms])
    heights = np.array([(t[:3, :3] @ centre + t[:3, 3])[2] for t in transforms])
    # a low pose is kept however narrow its face: a lying cylinder rolls onto a pose like it
    keep = (angles >= MIN_TIP_DEG) | (heights <= LOW_POSE * heights.min() + 1e-4)
    return transforms[keep], probs[keep] / probs[keep].sum()


def pose_seed(object_id: str, pose: int) -> list[int]:
    """The generator seed of pose `pose` of the object `object_id` (different objects with the
    same pose number land differently)."""
    return [zlib.crc32(b"rest-pose"), zlib.crc32(object_id.encode("utf-8")), int(pose)]


def rest_pose(mesh: trimesh.Trimesh, seed: int | Sequence[int]) -> trimesh.Trimesh:
    """A copy of `mesh` in one of its stable resting poses (chosen by `seed`, weighted by
    probability), turned about z by a random angle, resting on z = 0 and centred in x/y.
    Vertices are rounded to 0.1 micrometre like the families' (exported files stay stable)."""
    rng = np.random.default_rng(seed)
    transforms, probs = stable_poses(mesh)
    choice = int(rng.choice(len(probs), p=probs))
    yaw = trimesh.transformations.rotation_matrix(float(rng.uniform(0.0, 2 * np.pi)), [0.0, 0.0, 1.0])
    out = mesh.copy()
    out.apply_transform(yaw @ transforms[choice])
    lo, hi = out.bounds
    out.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    out.vertices = np.round(out.vertices, 7)
    return out
