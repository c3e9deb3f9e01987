"""What a run folder holds, as its writer takes it: one object, one region and K hands posed
in the input mesh's frame (the producer, `grasps.result.GraspSet.run_content`, converts)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from regiongrasp_cli.points.prepare import ObjectInput
from regiongrasp_cli.points.region import Region


@dataclass(frozen=True, eq=False)
class Hands:
    """K hands in the input mesh's frame.

    global_orient : (K, 3) and hand_pose : (K, 45) axis-angle (MANO layout); betas : (K, 10);
    transl : (K, 3) metres (mesh coordinates x unit scale); vertices : (K, V, 3) file units."""

    global_orient: np.ndarray
    hand_pose: np.ndarray
    betas: np.ndarray
    transl: np.ndarray
    vertices: np.ndarray

    def __len__(self) -> int:
        return len(self.vertices)


@dataclass(frozen=True, eq=False)
class RunContent:
    """One run folder's content.

    obj, region : the object as resampled and the condition region on it (metres, mesh frame)
    hand_id     : the hand model;  faces / sealed_faces : (F, 3) / (F', 3) hand faces
    vertex_sets : named hand vertex-id sets (thumb_pulp, tip_*, finger_*, palm, ...)
    hands       : the K grasps;  before_refine : the same grasps before `--refine`, or None
    metrics     : one dict per grasp (may be empty);  ranking : with `--top-k`, per grasp
                  {"sample_index", "score"}, else empty;  meta : run facts for grasps.json
    mano_fit    : MANO fitted to open-hand grasps: per grasp {"joint_error_mm",
                  "surface_error_mm"}, else empty
    """

    obj: ObjectInput
    region: Region
    hand_id: str
    hands: Hands
    faces: np.ndarray
    sealed_faces: np.ndarray
    vertex_sets: dict[str, np.ndarray]
    metrics: list[dict] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    ranking: list[dict] = field(default_factory=list)
    before_refine: Hands | None = None
    mano_fit: list[dict] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.hands)
