"""One generation run's result, held in the model frame (metres, object points' mean at 0)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from regiongrasp_cli.points.prepare import ObjectInput
from regiongrasp_cli.points.region import Region
from regiongrasp_cli.rundir.content import Hands, RunContent


@dataclass(frozen=True, eq=False)
class GraspSet:
    """K grasps of one object and region.

    global_orient : (K, 3) axis-angle     hand_pose : (K, 45) axis-angle, 15 joints
    betas         : (K, 10)               transl    : (K, 3) metres, model frame
    vertices      : (K, V, 3) metres, model frame
    faces         : (F, 3) hand faces;  sealed_faces : (F', 3) with the wrist closed
    vertex_sets   : named hand vertex-id sets (thumb_pulp, tip_*, finger_*, palm, ...)
    metrics       : one dict of values per grasp (may be empty dicts)
    meta          : run facts (version, command, seed, ...) written to grasps.json
    unrefined     : the same grasps before `--refine` (a GraspSet of the sampled hands), or None
    ranking       : with `--top-k`, per grasp {"sample_index": its index among the N sampled,
                    "score": its quality score} (rank order); else empty
    mano_fit      : with open-hand weights and `--hand mano` (`grasps.to_mano`), per grasp the
                    fit's {"joint_error_mm", "surface_error_mm"}; else empty
    """

    obj: ObjectInput
    region: Region
    hand_id: str
    global_orient: np.ndarray
    hand_pose: np.ndarray
    betas: np.ndarray
    transl: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    sealed_faces: np.ndarray
    vertex_sets: dict[str, np.ndarray]
    metrics: list[dict] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    unrefined: "GraspSet | None" = None
    ranking: list[dict] = field(default_factory=list)
    mano_fit: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        k = len(self.vertices)
        for name, width in (("global_orient", 3), ("hand_pose", 45), ("betas", 10), ("transl", 3)):
            value = getattr(self, name)
            if value.shape != (k, width):
                raise ValueError(f"{name} must be ({k}, {width}), got {value.shape}")
        if self.vertices.ndim != 3 or self.vertices.shape[2] != 3:
            raise ValueError(f"vertices must be (K, V, 3), got {self.vertices.shape}")
        if self.metrics and len(self.metrics) != k:
            raise ValueError(f"{len(self.metrics)} metric rows for {k} grasps")
        for name in ("ranking", "mano_fit"):
            rows = getattr(self, name)
            if rows and len(rows) != k:
                raise ValueError(f"{len(rows)} {name} rows for {k} grasps")
        if self.unrefined is not None and len(self.unrefined) != k:
            raise ValueError(f"{len(self.unrefined)} unrefined grasps for {k} grasps")

    def __len__(self) -> int:
        return len(self.vertices)

    def subset(self, ids) -> "GraspSet":
        """The grasps at `ids` (K',) in that order (metrics, ranking and unrefined follow)."""
        from dataclasses import replace

        ids = [int(i) for i in ids]
        return replace(
            self,
            global_orient=self.global_orient[ids], hand_pose=self.hand_pose[ids], betas=self.betas[ids],
            transl=self.transl[ids], vertices=self.vertices[ids],
            metrics=[self.metrics[i] for i in ids] if self.metrics else [],
            ranking=[self.ranking[i] for i in ids] if self.ranking else [],
            mano_fit=[self.mano_fit[i] for i in ids] if self.mano_fit else [],
            unrefined=None if self.unrefined is None else self.unrefined.subset(ids),
        )

    def vertices_file(self) -> np.ndarray:
        """(K, V, 3) hand vertices in the input file's own frame and units."""
        return self.obj.frame.to_file(self.vertices)

    def transl_mesh_frame(self) -> np.ndarray:
        """(K, 3) translation that poses the hand in the mesh's frame, in metres.

        Hand parameters cannot carry a unit scale, so they stay in metres: adding the frame
        offset to `transl` moves every vertex by it (the layer adds transl last)."""
        return self.transl + self.obj.frame.offset[None, :]

    def hands_mesh_frame(self) -> Hands:
        """The hands posed in the input mesh's frame (parameters in metres, vertices in file units)."""
        return Hands(self.global_orient, self.hand_pose, self.betas, self.transl_mesh_frame(), self.vertices_file())

    def run_content(self) -> RunContent:
        """What the run folder of these grasps holds (`rundir.write.write_run` writes it)."""
        return RunContent(
            obj=self.obj, region=self.region, hand_id=self.hand_id, hands=self.hands_mesh_frame(),
            faces=self.faces, sealed_faces=self.sealed_faces, vertex_sets=self.vertex_sets,
            metrics=self.metrics, meta=self.meta, ranking=self.ranking, mano_fit=self.mano_fit,
            before_refine=None if self.unrefined is None else self.unrefined.hands_mesh_frame(),
        )
