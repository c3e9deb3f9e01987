"""One object prepared for fitting hands to it: mesh, SDF grid, 2048-point sample, patches,
targets (`Scene.build` for the synthesiser's library objects, `Scene.from_arrays` for
`generate --refine`'s object in the model frame).

Shape letters: N sample points (2048), G patches, P penetration points, T target points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from regiongrasp_cli.objects.sdf import SDFGrid, build_sdf_grid


@dataclass(frozen=True, eq=False)
class Scene:
    """object_id : str; vertices (Vo, 3) float64 and faces (Fo, 3) of the mesh (object frame,
    metres); sdf : the object's `objects.sdf.SDFGrid` with gradient channels (the optimiser
    queries distance and normal with `objects.sdf.query_sdf_normals`); sample_points (N, 3) / sample_normals (N, 3): the 2048-point
    sample the condition region is defined on (`points.sample.sample_surface`, seed 0);
    center_idx (G,), the patch centres (indices into N) the region code groups by;
    points (P, 3) torch: the FPS subset used for object-into-hand penetration; centre (3,)
    torch: the mesh's centre of mass; scale: half the largest bounding-box side (m)."""

    object_id: str
    vertices: np.ndarray
    faces: np.ndarray
    sdf: SDFGrid
    sample_points: np.ndarray
    sample_normals: np.ndarray
    center_idx: np.ndarray
    points: torch.Tensor
    centre: torch.Tensor
    scale: float

    prepared: object = None

    @classmethod
    def build(cls, object_id: str, mesh, num_points: int = 2048, penetration_points: int = 256,
              sdf: SDFGrid | None = None) -> "Scene":
        """mesh: a watertight trimesh in metres, in the object's own frame. The sample and
        patches come from `points.prepare.prepare_object` (seed 0), the code path training
        and `generate` use, so region point ids agree with theirs. sdf: the object's grid
        when it is at hand (the object cache holds one for every library object); else it
        is built here (`objects.sdf.build_sdf_grid`)."""
        from pathlib import Path

        from regiongrasp_cli.mesh.load import LoadedMesh
        from regiongrasp_cli.points.prepare import prepare_object

        v = np.asarray(mesh.vertices, dtype=np.float64)
        f = np.asarray(mesh.faces, dtype=np.int64)
        loaded = LoadedMesh(path=Path(f"{object_id}.obj"), sha256="", vertices=v, faces=f, units="m", scale=1.0)
        prepared = prepare_object(loaded, num_points=num_points, seed=0)
        return cls.from_arrays(object_id, v, f, prepared.sample.points, prepared.sample.normals,
                               np.asarray(prepared.center_idx), penetration_points, prepared=prepared, sdf=sdf)

    @classmethod
    def from_arrays(cls, object_id: str, vertices: np.ndarray, faces: np.ndarray, sample_points: np.ndarray,
                    sample_normals: np.ndarray, center_idx: np.ndarray | None = None,
                    penetration_points: int = 256, prepared=None, sdf: SDFGrid | None = None) -> "Scene":
        """A scene from a mesh and a surface sample already made, in any one frame (metres):
        vertices (Vo, 3), faces (Fo, 3), sample_points / sample_normals (N, 3). `generate
        --refine` builds its scene this way in the model frame, from the sample it drew. sdf: the
        object's grid if at hand, else built here."""
        import trimesh

        from regiongrasp_cli.ops.fps import farthest_point_sample

        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)
        sample_points = np.asarray(sample_points, dtype=np.float32)  # the fits' dtype (an object frame)
        pts = torch.from_numpy(np.ascontiguousarray(sample_points))
        sub = farthest_point_sample(pts[None], min(penetration_points, len(pts)))[0]
        mesh = trimesh.Trimesh(v, f, process=False)
        centre = mesh.center_mass
        return cls(
            object_id=object_id,
            vertices=v,
            faces=f,
            sdf=(sdf if sdf is not None else build_sdf_grid(mesh)).with_gradient(),
            sample_points=np.asarray(sample_points),
            sample_normals=np.asarray(sample_normals),
            center_idx=np.zeros(0, np.int64) if center_idx is None else np.asarray(center_idx),
            points=pts[sub].clone(),
            centre=torch.tensor(np.asarray(centre), dtype=torch.float32),
            scale=float((v.max(0) - v.min(0)).max() / 2),
            prepared=prepared,
        )

    @cached_property
    def occupancy(self):
        """The object's 1 mm lattice occupancy for the volume filter
        (`metrics.penetration.ObjectOccupancy`, winding-number sign), built on first use and
        kept: `interpenetration_volume` would otherwise rebuild it for every candidate
        (about a second each), with the same count either way."""
        from regiongrasp_cli.metrics.penetration import ObjectOccupancy

        return ObjectOccupancy.build(self.vertices, self.faces, pitch=1e-3)

    @cached_property
    def mesh(self):
        """The object as a trimesh (not processed: the scene's own vertices and faces)."""
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    @cached_property
    def distance(self):
        """`geometry.distance.MeshDistance` of the object, its trees built once: the same values
        as `signed_distance(points, vertices, faces)`, bit for bit."""
        from regiongrasp_cli.geometry.distance import MeshDistance

        return MeshDistance(self.vertices, self.faces)

    @cached_property
    def sample_tree(self):
        """scipy cKDTree over `sample_points` (float64), built once."""
        from scipy.spatial import cKDTree

        return cKDTree(np.asarray(self.sample_points, dtype=np.float64))

    def target_ids(self, count: int) -> np.ndarray:
        """`count` target points spread over the surface: FPS over the N-point sample,
        deterministic (starts at index 0). (count,) indices into the sample."""
        from regiongrasp_cli.ops.fps import farthest_point_sample

        pts = torch.from_numpy(np.ascontiguousarray(self.sample_points))[None]
        return farthest_point_sample(pts, min(count, len(self.sample_points)))[0].numpy().astype(np.int64)

    def region(self, anchor: int, region_size: int):
        """The condition region (`points.region.Region`) around sample point `anchor`, made by
        `points.region.select_region` itself."""
        from regiongrasp_cli.points.region import select_region

        centre = tuple(float(x) for x in self.sample_points[anchor])
        return select_region(self.prepared, center=centre, region_size=region_size)
