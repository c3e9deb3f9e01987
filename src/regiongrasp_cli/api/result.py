"""`Result`: the grasps of one `Model.generate` call as arrays, and `Result.write`, which
writes the run folder `regiongrasp generate` writes (`grasps.folder.write_run_folder`)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from regiongrasp_cli.grasps.result import GraspSet
    from regiongrasp_cli.metrics.options import MetricsOptions

_NOT_METRICS = ("run", "index", "timings", "finger_contact")


@dataclass(frozen=True)
class RegionInfo:
    """The condition region on the object's N resampled points (file units, mesh frame).

    center : (3,) the resampled point the centre snapped to;  requested_center : (3,) as asked
    center_point : its index into `Result.object_points`;  off_surface : requested centre to surface
    patch_ids : (R,) the region's patches, nearest first;  point_ids : (P,) its points (into N)
    """

    center: np.ndarray
    requested_center: np.ndarray
    center_point: int
    off_surface: float
    patch_ids: np.ndarray
    point_ids: np.ndarray


@dataclass(frozen=True, eq=False)
class Result:
    """K grasps of one mesh and region, in the input mesh's frame: the arrays of grasps.npz.

    global_orient : (K, 3) and hand_pose : (K, 45) axis-angle (MANO layout, 15 joints)
    betas         : (K, 10);  transl : (K, 3) metres (mesh coordinates x unit scale)
    vertices      : (K, V, 3) posed hands in the mesh's units;  faces : (F, 3) hand faces
    object_points : (N, 3) the resampled object cloud, mesh units;  region : `RegionInfo`
    metrics       : name -> (K,) array per grasp (`metrics/README.md`): float, or bool / int
                    where every grasp has a value; NaN where some grasp has none; the values
                    the tier leaves out are absent; empty for metrics="none"
    ranking       : with top_k, "sample_index" and "score" (K,) in rank order; else empty
    meta          : the run facts grasps.json records (seed, weights, screen, ...)
    grasp_set     : the library's result (`grasps.result.GraspSet`, model frame)
    """

    global_orient: np.ndarray
    hand_pose: np.ndarray
    betas: np.ndarray
    transl: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    object_points: np.ndarray
    region: RegionInfo
    metrics: dict[str, np.ndarray]
    ranking: dict[str, np.ndarray]
    meta: dict
    grasp_set: "GraspSet" = field(repr=False)
    metric_options: "MetricsOptions | None" = field(default=None, repr=False)
    metric_rows: list[dict] | None = field(default=None, repr=False)

    @classmethod
    def of(cls, grasps: "GraspSet", metric_options: "MetricsOptions | None" = None,
           rows: list[dict] | None = None) -> "Result":
        """The result of `grasps` measured with `metric_options` into `rows` (None: unmeasured)."""
        hands, obj, region = grasps.hands_mesh_frame(), grasps.obj, grasps.region
        scale = obj.mesh.scale
        info = RegionInfo(center=region.center / scale, requested_center=region.requested / scale,
                          center_point=int(region.anchor_index), off_surface=float(region.off_surface) / scale,
                          patch_ids=np.asarray(region.patch_ids), point_ids=np.asarray(region.point_ids))
        ranking = {}
        if grasps.ranking:
            ranking = {"sample_index": np.array([r["sample_index"] for r in grasps.ranking], dtype=np.int64),
                       "score": np.array([r["score"] for r in grasps.ranking], dtype=np.float64)}
        return cls(
            global_orient=hands.global_orient, hand_pose=hands.hand_pose, betas=hands.betas, transl=hands.transl,
            vertices=hands.vertices, faces=np.asarray(grasps.faces), object_points=obj.sample.points / scale,
            region=info, metrics=metric_arrays(rows or []), ranking=ranking, meta=dict(grasps.meta),
            grasp_set=grasps, metric_options=metric_options, metric_rows=rows,
        )

    def __len__(self) -> int:
        return len(self.vertices)

    def write(self, out: str | os.PathLike, *, overwrite: bool = False, preview: bool = False) -> Path:
        """Write the run folder `regiongrasp generate` writes for these grasps at `out`, all
        at once or not at all, with the report of the metrics tier they were generated with
        (the measured values are reused). preview: also the PNG contact sheet (sheet.png).

        Raises:
            InputError: `out` exists and is not empty (without overwrite), is not a run
                folder (overwrite replaces only those), or its parent is missing or read-only.
        """
        from regiongrasp_cli.grasps.folder import write_run_folder

        write_run_folder(self.grasp_set, Path(out), self.metric_options, overwrite=overwrite, preview=preview,
                         rows=self.metric_rows)
        return Path(out)


def metric_arrays(rows: list[dict]) -> dict[str, np.ndarray]:
    """Per-grasp metric rows (`metrics.grasp.GraspMetrics` dicts) as name -> (K,) arrays;
    finger_contact becomes finger_contact_<finger> (bool)."""
    if not rows:
        return {}
    columns: dict[str, list] = {}
    for row in rows:
        for key, value in row.items():
            if key == "finger_contact" and isinstance(value, dict):
                for finger, touched in value.items():
                    columns.setdefault(f"finger_contact_{finger}", []).append(touched)
            elif key not in _NOT_METRICS:
                columns.setdefault(key, []).append(value)
    arrays = {}
    for key, values in columns.items():
        if len(values) != len(rows) or all(v is None for v in values):
            continue  # not measured at this tier
        if any(v is None for v in values):
            arrays[key] = np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)
        else:
            arrays[key] = np.asarray(values)
    return arrays
