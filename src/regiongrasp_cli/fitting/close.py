"""Closing phase after the optimisation: fingers flex until they touch (GraspIt's auto-grasp,
DexGraspNet's squeeze before its grip test).

Shape letters: B hands, S = 16 hand segments (0 the palm, 1..15 the phalanges), M vertices
of one segment (padded), J = 15 finger joints.

Each finger is a chain of three joints (segments j = joint + 1). In small steps of
`step_rad` every moving joint's flexion angle grows (towards the fist, the closing
direction of every finger joint of the asset) until

- a segment of that joint or of one distal to it touches the object (signed distance of
  its nearest vertex, from the object's SDF grid, at most `touch_m`): the joint stops for
  good (a finger whose fingertip touches stops whole; one touching with a proximal phalanx
  keeps curling its distal joints until they touch, as in GraspIt);
- or its upper flexion limit stops it;
- or `max_steps` steps have been taken.
A finger already touching at the start therefore does not move. Everything is batched in
torch over hands and segments, without gradient, and deterministic (no randomness).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from regiongrasp_cli.objects.sdf import query_sdf

# segments (= joint + 1) of each finger, proximal to distal (the asset's joint order)
FINGER_CHAINS = {"index": (1, 2, 3), "middle": (4, 5, 6), "little": (7, 8, 9), "ring": (10, 11, 12),
                 "thumb": (13, 14, 15)}


@dataclass(frozen=True)
class CloseConfig:
    """step_rad: flexion per step (0.02 rad moves a fingertip 8 cm from the knuckle by 1.6
    mm, so a link stops within about a step of the surface); max_steps: at most this many
    (0.8 rad in all); touch_m: a segment touches at signed distance <= 1 mm; thumb: whether
    the thumb closes too (the thumb is placed on its target region by the optimiser; see
    the synthesiser's measurements for the choice); stride: every stride-th vertex of a
    segment is queried (the segments are dense: 80-120 vertices each)."""

    step_rad: float = 0.02
    max_steps: int = 40
    touch_m: float = 0.001
    thumb: bool = False
    stride: int = 2


@dataclass(frozen=True, eq=False)
class ClosedGrasps:
    """hand_pose (B, 45) after closing; steps (B, 15) steps each joint moved; touching (B, 16)
    segments touching at the end."""

    hand_pose: torch.Tensor
    steps: torch.Tensor
    touching: torch.Tensor


def segment_vertices(segments: np.ndarray, stride: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    """Every stride-th vertex of each segment: segments (V,) dominant joint per vertex ->
    ids (S, M) long padded with the segment's first vertex, mask (S, M) bool."""
    groups = [np.flatnonzero(segments == s)[::stride] for s in range(int(segments.max()) + 1)]
    m = max(len(g) for g in groups)
    ids = torch.zeros((len(groups), m), dtype=torch.long)
    mask = torch.zeros((len(groups), m), dtype=torch.bool)
    for s, g in enumerate(groups):
        ids[s, : len(g)] = torch.as_tensor(g, dtype=torch.long)
        ids[s, len(g):] = int(g[0]) if len(g) else 0
        mask[s, : len(g)] = True
    return ids, mask


def _distal_blocks(num_joints: int, fingers: dict) -> torch.Tensor:
    """(J, S) bool: joint j is blocked when segment s touches (s is joint j's own segment or
    one distal to it in the same finger)."""
    out = torch.zeros((num_joints, num_joints + 1), dtype=torch.bool)
    for chain in fingers.values():
        for k, seg in enumerate(chain):
            out[seg - 1, list(chain[k:])] = True
    return out


@torch.no_grad()
def close_fingers(hand, sdf, global_orient: torch.Tensor, hand_pose: torch.Tensor, transl: torch.Tensor,
                  betas: torch.Tensor | None = None, config: CloseConfig = CloseConfig()) -> ClosedGrasps:
    """Close B hands' fingers onto an object. hand: `fitting.hand.FitHand`; sdf: the object's
    `objects.sdf.SDFGrid`; global_orient (B, 3), hand_pose (B, 45), transl (B, 3), betas
    (B, K) or None. Joints that never move keep their hand_pose values exactly."""
    from regiongrasp_cli.hand.limits import joint_angles, pose_from_angles

    bsz = hand_pose.shape[0]
    ids, mask = segment_vertices(np.asarray(hand.segments), config.stride)  # (S, M)
    fingers = {k: v for k, v in FINGER_CHAINS.items() if config.thumb or k != "thumb"}
    nj = hand.axes.shape[0]
    blocks = _distal_blocks(nj, fingers).to(torch.float32)  # (J, S)
    enabled = torch.zeros(nj, dtype=torch.bool)
    for chain in fingers.values():
        enabled[[s - 1 for s in chain]] = True
    ang = joint_angles(hand_pose, hand.axes).clone()  # (B, J, 3)
    upper = hand.limits[:, 0, 1].to(ang)  # (J,) flexion upper limits
    stopped = ~enabled.expand(bsz, nj).clone()
    steps = torch.zeros((bsz, nj), dtype=torch.long)
    pose = hand_pose
    touching = torch.zeros((bsz, ids.shape[0]), dtype=torch.bool)
    for step in range(config.max_steps + 1):
        pose = pose_from_angles(ang, hand.axes).reshape(bsz, -1)
        moved = (steps > 0).repeat_interleave(3, dim=1)  # (B, 45)
        pose = torch.where(moved, pose, hand_pose)
        out = hand.model(global_orient=global_orient, hand_pose=pose, betas=betas, transl=transl)
        sd = query_sdf(sdf, out.vertices[:, ids.reshape(-1)]).reshape(bsz, *ids.shape)  # (B, S, M)
        seg_min = torch.where(mask, sd, torch.full_like(sd, float("inf"))).amin(-1)  # (B, S)
        touching = seg_min <= config.touch_m
        stopped |= (touching.to(torch.float32) @ blocks.T) > 0
        stopped |= ang[..., 0] >= upper - 1e-6
        if step == config.max_steps or bool(stopped.all()):
            break
        move = ~stopped
        ang[..., 0] = torch.where(move, torch.minimum(ang[..., 0] + config.step_rad, upper), ang[..., 0])
        steps += move.long()
    return ClosedGrasps(hand_pose=pose, steps=steps, touching=touching)
