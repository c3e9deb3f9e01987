"""Turn a mesh file into the model's object input: N resampled points, the model frame, patches.

This is the one code path for `region`, `generate` and training-time preprocessing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.mesh.load import LoadedMesh, load_mesh
from regiongrasp_cli.points.frame import ObjectFrame
from regiongrasp_cli.points.sample import SurfaceSample, resample


@dataclass(frozen=True, eq=False)
class ObjectInput:
    """mesh : the file as loaded; sample : N points + normals in metres, mesh frame;
    frame : mesh frame <-> model frame; center_idx : (G,) patch centres (indices into N);
    patch_idx : (G, S) each patch's points, nearest to its centre first; within_m : None for
    the whole surface, or the radius (m) of the region-centred crop the points come from
    (`points.crop`)."""

    mesh: LoadedMesh
    sample: SurfaceSample
    frame: ObjectFrame
    center_idx: np.ndarray
    patch_idx: np.ndarray
    within_m: float | None = None

    @property
    def points_model(self) -> np.ndarray:
        """(N, 3) float32 points in the model frame (metres, centred)."""
        return (self.sample.points - self.frame.offset).astype(np.float32)


def group_points(points: np.ndarray, num_patches: int, patch_size: int) -> tuple[np.ndarray, np.ndarray]:
    """FPS + kNN patches of one (N, 3) cloud with the shared torch op: ((G,), (G, S))."""
    import torch

    from regiongrasp_cli.points.patches import group_patches

    patches = group_patches(torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32))[None], num_patches, patch_size)
    return patches.center_idx[0].numpy(), patches.idx[0].numpy()


def prepare_object(
    mesh: str | Path | LoadedMesh,
    *,
    units: str = "m",
    num_points: int = 2048,
    seed: int = 0,
    num_patches: int = 128,
    patch_size: int = 32,
) -> ObjectInput:
    """Load (if given a path), resample and group an object."""
    from regiongrasp_cli.limits import MAX_POINTS, check_count

    check_count(num_points, "--num-points", MAX_POINTS)
    if num_patches > num_points or patch_size > num_points:
        raise InputError(
            f"--num-points {num_points} is too few for {num_patches} patches of {patch_size} points"
        )
    loaded = mesh if isinstance(mesh, LoadedMesh) else load_mesh(mesh, units=units)
    sample = resample(loaded, num_points, seed=seed)
    frame = ObjectFrame.from_points(sample.points, scale=loaded.scale)
    center_idx, patch_idx = group_points(sample.points - frame.offset, num_patches, patch_size)
    return ObjectInput(mesh=loaded, sample=sample, frame=frame, center_idx=center_idx, patch_idx=patch_idx)
