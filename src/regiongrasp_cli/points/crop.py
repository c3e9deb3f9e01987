"""A region-centred view of an object larger than a hand: the surface within reach of the region.

On a long object (a hammer, a pan with its handle) the whole-object cloud puts the model
frame's origin at the object's middle, decimetres from a region at one end, and spreads the
2048 points over parts no hand at the region can touch; the sampled hands then drift towards
the middle (measured in `tests/benchmarks/bench_long.py`). `crop_object` resamples only the
surface within `radius` of the region's centre: N points, the frame's origin at their mean,
patches regrouped. An object whose every resampled point already lies within `radius` of the
centre is returned as it is, so objects of hand size are untouched.

The crop is seeded like `points.sample` (the same seed gives the same points) and, like it,
works in float64 about the region's centre before any float32 step, so where the mesh sits
does not matter.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.points.frame import ObjectFrame
from regiongrasp_cli.points.sample import (OVERSAMPLE, SurfaceSample, _fps, sample_triangles, surface_normals,
                                          triangle_areas_normals)

# At most MAX_CANDIDATES candidates are drawn (about 0.4 GB while they are drawn) when the
# faces reaching into the ball are much larger than it (a long box of a few big triangles);
# per kept point `points.sample.OVERSAMPLE` of them, as for a whole surface.
MAX_CANDIDATES = 4_000_000

# The default reach: 15 cm from the region's centre covers the whole open hand around a thumb
# tip on the region (thumb tip to wrist or to the little fingertip: 12-15 cm), and leaves every
# object of hand size whole. Chosen on tests/benchmarks/bench_long.py (test and ood long
# families, regions at either end: CR 82.2 % whole, 95.5 % at 12 cm, 96.2 % at 15 cm) and
# checked on the val benchmark (docs/screen-and-refine.md).
HAND_REACH_M = 0.15
# A reach the user may choose: under 5 cm the crop is smaller than a fingertip grasp's span.
MIN_REACH_M, MAX_REACH_M = 0.05, 10.0


def check_reach(reach_m: float) -> float | None:
    """A user's reach in metres -> the reach to use (None for 0: the whole object); InputError
    naming --reach-cm when it is neither 0 nor within [MIN_REACH_M, MAX_REACH_M]."""
    if not (reach_m == 0 or MIN_REACH_M <= reach_m <= MAX_REACH_M):
        raise InputError(f"--reach-cm must be 0 (the whole object) or between {100 * MIN_REACH_M:g} and "
                         f"{100 * MAX_REACH_M:g}, got {100 * reach_m:g}")
    return float(reach_m) or None


def needs_crop(obj, center_m: np.ndarray, radius: float) -> bool:
    """Whether any resampled point of `obj` lies farther than `radius` (m) from `center_m`."""
    d = np.linalg.norm(np.asarray(obj.sample.points, dtype=np.float64) - np.asarray(center_m, dtype=np.float64), axis=1)
    return bool(d.max() > radius)


def _crop_surface(loaded, center: np.ndarray, radius: float, num_points: int, seed: int) -> SurfaceSample | None:
    """N points spread over the surface within `radius` of `center`: area-weighted candidates
    on the faces that reach into the ball (only those: memory stays bounded by the crop, not
    the whole mesh), those inside the ball kept, farthest-point sampled to N; None when
    MAX_CANDIDATES candidates put fewer than N inside."""
    vertices = np.asarray(loaded.vertices_m, dtype=np.float64) - center
    faces = np.asarray(loaded.faces, dtype=np.int64)
    tri = vertices[faces]  # (F, 3, 3)
    centroid = tri.mean(axis=1)
    reach = np.sqrt(((tri - centroid[:, None]) ** 2).sum(-1).max(1))  # (F,) each face's bounding radius
    near = np.flatnonzero(np.sqrt((centroid ** 2).sum(1)) - reach <= radius)  # every face meeting the ball
    del tri, centroid, reach
    faces = faces[near]
    areas, face_normals = triangle_areas_normals(vertices, faces)
    want = num_points * OVERSAMPLE
    count, points, inside = want, None, np.zeros(0, dtype=np.int64)
    for _ in range(4):  # the candidates on the near faces mostly fall inside: one or two rounds
        points, face_ids = sample_triangles(vertices, faces, count, seed, areas=areas)
        inside = np.flatnonzero((points ** 2).sum(axis=1) <= radius * radius)
        if len(inside) >= want or count >= MAX_CANDIDATES:
            break
        count = int(min(MAX_CANDIDATES, np.ceil(count * want / max(len(inside), 1) * 1.1)))
    if len(inside) < num_points:
        return None
    keep_local = _fps(points[inside], num_points)
    keep = inside[keep_local]
    return SurfaceSample(points=points[keep] + center,
                         normals=surface_normals(points[inside], face_normals[face_ids[inside]], keep_local),
                         face_ids=np.asarray(near[face_ids[keep]], dtype=np.int64))


def _crop_cloud(loaded, center: np.ndarray, radius: float, num_points: int) -> SurfaceSample | None:
    """N of a point cloud's points within `radius` of `center` (farthest-point sampled);
    None when fewer than N lie there."""
    from regiongrasp_cli.points.sample import cloud_normals

    points = np.asarray(loaded.vertices_m, dtype=np.float64) - center
    inside = np.flatnonzero((points ** 2).sum(axis=1) <= radius * radius)
    if len(inside) < num_points:
        return None
    keep_local = _fps(points[inside], num_points)
    keep = inside[keep_local]
    return SurfaceSample(points=points[keep] + center, normals=np.asarray(cloud_normals(points[inside], keep_local), dtype=np.float32),
                         face_ids=None)


def crop_object(obj, center_m: np.ndarray, radius: float, seed: int = 0):
    """The `points.prepare.ObjectInput` of the surface within `radius` (m) of `center_m` (mesh
    frame, metres): N points resampled there (N, patches and patch size as `obj`'s), the frame
    centred on them; `obj` itself when none of its points is farther than `radius`, or when
    the surface within it is too small a share of far larger faces to resample."""
    from regiongrasp_cli.points.prepare import group_points

    center = np.asarray(center_m, dtype=np.float64)
    if not needs_crop(obj, center, radius):
        return obj
    n = len(obj.sample.points)
    loaded = obj.mesh
    sample = (_crop_cloud(loaded, center, radius, n) if loaded.is_point_cloud
              else _crop_surface(loaded, center, radius, n, seed))
    if sample is None:
        return obj
    frame = ObjectFrame.from_points(sample.points, scale=loaded.scale)
    center_idx, patch_idx = group_points(sample.points - frame.offset, len(obj.center_idx), obj.patch_idx.shape[1])
    return replace(obj, sample=sample, frame=frame, center_idx=center_idx, patch_idx=patch_idx,
                   within_m=float(radius))


def region_within_reach(obj, region, reach_m: float | None, seed: int = 0):
    """(object, region) for the model: `obj` and `region` (`points.region.Region`) as they are
    when `reach_m` is None or the object lies within `reach_m` of the region's centre;
    otherwise the crop (`crop_object`) and the region chosen again on it at the same centre
    and size (the request as the user gave it is kept: `requested`, `off_surface`)."""
    from regiongrasp_cli.points.region import select_region

    if reach_m is None or not needs_crop(obj, region.center, reach_m):
        return obj, region
    near = crop_object(obj, region.center, reach_m, seed=seed)
    if near is obj:
        return obj, region
    again = select_region(near, center=tuple(region.center / obj.mesh.scale), region_size=len(region.patch_ids))
    return near, replace(again, requested=region.requested, off_surface=region.off_surface)
