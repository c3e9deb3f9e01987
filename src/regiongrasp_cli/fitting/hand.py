"""The hand as the fitting sees it: model, vertex index sets, limits and grasp pre-shapes.

Built once per hand asset (`FitHand.from_asset`); the synthesiser and `generate --refine`
both fit it with `fitting.optimise`. Grasp types are pre-shapes blended from the asset's
named poses (rest, fist, pinch):

- power:     all four fingers flexed well (they wrap), thumb opposed and abducted;
- precision: fingers lightly flexed (pads forward), thumb opposed;
- pinch:     index flexed towards the thumb, the other fingers curled out of the way.
They only seed the synthesiser's optimiser (and serve as its pose prior), so rough values
are enough.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from regiongrasp_cli.fitting.energies import HandSets

GRASP_TYPES = ("power", "precision", "pinch")

# Each pre-shape is a blend of the asset's named poses (`hand.poses`): weights on
# (rest, fist, pinch) hand_pose vectors. Blending axis-angle vectors is approximate but the
# joints turn mostly about one axis, and these only seed the optimiser.
_BLENDS: dict[str, tuple[float, float, float]] = {
    "power": (0.4, 0.45, 0.0),
    "precision": (0.3, 0.0, 0.5),
    "pinch": (0.0, 0.0, 0.8),
}


def preshape_pose(asset, name: str) -> np.ndarray:
    """(45,) hand_pose of grasp type `name` for a hand asset."""
    w = _BLENDS[name]
    poses = [np.asarray(asset.poses[k], dtype=np.float64)[3:] for k in ("rest", "fist", "pinch")]
    return sum(wi * p for wi, p in zip(w, poses))


def segment_index(segment_of: np.ndarray, ids: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Group vertex ids by the hand segment (joint 0..S-1) each is skinned mostly to.

    segment_of (n,) int, ids (n,) long -> ids (S, M) long padded with ids[0], mask (S, M) bool;
    S = 1 + the largest segment, M = the largest group."""
    groups = [np.nonzero(segment_of == s)[0] for s in range(int(segment_of.max()) + 1)]
    m = max(len(g) for g in groups)
    out = torch.full((len(groups), m), int(ids[0]), dtype=torch.long)
    mask = torch.zeros((len(groups), m), dtype=torch.bool)
    for s, g in enumerate(groups):
        out[s, : len(g)] = ids[torch.as_tensor(g, dtype=torch.long)]
        mask[s, : len(g)] = True
    return out, mask


@dataclass(frozen=True, eq=False)
class FitHand:
    """model : HandModel; faces (F, 3) long; sealed_faces (F', 3); sets : HandSets;
    palm : (n,) long; axes (15, 3, 3) and limits (15, 3, 2) radians from the asset;
    type_poses (T, 45) the grasp pre-shapes; hand_id; vertex_sets: the asset's sets;
    capsule_radii (15,) for self-penetration; segments (V,) each vertex's dominant joint;
    num_betas: coefficients of the asset's shape space (0: none)."""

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
    capsule_radii: torch.Tensor = None
    segments: np.ndarray = None
    grasp_types: tuple[str, ...] = GRASP_TYPES
    num_betas: int = 0

    @classmethod
    def from_asset(cls, asset, penetration_stride: int = 3) -> "FitHand":
        from regiongrasp_cli.hand import HandModel
        from regiongrasp_cli.hand.limits import pose_from_angles

        model = HandModel(asset)
        vs = {k: torch.as_tensor(np.asarray(v), dtype=torch.long) for k, v in asset.vertex_sets.items()}
        tips = tuple(vs[f"tip_{f}"] for f in ("thumb", "index", "middle", "ring", "little"))
        # Thumb pad: the pulp set (palmar distal segment) is the thumb's contact patch.
        tips = (vs["thumb_pulp"],) + tips[1:]
        sub = torch.arange(0, asset.num_vertices, penetration_stride)
        segments = np.asarray(asset.weights).argmax(1)
        query = torch.unique(torch.cat([sub, vs["thumb_pulp"], *tips]))
        seg_ids, seg_mask = segment_index(segments[query.numpy()], query)
        sets = HandSets(thumb_pulp=vs["thumb_pulp"], tips=tips, sub=sub, self_pairs=torch.zeros(0, 2, dtype=torch.long),
                        segment_ids=seg_ids, segment_mask=seg_mask)
        axes = torch.as_tensor(np.asarray(asset.joint_axes), dtype=torch.float32)
        limits = torch.as_tensor(np.asarray(asset.joint_limits), dtype=torch.float32)
        type_poses = torch.as_tensor(np.stack([preshape_pose(asset, t) for t in GRASP_TYPES]), dtype=torch.float32)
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
            capsule_radii=torch.as_tensor(np.asarray(asset.capsule_radii), dtype=torch.float32),
            segments=segments,
            num_betas=int(asset.num_betas),
        )

    def limit_fn(self, hand_pose: torch.Tensor) -> torch.Tensor:
        """(B, 45) -> (B,) radians outside the anatomical limits."""
        from regiongrasp_cli.hand.limits import joint_limit_violation

        return joint_limit_violation(hand_pose, self.axes, self.limits)

    def self_pen_fn(self, joints: torch.Tensor) -> torch.Tensor:
        """(B, 21, 3) -> (B,) metres of finger capsule overlap."""
        from regiongrasp_cli.hand.self_contact import finger_penetration

        return finger_penetration(joints, self.capsule_radii)

    def clamp_pose(self, hand_pose: torch.Tensor) -> torch.Tensor:
        """Project poses into the limits (per-axis angles clamped): (B, 45) -> (B, 45)."""
        from regiongrasp_cli.hand.limits import clamp_pose

        return clamp_pose(hand_pose, self.axes, self.limits)
