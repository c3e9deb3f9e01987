"""The hand as the synthesiser sees it: model, vertex index sets, limits and grasp pre-shapes.

Built once per hand asset (`SynthHand.from_asset`). Grasp types are pre-shapes given as
per-joint (flexion, abduction, twist) angles in degrees and turned into MANO-layout
`hand_pose` vectors with the asset's joint axes (`hand.limits.pose_from_angles`):

- power:     all four fingers flexed well (they wrap), thumb opposed and abducted;
- precision: fingers lightly flexed (pads forward), thumb opposed;
- pinch:     index flexed towards the thumb, the other fingers curled out of the way.
They only seed the optimiser (and serve as its pose prior), so rough values are enough.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from regiongrasp_cli.synth.energies import HandSets

GRASP_TYPES = ("power", "precision", "pinch")

# (flexion, abduction, twist) degrees for the three joints of each finger, proximal first.
_PRESHAPES: dict[str, dict[str, tuple]] = {
    "power": {
        "index": ((40, 0, 0), (45, 0, 0), (25, 0, 0)),
        "middle": ((40, 0, 0), (45, 0, 0), (25, 0, 0)),
        "ring": ((40, 0, 0), (45, 0, 0), (25, 0, 0)),
        "little": ((40, 0, 0), (45, 0, 0), (25, 0, 0)),
        "thumb": ((25, 30, 20), (15, 0, 0), (15, 0, 0)),
    },
    "precision": {
        "index": ((30, 0, 0), (30, 0, 0), (15, 0, 0)),
        "middle": ((30, 0, 0), (30, 0, 0), (15, 0, 0)),
        "ring": ((35, 0, 0), (35, 0, 0), (15, 0, 0)),
        "little": ((35, 0, 0), (35, 0, 0), (15, 0, 0)),
        "thumb": ((25, 25, 25), (15, 0, 0), (10, 0, 0)),
    },
    "pinch": {
        "index": ((35, 0, 0), (35, 0, 0), (15, 0, 0)),
        "middle": ((45, 0, 0), (55, 0, 0), (30, 0, 0)),
        "ring": ((55, 0, 0), (70, 0, 0), (40, 0, 0)),
        "little": ((60, 0, 0), (75, 0, 0), (40, 0, 0)),
        "thumb": ((30, 20, 25), (15, 0, 0), (15, 0, 0)),
    },
}
_FINGER_JOINTS = {"index": (1, 2, 3), "middle": (4, 5, 6), "little": (7, 8, 9), "ring": (10, 11, 12), "thumb": (13, 14, 15)}


def preshape_angles(name: str) -> np.ndarray:
    """(15, 3) radians, joints 1-15 in MANO order, for grasp type `name`."""
    out = np.zeros((15, 3))
    for finger, joints in _FINGER_JOINTS.items():
        for j, ang in zip(joints, _PRESHAPES[name][finger]):
            out[j - 1] = np.radians(ang)
    return out


@dataclass(frozen=True, eq=False)
class SynthHand:
    """model : HandModel; faces (F, 3) long; sealed_faces (F', 3); sets : HandSets;
    palm : (n,) long; axes (15, 3, 3) and limits (15, 3, 2) radians from the asset;
    type_poses (T, 45) the grasp pre-shapes; hand_id; vertex_sets: the asset's sets."""

    model: torch.nn.Module
    faces: torch.Tensor
    sealed_faces: torch.Tensor
    sets: HandSets
    palm: torch.Tensor
    axes: torch.Tensor
    limits: torch.Tensor
    type_poses: torch.Tensor
    hand_id: str
    vertex_sets: dict = field(repr=False)
    grasp_types: tuple[str, ...] = GRASP_TYPES

    @classmethod
    def from_asset(cls, asset, penetration_stride: int = 2) -> "SynthHand":
        from regiongrasp_cli.hand import HandModel
        from regiongrasp_cli.hand.limits import pose_from_angles

        model = HandModel(asset)
        vs = {k: torch.as_tensor(np.asarray(v), dtype=torch.long) for k, v in asset.vertex_sets.items()}
        tips = tuple(vs[f"tip_{f}"] for f in ("thumb", "index", "middle", "ring", "little"))
        # Thumb pad: the pulp set (palmar distal segment) is the thumb's contact patch.
        tips = (vs["thumb_pulp"],) + tips[1:]
        sub = torch.arange(0, asset.num_vertices, penetration_stride)
        sets = HandSets(thumb_pulp=vs["thumb_pulp"], tips=tips, sub=sub, self_pairs=torch.zeros(0, 2, dtype=torch.long))
        axes = torch.as_tensor(np.asarray(asset.joint_axes), dtype=torch.float32)
        limits = torch.as_tensor(np.asarray(asset.joint_limits), dtype=torch.float32)
        angles = torch.as_tensor(np.stack([preshape_angles(t) for t in GRASP_TYPES]), dtype=torch.float32)
        type_poses = pose_from_angles(angles, axes)
        return cls(
            model=model,
            faces=model.faces,
            sealed_faces=model.sealed_faces,
            sets=sets,
            palm=vs["palm"],
            axes=axes,
            limits=limits,
            type_poses=type_poses,
            hand_id=asset.hand_id,
            vertex_sets={k: np.asarray(v) for k, v in asset.vertex_sets.items()},
        )

    def limit_fn(self, hand_pose: torch.Tensor) -> torch.Tensor:
        """(B, 45) -> (B,) radians outside the anatomical limits."""
        from regiongrasp_cli.hand.limits import joint_limit_violation

        return joint_limit_violation(hand_pose, self.axes, self.limits)

    def self_pen_fn(self, joints: torch.Tensor) -> torch.Tensor:
        """(B, 21, 3) -> (B,) metres of finger capsule overlap."""
        from regiongrasp_cli.hand import self_contact

        return self_contact.self_penetration(joints, self.model.capsule_radii if hasattr(self.model, "capsule_radii") else None)

    def clamp_pose(self, hand_pose: torch.Tensor) -> torch.Tensor:
        """Project poses into the limits (per-axis angles clamped): (B, 45) -> (B, 45)."""
        from regiongrasp_cli.hand.limits import joint_angles, pose_from_angles

        ang = joint_angles(hand_pose, self.axes)
        lim = self.limits.to(ang)
        ang = torch.minimum(torch.maximum(ang, lim[..., 0]), lim[..., 1])
        return pose_from_angles(ang, self.axes)
