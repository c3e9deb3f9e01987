"""`HandModel`: a hand asset's arrays as torch buffers, posed by the pure functions in `lbs`.

Parameters follow MANO's layout: `global_orient` (B, 3) and `hand_pose` (B, 45) axis-angle
(15 joints in MANO order, hand_pose = 0 is the asset's zero pose: the flat hand for the open
hand; MANO's template for MANO, i.e. `flat_hand_mean=True`), `betas` (B, K <= num_betas),
`transl` (B, 3) in metres. The same rotations can be given as matrices through `rotmats`.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand import lbs
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix


@dataclass(frozen=True)
class HandOutput:
    """A batch of posed hands.

    vertices: (B, V, 3) metres (may be a strided view: use .reshape, not .view).
    joints: (B, 21, 3): the 16 skeleton joints, then fingertips thumb, index, middle, ring, little.
    transforms: (B, 16, 4, 4) world transforms of the joints: rotation accumulated along the
        chain (template axes at rest), translation the posed joint position (transl included).
        A rest-pose point p skinned to joint j lands at transforms[:, j] @ [p - J_j; 1].
    """

    vertices: torch.Tensor
    joints: torch.Tensor
    transforms: torch.Tensor


def _check(name: str, x: torch.Tensor | None, width: int | None, batch: int | None) -> None:
    if x is None:
        return
    if not isinstance(x, torch.Tensor):
        raise InputError(f"{name} must be a torch.Tensor, got {type(x).__name__}")
    if x.dim() != 2 or (width is not None and x.shape[1] != width):
        want = f"(B, {width})" if width is not None else "(B, K)"
        raise InputError(f"{name} must have shape {want}, got {tuple(x.shape)}")
    if batch is not None and x.shape[0] != batch:
        raise InputError(f"{name} has batch size {x.shape[0]}, expected {batch}")
    if not x.is_floating_point():
        raise InputError(f"{name} must be a floating-point tensor, got {x.dtype}")


class HandModel(nn.Module):
    """Linear blend skinning of one hand asset (`HandAsset`), batched and differentiable.

    Buffers: v_template (V, 3), shapedirs (V, 3, K), j_regressor (16, V), weights (V, 16),
    posedirs (V, 3, 135) when the asset has pose correctives, faces (F, 3) and sealed_faces
    (F', 3) long, tip_vertex_ids (5,) long, joint_axes (15, 3, 3), joint_limits (15, 3, 2),
    capsule_radii (15,).
    """

    def __init__(self, asset) -> None:
        super().__init__()
        self.hand_id: str = asset.hand_id
        self.parents: tuple[int, ...] = tuple(int(p) for p in asset.parents)
        self.num_betas: int = int(asset.shapedirs.shape[-1])
        f32 = torch.float32
        self.register_buffer("v_template", torch.as_tensor(asset.v_template, dtype=f32))
        self.register_buffer("shapedirs", torch.as_tensor(asset.shapedirs, dtype=f32))
        self.register_buffer("j_regressor", torch.as_tensor(asset.j_regressor, dtype=f32))
        self.register_buffer("weights", torch.as_tensor(asset.weights, dtype=f32))
        posedirs = None if asset.posedirs is None else torch.as_tensor(asset.posedirs, dtype=f32)
        self.register_buffer("posedirs", posedirs)
        self.register_buffer("faces", torch.as_tensor(asset.faces, dtype=torch.long))
        self.register_buffer("sealed_faces", torch.as_tensor(asset.sealed_faces, dtype=torch.long))
        self.register_buffer("tip_vertex_ids", torch.as_tensor(asset.tip_vertex_ids, dtype=torch.long))
        self.register_buffer("joint_axes", torch.as_tensor(asset.joint_axes, dtype=f32))
        self.register_buffer("joint_limits", torch.as_tensor(asset.joint_limits, dtype=f32))
        self.register_buffer("capsule_radii", torch.as_tensor(asset.capsule_radii, dtype=f32))

    @property
    def num_vertices(self) -> int:
        return int(self.v_template.shape[0])

    def limit_violation(self, hand_pose: torch.Tensor) -> torch.Tensor:
        """(B, 45) -> (B,) radians outside this hand's joint limits (`limits.joint_limit_violation`)."""
        from regiongrasp_cli.hand.limits import joint_limit_violation

        return joint_limit_violation(hand_pose, self.joint_axes, self.joint_limits)

    def finger_penetration(self, joints: torch.Tensor) -> torch.Tensor:
        """(B, 21, 3) posed joints -> (B,) metres of capsule overlap between fingers
        (`self_contact.finger_penetration`)."""
        from regiongrasp_cli.hand.self_contact import finger_penetration

        return finger_penetration(joints, self.capsule_radii)

    def forward(
        self,
        global_orient: torch.Tensor | None = None,
        hand_pose: torch.Tensor | None = None,
        betas: torch.Tensor | None = None,
        transl: torch.Tensor | None = None,
        *,
        rotmats: torch.Tensor | None = None,
    ) -> HandOutput:
        """Pose a batch of hands.

        Args:
            global_orient: (B, 3) axis-angle of the wrist, about the wrist joint; None = 0.
            hand_pose: (B, 45) axis-angle of joints 1-15 in MANO order; None = 0.
            betas: (B, K) with K <= num_betas, or (1, K) shared by the batch; None = the template.
            transl: (B, 3) metres added to every vertex and joint; None = 0.
            rotmats: (B, 16, 3, 3) local rotations, global orientation first; replaces
                global_orient and hand_pose (give one or the other).
        Returns:
            HandOutput with vertices (B, V, 3), joints (B, 21, 3), transforms (B, 16, 4, 4).
        """
        rotmats = self._rotmats(global_orient, hand_pose, betas, transl, rotmats)
        bsz = rotmats.shape[0]
        _check("betas", betas, None, None if betas is not None and betas.shape[0] == 1 else bsz)
        if betas is not None and betas.shape[1] > self.num_betas:
            raise InputError(f"betas has {betas.shape[1]} coefficients, this hand has {self.num_betas}")
        _check("transl", transl, 3, bsz)
        like = dict(dtype=rotmats.dtype, device=rotmats.device)
        posedirs = None if self.posedirs is None else self.posedirs.to(**like)
        vertices, joints, world = lbs.lbs(
            rotmats,
            None if betas is None else betas.to(**like),
            self.v_template.to(**like),
            self.shapedirs.to(**like),
            self.j_regressor.to(**like),
            self.weights.to(**like),
            self.parents,
            posedirs,
        )
        tips = vertices[:, self.tip_vertex_ids.to(rotmats.device)]  # (B, 5, 3)
        joints = torch.cat([joints, tips], dim=1)
        if transl is not None:
            t = transl.to(**like)
            vertices = vertices + t[:, None]
            joints = joints + t[:, None]
            world = torch.cat([world[..., :3, :3], (world[..., :3, 3] + t[:, None])[..., None]], dim=-1)
            world = torch.cat([world, world.new_tensor([0.0, 0.0, 0.0, 1.0]).expand(bsz, world.shape[1], 1, 4)], dim=-2)
        return HandOutput(vertices=vertices, joints=joints, transforms=world)

    def _rotmats(self, global_orient, hand_pose, betas, transl, rotmats) -> torch.Tensor:
        if rotmats is not None:
            if global_orient is not None or hand_pose is not None:
                raise InputError("give either rotmats or global_orient/hand_pose, not both")
            if not isinstance(rotmats, torch.Tensor) or rotmats.dim() != 4 or tuple(rotmats.shape[1:]) != (16, 3, 3):
                shape = tuple(rotmats.shape) if isinstance(rotmats, torch.Tensor) else type(rotmats).__name__
                raise InputError(f"rotmats must have shape (B, 16, 3, 3), got {shape}")
            if not rotmats.is_floating_point():
                raise InputError(f"rotmats must be a floating-point tensor, got {rotmats.dtype}")
            return rotmats
        given = [x for x in (global_orient, hand_pose, betas, transl) if isinstance(x, torch.Tensor)]
        bsz = given[0].shape[0] if given else 1
        ref = given[0] if given else self.v_template
        like = dict(dtype=ref.dtype if ref.is_floating_point() else torch.float32, device=ref.device)
        _check("global_orient", global_orient, 3, bsz)
        _check("hand_pose", hand_pose, 45, bsz)
        go = torch.zeros(bsz, 3, **like) if global_orient is None else global_orient
        hp = torch.zeros(bsz, 45, **like) if hand_pose is None else hand_pose.to(dtype=go.dtype, device=go.device)
        axis_angle = torch.cat([go[:, None], hp.reshape(bsz, 15, 3)], dim=1)  # (B, 16, 3)
        return axis_angle_to_matrix(axis_angle)
