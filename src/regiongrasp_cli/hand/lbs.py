"""Linear blend skinning in small pure functions: shape blend, joint regression, kinematics, skinning.

The split follows smplx's `lbs.py`; the module `HandModel` only holds the arrays and calls these.
Every function is batched, differentiable, and keeps the device and dtype of its inputs.

Shapes: B batch, V vertices, J joints (16), K shape coefficients (betas), P pose features.

Conventions (the MANO / SMPL ones):
- A joint rotation acts about the joint's rest position, in axes that coincide with the
  template's axes at rest (there are no per-bone frames): the world transform of joint j is
  G_j = G_parent(j) @ [R_j | J_j - J_parent(j)], with G_0 = [R_0 | J_0].
- A rest-pose point p skinned to joint j moves to G_j @ [p - J_j; 1].
"""

from __future__ import annotations

from functools import lru_cache

import torch


def blend_shapes(betas: torch.Tensor, shapedirs: torch.Tensor) -> torch.Tensor:
    """Per-vertex offsets of a linear shape space.

    Args:
        betas: (B, K) shape coefficients, K <= shapedirs.shape[-1].
        shapedirs: (V, 3, K') shape directions.
    Returns:
        (B, V, 3) offsets to add to the template.
    """
    k = betas.shape[-1]
    return torch.einsum("bk,vck->bvc", betas, shapedirs[..., :k])


def pose_features(rotmats: torch.Tensor) -> torch.Tensor:
    """MANO's pose-corrective features: (R_j - I) of the 15 non-root joints, flattened.

    Args:
        rotmats: (B, J, 3, 3) local rotations, root first.
    Returns:
        (B, 9 * (J - 1)).
    """
    eye = torch.eye(3, dtype=rotmats.dtype, device=rotmats.device)
    return (rotmats[:, 1:] - eye).flatten(1)


def pose_blend_shapes(rotmats: torch.Tensor, posedirs: torch.Tensor) -> torch.Tensor:
    """Pose-corrective offsets (MANO's posedirs).

    Args:
        rotmats: (B, J, 3, 3) local rotations, root first.
        posedirs: (V, 3, P) with P = 9 * (J - 1).
    Returns:
        (B, V, 3).
    """
    return torch.einsum("bp,vcp->bvc", pose_features(rotmats), posedirs)


def vertices_to_joints(j_regressor: torch.Tensor, vertices: torch.Tensor) -> torch.Tensor:
    """Joint locations as fixed linear combinations of vertices.

    Args:
        j_regressor: (J, V).
        vertices: (B, V, 3).
    Returns:
        (B, J, 3).
    """
    return torch.einsum("jv,bvc->bjc", j_regressor, vertices)


@lru_cache(maxsize=32)
def kinematic_levels(parents: tuple[int, ...]) -> tuple[tuple[int, ...], ...]:
    """Group joints by depth in the tree so each level's transforms are composed in one batch.

    Args:
        parents: parent index of each joint, -1 for the root; parents[j] < j.
    Returns:
        joint indices per level, root level first.
    """
    depth: list[int] = []
    for j, p in enumerate(parents):
        if p >= j:
            raise ValueError(f"parents must list each parent before its child; joint {j} has parent {p}")
        depth.append(0 if p < 0 else depth[p] + 1)
    return tuple(tuple(j for j, d in enumerate(depth) if d == level) for level in range(max(depth) + 1))


def forward_kinematics(
    rotmats: torch.Tensor, joints: torch.Tensor, parents: tuple[int, ...]
) -> torch.Tensor:
    """World transforms of the joints after rotating each about its rest position.

    Args:
        rotmats: (B, J, 3, 3) local rotations, root first.
        joints: (B, J, 3) rest joint positions.
        parents: (J,) parent indices, -1 for the root.
    Returns:
        (B, J, 4, 4) world transforms G_j: rotation is the accumulated rotation of joint j,
        translation is its posed position.
    """
    bsz, num_joints = rotmats.shape[:2]
    parent_idx = torch.tensor([max(p, 0) for p in parents], device=joints.device)
    offsets = joints - torch.where(
        (torch.tensor(parents, device=joints.device) < 0)[None, :, None],
        torch.zeros_like(joints),
        joints[:, parent_idx],
    )  # (B, J, 3)
    local = torch.cat([rotmats, offsets[..., None]], dim=-1)  # (B, J, 3, 4)
    bottom = local.new_tensor([0.0, 0.0, 0.0, 1.0]).expand(bsz, num_joints, 1, 4)
    local = torch.cat([local, bottom], dim=-2)  # (B, J, 4, 4)

    world: list[torch.Tensor | None] = [None] * num_joints
    for level in kinematic_levels(tuple(parents)):
        idx = list(level)
        if parents[idx[0]] < 0:
            composed = local[:, idx]
        else:
            parent_world = torch.stack([world[parents[j]] for j in idx], dim=1)  # (B, L, 4, 4)
            composed = parent_world @ local[:, idx]
        for k, j in enumerate(idx):
            world[j] = composed[:, k]
    return torch.stack(world, dim=1)  # type: ignore[arg-type]


