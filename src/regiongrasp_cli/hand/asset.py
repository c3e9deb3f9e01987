"""`HandAsset`: one hand model's arrays (MANO's fields plus derived sets), and `load_hand`.

Assets are stored as .npz files read with `allow_pickle=False`. Keys: the core arrays
(v_template, faces, weights, j_regressor, shapedirs, parents, optional posedirs), the derived
ones (sealed_faces, tip_vertex_ids, joint_axes, joint_limits, capsule_radii), vertex sets as
`vs__<name>`, named poses as `pose__<name>` (48,), and `hand_id` / `source` strings.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import check_npz

OPEN_HAND = Path(__file__).resolve().parent / "assets" / "open_hand.npz"
OPEN_HAND_ID = "open-hand-v1"
REQUIRED_SETS = ("thumb_pulp", "tip_thumb", "tip_index", "tip_middle", "tip_ring", "tip_little", "palm", "wrist_loop")


@dataclass(frozen=True, eq=False)
class HandAsset:
    """A MANO-layout hand: V vertices, 16 joints, K shape coefficients, template frame in metres.

    v_template (V, 3); faces (F, 3); sealed_faces (F', 3) watertight; weights (V, 16);
    j_regressor (16, V); shapedirs (V, 3, K); parents (16,); posedirs (V, 3, 135) or None;
    tip_vertex_ids (5,) thumb, index, middle, ring, little; joint_axes (15, 3, 3) rows
    (flexion, abduction, twist); joint_limits (15, 3, 2) radians; capsule_radii (15,);
    vertex_sets name -> vertex ids; poses name -> (48,) [global_orient, hand_pose].
    """

    hand_id: str
    v_template: np.ndarray
    faces: np.ndarray
    sealed_faces: np.ndarray
    weights: np.ndarray
    j_regressor: np.ndarray
    shapedirs: np.ndarray
    parents: np.ndarray
    tip_vertex_ids: np.ndarray
    joint_axes: np.ndarray
    joint_limits: np.ndarray
    capsule_radii: np.ndarray
    vertex_sets: dict[str, np.ndarray] = field(default_factory=dict)
    poses: dict[str, np.ndarray] = field(default_factory=dict)
    posedirs: np.ndarray | None = None
    source: str = ""

    @property
    def num_vertices(self) -> int:
        return int(self.v_template.shape[0])

    @property
    def num_betas(self) -> int:
        return int(self.shapedirs.shape[-1])

    @property
    def template_joints(self) -> np.ndarray:
        """(16, 3) rest joints of the template."""
        return self.j_regressor @ self.v_template

    @classmethod
    def from_arrays(cls, arrays: dict, hand_id: str | None = None, source: str | None = None) -> "HandAsset":
        """Build from the npz layout (see the module docstring)."""
        get = lambda k: np.asarray(arrays[k])  # noqa: E731
        missing = [k for k in ("v_template", "faces", "sealed_faces", "weights", "j_regressor", "shapedirs",
                               "parents", "tip_vertex_ids", "joint_axes", "joint_limits", "capsule_radii")
                   if k not in arrays]
        if missing:
            raise InputError(f"hand asset is missing {', '.join(missing)}")
        sets = {k[4:]: np.asarray(arrays[k], dtype=np.int64) for k in arrays if k.startswith("vs__")}
        poses = {k[6:]: np.asarray(arrays[k], dtype=np.float32) for k in arrays if k.startswith("pose__")}
        lacking = [s for s in REQUIRED_SETS if s not in sets]
        if lacking:
            raise InputError(f"hand asset is missing the vertex sets {', '.join(lacking)}")
        return cls(
            hand_id=str(hand_id if hand_id is not None else get("hand_id")),
            v_template=get("v_template").astype(np.float32),
            faces=get("faces").astype(np.int64),
            sealed_faces=get("sealed_faces").astype(np.int64),
            weights=get("weights").astype(np.float32),
            j_regressor=get("j_regressor").astype(np.float32),
            shapedirs=get("shapedirs").astype(np.float32),
            parents=get("parents").astype(np.int64),
            tip_vertex_ids=get("tip_vertex_ids").astype(np.int64),
            joint_axes=get("joint_axes").astype(np.float32),
            joint_limits=get("joint_limits").astype(np.float32),
            capsule_radii=get("capsule_radii").astype(np.float32),
            vertex_sets=sets,
            poses=poses,
            posedirs=get("posedirs").astype(np.float32) if "posedirs" in arrays else None,
            source=str(source if source is not None else (get("source") if "source" in arrays else "")),
        )

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The npz layout of this asset."""
        out = dict(
            hand_id=np.asarray(self.hand_id), source=np.asarray(self.source),
            v_template=self.v_template, faces=self.faces, sealed_faces=self.sealed_faces,
            weights=self.weights, j_regressor=self.j_regressor, shapedirs=self.shapedirs,
            parents=self.parents, tip_vertex_ids=self.tip_vertex_ids, joint_axes=self.joint_axes,
            joint_limits=self.joint_limits, capsule_radii=self.capsule_radii,
        )
        if self.posedirs is not None:
            out["posedirs"] = self.posedirs
        out.update({f"vs__{k}": v for k, v in self.vertex_sets.items()})
        out.update({f"pose__{k}": v for k, v in self.poses.items()})
        return out

    def facts(self) -> dict:
        """Plain facts for people and JSON: sizes, extents, set sizes."""
        v = self.v_template
        return {
            "hand_id": self.hand_id,
            "num_vertices": self.num_vertices,
            "num_faces": int(len(self.faces)),
            "num_sealed_faces": int(len(self.sealed_faces)),
            "num_joints": 16,
            "num_betas": self.num_betas,
            "pose_correctives": self.posedirs is not None,
            "extent_m": [round(float(x), 4) for x in (v.max(0) - v.min(0))],
            "vertex_sets": {k: int(len(s)) for k, s in sorted(self.vertex_sets.items())},
            "poses": sorted(self.poses),
            "source": self.source,
        }


def read_asset(path: str | os.PathLike) -> HandAsset:
    """Load an asset npz (no pickles)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"hand asset not found: {path}")
    check_npz(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # zipfile, zlib and numpy raise their own types; pickles are refused
        raise InputError(f"cannot read hand asset {path}: {type(exc).__name__}: {exc}") from None
    return HandAsset.from_arrays(arrays)


def write_asset(asset: HandAsset, path: str | os.PathLike) -> Path:
    """Write an asset npz atomically (temp file + rename)."""
    from regiongrasp_cli.outputs import atomic_savez

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_savez(path, asset.to_arrays(), mode=0o644)
    return path
