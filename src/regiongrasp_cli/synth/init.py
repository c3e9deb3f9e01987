"""Initial hand placements for synthesis: thumb pulp over a target point, palm towards the object.

Shape letters: B hands, T grasp types, K candidate placements per hand, V hand vertices.

For each hand (target point p with outward normal n, grasp type t):
1. the hand takes type t's pre-shape (`hand_pose`) opened by a factor drawn per candidate
   (so the aperture can exceed the object and the fingers close onto it during
   optimisation), with seeded jitter of every joint;
2. the global rotation turns the pulp's outward normal (in that pre-shape) onto -n, so the
   pulp faces the surface; then a roll about n (uniform over the circle) and a tilt (about a
   random axis perpendicular to n, up to `max_tilt`) vary the approach direction;
3. the translation puts the pulp centroid at p + gap * n;
4. of K such candidates per hand the one with the lowest score is kept: penetration of the
   hand into the object (signed-distance grid, summed depth) + the palm facing away from the
   object centre + how far the object centre is from the segment joining the thumb pulp to
   the finger pads (the object should sit between thumb and fingers: opposition).
   Deep palm penetration at the start cannot be undone by the optimiser (DexGraspNet's
   observation), so this choice matters more than any energy weight.
All randomness comes from the given torch.Generator.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from regiongrasp_cli.objects.sdf import query_sdf
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix, matrix_to_axis_angle


@dataclass(frozen=True)
class InitConfig:
    """gap : pulp-to-surface start distance (m); max_tilt : radians; candidates : K;
    pose_jitter : std of the per-joint pre-shape jitter (radians); facing_weight : weight of
    the palm-facing score against penetration depth sum (metres)."""

    gap: float = 0.015
    max_tilt: float = 0.35
    candidates: int = 12
    pose_jitter: float = 0.08
    facing_weight: float = 1.0
    enclose_weight: float = 1.0
    min_closure: float = 0.25


@dataclass(frozen=True, eq=False)
class InitialGrasps:
    """global_orient (B, 3), hand_pose (B, 45), transl (B, 3), grasp_type (B,) long."""

    global_orient: torch.Tensor
    hand_pose: torch.Tensor
    transl: torch.Tensor
    grasp_type: torch.Tensor


def rotation_between(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Smallest rotation taking unit vectors a to b: (..., 3), (..., 3) -> (..., 3, 3)."""
    axis = torch.cross(a, b, dim=-1)
    s = axis.norm(dim=-1, keepdim=True)
    c = (a * b).sum(-1, keepdim=True)
    angle = torch.atan2(s, c)
    # Antiparallel: any axis perpendicular to a.
    fallback = torch.cross(a, torch.tensor([1.0, 0.0, 0.0], dtype=a.dtype).expand_as(a), dim=-1)
    fallback2 = torch.cross(a, torch.tensor([0.0, 1.0, 0.0], dtype=a.dtype).expand_as(a), dim=-1)
    fallback = torch.where(fallback.norm(dim=-1, keepdim=True) > 1e-3, fallback, fallback2)
    axis = torch.where(s > 1e-6, axis, fallback)
    axis = torch.nn.functional.normalize(axis, dim=-1)
    return axis_angle_to_matrix(axis * angle)


