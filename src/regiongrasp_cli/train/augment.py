"""Rotation augmentation of training samples (`train.rotation`): each sample's object and grasp
turned together by one rotation about the object-centred origin, so the hand-object relation
is kept exactly and the model sees every pose of an object.

- "none": samples as stored (no random draws at all);
- "z": uniform angle about +z (the object library's up axis);
- "so3": uniform over all rotations.

What turns: the object points and normals, the patch centres and neighbourhoods (grouping is
rotation-equivariant, so this equals regrouping the turned cloud, up to ties) and the hand
(global orientation and translation, `turn_hands`). Region masks and region points are
point and patch ids, unchanged by a rotation: the region centre turns with its object.

Shapes: B batch, N object points, G patches, S patch size, V hand vertices, K objects,
Q rotations per object in a bank.
"""

from __future__ import annotations

import math

import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix, matrix_to_axis_angle, random_rotations
from regiongrasp_cli.train.config import ROTATION_MODES
from regiongrasp_cli.train.handspec import HandSpec, pose_rotmats

OBJECT_KEYS = ("obj_points", "obj_normals", "centers")  # (B, N | G, 3) batch entries that turn


def draw_rotations(mode: str, batch: int, generator: torch.Generator) -> torch.Tensor:
    """(B, 3, 3) float32 rotations of `mode` ("z" or "so3") from `generator`."""
    if mode == "so3":
        return random_rotations(batch, generator)
    if mode == "z":
        angle = 2.0 * math.pi * torch.rand(batch, generator=generator)
        c, s = torch.cos(angle), torch.sin(angle)
        zero, one = torch.zeros_like(c), torch.ones_like(c)
        return torch.stack([c, -s, zero, s, c, zero, zero, zero, one], dim=1).reshape(batch, 3, 3)
    raise InputError(f"rotation mode must be z or so3 to draw rotations, got {mode!r}")


def turn_hands(hand: HandSpec, rot: torch.Tensor, global_orient: torch.Tensor, hand_pose: torch.Tensor,
               betas: torch.Tensor, transl: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The parameters of hands moved by x -> rot @ x (about the origin).

    rot (B, 3, 3), global_orient (B, 3), hand_pose (B, 45), betas (B, nb), transl (B, 3) ->
    (global_orient (B, 3), transl (B, 3)). The orientation becomes rot @ R_global. A MANO-style
    layer turns the hand about its root joint, not the origin, and that joint moves with the
    betas, so the translation is the one that lays the turned hand (posed at zero translation)
    on rot @ the posed hand: the mean offset between the two, the same for every vertex. Any
    `HandSpec` layer serves; no joint positions are needed.
    """
    go = matrix_to_axis_angle(rot @ axis_angle_to_matrix(global_orient))
    posed = hand.vertices(pose_rotmats(global_orient, hand_pose), betas, transl)  # (B, V, 3)
    turned = hand.vertices(pose_rotmats(go, hand_pose), betas, torch.zeros_like(transl))  # (B, V, 3)
    return go, (posed @ rot.transpose(1, 2) - turned).mean(dim=1)


@torch.no_grad()
def rotate_batch(batch: dict, rot: torch.Tensor, hand: HandSpec) -> dict:
    """A training batch (`TrainingSet.batch`) with sample b turned by rot[b] (B, 3, 3): a new
    dict, the other entries shared."""
    out = dict(batch)
    for key in OBJECT_KEYS:
        out[key] = batch[key] @ rot.transpose(1, 2)
    out["neighborhoods"] = torch.einsum("bij,bgsj->bgsi", rot, batch["neighborhoods"])
    out["global_orient"], out["transl"] = turn_hands(hand, rot, batch["global_orient"], batch["hand_pose"],
                                                     batch["betas"], batch["transl"])
    return out


class RotationAugment:
    """The rotations of one training run, from its own seeded generator.

    bank = 0: a fresh rotation per sample each step. bank = Q > 0: per sample one of its
    object's Q fixed rotations (`bank_rotations` (K, Q, 3, 3), the same on every rank: drawn
    from `bank_seed`), so that a frozen O-Enc's tokens can be cached for each.
    """

    def __init__(self, mode: str, num_objects: int, bank: int = 0, *, seed: int = 0, bank_seed: int = 0):
        if mode not in ROTATION_MODES:
            raise InputError(f"train.rotation must be one of {', '.join(ROTATION_MODES)}, got {mode!r}")
        if bank < 0:
            raise InputError(f"train.rotation_bank must be >= 0, got {bank}")
        self.mode = mode
        self.generator = torch.Generator().manual_seed(seed)
        self.bank_rotations: torch.Tensor | None = None
        if mode != "none" and bank > 0:
            g = torch.Generator().manual_seed(bank_seed)
            self.bank_rotations = draw_rotations(mode, num_objects * bank, g).reshape(num_objects, bank, 3, 3)

    @property
    def active(self) -> bool:
        return self.mode != "none"

    def draw(self, object_index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """object_index (B,) -> (rotations (B, 3, 3) on the CPU, bank slots (B,) long or None)."""
        b = len(object_index)
        if self.bank_rotations is None:
            return draw_rotations(self.mode, b, self.generator), None
        slot = torch.randint(self.bank_rotations.shape[1], (b,), generator=self.generator)
        return self.bank_rotations[object_index.cpu(), slot], slot
