"""The condition region as a coloured point cloud: what `regiongrasp region` writes and prints.

The mesh is resampled as `generate` resamples it (within reach of the region on an object
larger than a hand: `points.crop`), the region chosen at a centre or a vertex index, and the
cloud written as a PLY in the file's coordinates and units: region points
orange, the anchor point blue, the rest grey.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from regiongrasp_cli.colors import ANCHOR_RGB8, OBJECT_RGB8, REGION_RGB8
from regiongrasp_cli.errors import InputError


@dataclass(frozen=True)
class RegionCloud:
    """What was written: `info` (the command's --json: centre, point and patch ids, the PLY)
    and the number of patches the region was chosen from."""

    info: dict
    num_patches: int


def write_region_cloud(
    mesh: Path,
    out: Path | None = None,
    *,
    center: tuple[float, float, float] | None = None,
    point_index: int | None = None,
    region_size: int = 16,
    num_points: int = 2048,
    seed: int = 0,
    units: str = "m",
    overwrite: bool = False,
    reach_m: float | None = None,
) -> RegionCloud:
    """Resample `mesh`, select the region at `center` (file coordinates) or `point_index` (one
    of the two), and write the coloured cloud to `out` (default MESH_STEM.region.ply here).
    reach_m: as `generate`'s (None: `points.crop.HAND_REACH_M`; 0: the whole object).
    InputError for bad options, before anything is read or written."""
    from regiongrasp_cli.mesh.load import UNIT_SCALE
    from regiongrasp_cli.outputs import check_output_file

    if units not in UNIT_SCALE:
        raise InputError(f"--units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")
    if (center is None) == (point_index is None):
        raise InputError("give exactly one of --center or --point-index")
    from regiongrasp_cli.limits import MAX_POINTS, check_count, check_seed

    check_count(num_points, "--num-points", MAX_POINTS)
    check_seed(seed)
    if region_size <= 0:
        raise InputError(f"--region-size must be positive, got {region_size}")
    from regiongrasp_cli.points.crop import HAND_REACH_M, check_reach

    reach_m = HAND_REACH_M if reach_m is None else check_reach(reach_m)
    out = check_output_file(out if out is not None else Path(f"{mesh.stem}.region.ply"), overwrite,
                            suffix=(".ply", "a PLY point cloud"))

    import numpy as np

    from regiongrasp_cli.outputs import atomic_write_bytes, point_cloud_ply
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region

    obj = prepare_object(mesh, units=units, num_points=num_points, seed=seed)
    reg = select_region(obj, center=center, point_index=point_index, region_size=region_size)
    from regiongrasp_cli.points.crop import region_within_reach

    obj, reg = region_within_reach(obj, reg, reach_m, seed=seed)

    colors = np.tile(np.array(OBJECT_RGB8, dtype=np.uint8), (num_points, 1))
    colors[reg.point_ids] = REGION_RGB8
    colors[reg.anchor_index] = ANCHOR_RGB8
    points_file = obj.sample.points / obj.mesh.scale
    atomic_write_bytes(out, point_cloud_ply(points_file, obj.sample.normals, colors))
    info = {
        "mesh": str(mesh),
        "units": units,
        "num_points": num_points,
        "seed": seed,
        "requested_center": (reg.requested / obj.mesh.scale).round(6).tolist(),
        "center": (reg.center / obj.mesh.scale).round(6).tolist(),
        "center_point_id": reg.anchor_index,
        "off_surface": round(reg.off_surface / obj.mesh.scale, 6),
        "region_size": region_size,
        "patch_ids": reg.patch_ids.tolist(),
        "num_region_points": int(len(reg.point_ids)),
        "points_within_m": obj.within_m,
        "ply": str(out),
    }
    return RegionCloud(info, len(obj.center_idx))