def perpendicular_unit(n: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """A random unit vector perpendicular to each unit n: (..., 3) -> (..., 3)."""
    r = torch.randn(n.shape, generator=generator, dtype=n.dtype)
    r = r - (r * n).sum(-1, keepdim=True) * n
    return torch.nn.functional.normalize(r, dim=-1, eps=1e-9)


def placement_rotations(pulp_normal: torch.Tensor, target_normal: torch.Tensor, roll: torch.Tensor,
                        tilt_axis: torch.Tensor, tilt: torch.Tensor) -> torch.Tensor:
    """Global rotations for given pulp normals (hand frame) and targets.

    pulp_normal (..., 3) in the hand frame; target_normal (..., 3); roll (...,); tilt_axis
    (..., 3) perpendicular to target_normal; tilt (...,) -> (..., 3, 3).
    """
    r0 = rotation_between(pulp_normal, -target_normal)
    r_roll = axis_angle_to_matrix(target_normal * roll[..., None])
    r_tilt = axis_angle_to_matrix(tilt_axis * tilt[..., None])
    return r_tilt @ r_roll @ r0


def place_hands(rot: torch.Tensor, pulp_centre: torch.Tensor, root: torch.Tensor, target: torch.Tensor,
                target_normal: torch.Tensor, gap: float) -> torch.Tensor:
    """Translation putting the pulp centroid at target + gap * normal.

    rot (..., 3, 3) global rotation about the root joint; pulp_centre (..., 3) and root (3,)
    in the unrotated hand; target, target_normal (..., 3) -> transl (..., 3).
    The posed pulp is rot (c - root) + root + transl.
    """
    rotated = (rot @ (pulp_centre - root)[..., None])[..., 0] + root
    return target + gap * target_normal - rotated


def initial_grasps(
    hand,
    sdf,
    object_centre: torch.Tensor,
    target: torch.Tensor,
    target_normal: torch.Tensor,
    grasp_type: torch.Tensor,
    generator: torch.Generator,
    config: InitConfig = InitConfig(),
    betas: torch.Tensor | None = None,
) -> InitialGrasps:
    """Initial parameters for B hands (of shapes betas (B, K), or the template hand for None).

    hand: a `fitting.hand.FitHand`; sdf: an `objects.sdf.SDFGrid`; object_centre (3,);
    target (B, 3), target_normal (B, 3) unit outward; grasp_type (B,) long indices into
    `hand.grasp_types`.
    """
    bsz, k = target.shape[0], config.candidates
    dtype = target.dtype
    from regiongrasp_cli.geometry.normals import vertex_normals_torch

    base = hand.type_poses.to(dtype)[grasp_type]  # (B, 45)
    closure = config.min_closure + (1 - config.min_closure) * torch.rand((bsz, k, 1), generator=generator, dtype=dtype)
    pose = base[:, None] * closure + config.pose_jitter * torch.randn((bsz, k, 45), generator=generator, dtype=dtype)
    pose = hand.clamp_pose(pose.reshape(bsz * k, 45))  # (B K, 45)
    with torch.no_grad():
        shape = None if betas is None else betas.to(dtype).repeat_interleave(k, 0)  # (B K, K')
        rest = hand.model(hand_pose=pose, betas=shape)  # unrotated, untranslated pre-shapes
        verts0 = rest.vertices  # (B K, V, 3)
        vn = vertex_normals_torch(verts0, hand.faces)
        pulp_c = verts0[:, hand.sets.thumb_pulp].mean(1)  # (B K, 3)
        pulp_n = torch.nn.functional.normalize(vn[:, hand.sets.thumb_pulp].mean(1), dim=-1)
        pads_c = torch.stack([verts0[:, ids].mean(1) for ids in hand.sets.tips[1:]], 1).mean(1)  # (B K, 3)
        palm_c = verts0[:, hand.palm].mean(1)
        palm_n = torch.nn.functional.normalize(vn[:, hand.palm].mean(1), dim=-1)
        root = rest.joints[:, 0]  # (B K, 3)

        roll = 2 * torch.pi * torch.rand(bsz * k, generator=generator, dtype=dtype)
        tilt = config.max_tilt * torch.rand(bsz * k, generator=generator, dtype=dtype)
        n_bk = target_normal.repeat_interleave(k, 0)  # (B K, 3)
        t_bk = target.repeat_interleave(k, 0)
        axis = perpendicular_unit(n_bk, generator)
        rot = placement_rotations(pulp_n, n_bk, roll, axis, tilt)  # (B K, 3, 3)
        transl = place_hands(rot, pulp_c, root, t_bk, n_bk, config.gap)

        def world(p):  # (B K, ..., 3) hand-frame points -> object frame
            return torch.einsum("nij,n...j->n...i", rot, p - root.reshape(-1, *([1] * (p.dim() - 2)), 3)) + (
                root + transl).reshape(-1, *([1] * (p.dim() - 2)), 3)

        sub = hand.sets.sub
        sd = query_sdf(sdf, world(verts0[:, sub]))
        pen = (-sd).clamp(min=0.0).sum(1)  # (B K,)
        centre = object_centre.to(dtype)
        palm_w = world(palm_c)
        palm_nw = torch.einsum("nij,nj->ni", rot, palm_n)
        facing = (palm_nw * torch.nn.functional.normalize(centre - palm_w, dim=-1)).sum(-1)
        a, b = world(pulp_c), world(pads_c)
        ab = b - a
        s = ((centre - a) * ab).sum(-1) / (ab * ab).sum(-1).clamp(min=1e-9)
        closest = a + s.clamp(0.0, 1.0)[:, None] * ab
        enclose = (centre - closest).norm(dim=-1) / ab.norm(dim=-1).clamp(min=1e-3)
        score = pen + config.facing_weight * (1.0 - facing) + config.enclose_weight * enclose
        best = score.reshape(bsz, k).argmin(dim=1) + torch.arange(bsz) * k
        go = matrix_to_axis_angle(rot[best])
        tr = transl[best]
    return InitialGrasps(global_orient=go, hand_pose=pose[best], transl=tr, grasp_type=grasp_type)