def skinning_transforms(world: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
    """Transforms that take rest-pose points to posed points, one per joint.

    Args:
        world: (B, J, 4, 4) world transforms from `forward_kinematics`.
        joints: (B, J, 3) rest joint positions.
    Returns:
        (B, J, 3, 4) A_j = G_j @ [I | -J_j] (the top three rows).
    """
    rot = world[..., :3, :3]
    trans = world[..., :3, 3] - (rot @ joints[..., None])[..., 0]
    return torch.cat([rot, trans[..., None]], dim=-1)


def skin_vertices(vertices: torch.Tensor, weights: torch.Tensor, transforms: torch.Tensor) -> torch.Tensor:
    """Linear blend skinning.

    Args:
        vertices: (V, 3) rest vertices shared by the batch, or (B, V, 3).
        weights: (V, J) skinning weights, rows summing to 1.
        transforms: (B, J, 3, 4) from `skinning_transforms`.
    Returns:
        (B, V, 3) posed vertices.
    """
    bsz, num_joints = transforms.shape[:2]
    if vertices.dim() == 2:
        # x'_bvi = sum_{j,k} (w_vj [v;1]_k) A_bjik: one (V, 4J) x (4J, 3B) product for the batch.
        vh = torch.cat([vertices, torch.ones_like(vertices[:, :1])], dim=1)  # (V, 4)
        m = (weights[:, :, None] * vh[:, None, :]).reshape(-1, num_joints * 4)  # (V, J*4)
        a = transforms.transpose(2, 3).reshape(bsz, num_joints * 4, 3)  # (B, J*4, 3)
        return torch.einsum("vq,bqi->bvi", m, a)
    return skin_vertices(torch.zeros_like(vertices[0]), weights, transforms) + rotate_offsets(vertices, weights, transforms)


def rotate_offsets(offsets: torch.Tensor, weights: torch.Tensor, transforms: torch.Tensor, chunk: int = 32) -> torch.Tensor:
    """The blended rotations applied to per-hand vertex offsets (no translation).

    Works through the batch in chunks so the blended (V, chunk, 3, 3) rotations stay in
    cache (about 4x faster than one pass for B = 1024 on the project's CPU).

    Args:
        offsets: (B, V, 3); weights: (V, J); transforms: (B, J, 3, 4).
    Returns:
        (B, V, 3): sum_j w_vj R_j offsets_v.
    """
    bsz, num_joints = transforms.shape[:2]
    num_vertices = weights.shape[0]
    out = []
    for s in range(0, bsz, chunk):
        t = transforms[s : s + chunk]
        n = t.shape[0]
        rot = t[..., :3].permute(1, 0, 2, 3).reshape(num_joints, n * 9)
        blended = (weights @ rot).view(num_vertices, n, 3, 3).transpose(0, 1)  # (n, V, 3, 3)
        o = offsets[s : s + chunk]
        out.append(blended[..., 0] * o[..., 0:1] + blended[..., 1] * o[..., 1:2] + blended[..., 2] * o[..., 2:3])
    return torch.cat(out) if len(out) > 1 else out[0]


def lbs(
    rotmats: torch.Tensor,
    betas: torch.Tensor | None,
    v_template: torch.Tensor,
    shapedirs: torch.Tensor,
    j_regressor: torch.Tensor,
    weights: torch.Tensor,
    parents: tuple[int, ...],
    posedirs: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Shape, then pose, a template.

    Args:
        rotmats: (B, J, 3, 3) local rotations, root first.
        betas: (B, K), (1, K) for one shape shared by the batch, or None for the template.
        v_template: (V, 3); shapedirs: (V, 3, K'); j_regressor: (J, V); weights: (V, J);
        parents: (J,); posedirs: (V, 3, 9 * (J - 1)) or None for no pose correctives.
    Returns:
        vertices (B, V, 3), joints (B, J, 3) posed, world transforms (B, J, 4, 4).
    """
    bsz = rotmats.shape[0]
    joints_template = j_regressor @ v_template  # (J, 3)
    offsets = None  # (B, V, 3) per-hand offsets from the template, skinned separately
    if betas is None:
        joints_rest = joints_template.expand(bsz, -1, -1)
    elif betas.shape[0] == 1 and bsz > 1:
        # One shape for the whole batch: shape the template once, keep the one-GEMM path.
        v_template = v_template + blend_shapes(betas, shapedirs)[0]
        joints_template = j_regressor @ v_template
        joints_rest = joints_template.expand(bsz, -1, -1)
    else:
        offsets = blend_shapes(betas, shapedirs)
        # Regress the joints through the shape space (J x 3 x K) rather than from B meshes.
        k = betas.shape[-1]
        j_shapedirs = torch.einsum("jv,vck->jck", j_regressor, shapedirs[..., :k])
        joints_rest = joints_template + torch.einsum("bk,jck->bjc", betas, j_shapedirs)
    if posedirs is not None:
        pose_offsets = pose_blend_shapes(rotmats, posedirs)
        offsets = pose_offsets if offsets is None else offsets + pose_offsets
    world = forward_kinematics(rotmats, joints_rest, parents)
    transforms = skinning_transforms(world, joints_rest)
    # The shared template takes one GEMM for the whole batch; offsets only need rotating.
    vertices = skin_vertices(v_template, weights, transforms)
    if offsets is not None:
        vertices = vertices + rotate_offsets(offsets, weights, transforms)
    return vertices, world[..., :3, 3], world
