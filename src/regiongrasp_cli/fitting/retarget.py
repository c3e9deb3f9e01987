"""Fit one hand model to the posed hands of another: pose, shape and placement from joints and surface.

Used to carry grasps made with the bundled open hand over to a user's MANO (`generate --hand
mano` with open-hand weights, `grasps.to_mano`), but written for any two hand assets.

Shapes: B hands, V vertices of the fitted model, W vertices of the target hands, S target
surface points, K shape coefficients. Lengths in metres; losses and errors in millimetres.

Keypoints: every hand layer of the project emits the same 21 named keypoints
(`hand.skeleton.JOINT_NAMES_21`: the 16 MANO joints, then the five fingertip vertices), so
keypoint i of the target is keypoint i of the fit; the two models may still place a joint
centre a few millimetres apart, which the surface term arbitrates.

Method, per hand and all hands of a batch at once (hands are independent):
1. Start: the wrist rotation and translation that best align the palm keypoints (wrist,
   finger bases; Kabsch), then each finger joint swung so that its bone points along the
   target's bone (no twist), betas 0.
2. Adam on (rotation offset, translation, hand_pose, betas), cosine-decayed learning rates,
   minimising
       joints  * mean squared keypoint distance
     + surface * mean Cauchy-robust squared point-to-plane distance, both ways (fitted
                 vertices to the target surface, S target vertices to the fitted surface;
                 nearest points, and the fitted surface's normals there, refreshed every
                 `refresh` steps)
     + betas * |betas|^2 + limits * radians outside the fitted model's joint limits,
   keeping each hand's best parameters seen.
3. The errors reported: mean keypoint distance, and the mean distance from each mesh's
   vertices to the other's triangles, both ways averaged (exact point-to-triangle, libigl).

Measured with the tests' synthetic MANO-layout model (tests/hand/synthetic_mano.py), by these
errors: MANO posed by known parameters, 20 hands, 0.08 mm keypoints, 0.13 mm surface;
20 bundled-weight open-hand grasps per example mesh, 0.63-0.65 mm and 0.55-0.57 mm; about
0.12 s a hand at B = 20 on one CPU thread (the README's MANO paragraph).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from regiongrasp_cli.configs import toml_defaults
from regiongrasp_cli.fitting.optimise import Adam
from regiongrasp_cli.hand.skeleton import FINGER_JOINTS, TIP_ORDER
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix, matrix_to_axis_angle

PALM_KEYPOINTS = (0, 1, 4, 7, 10, 13)  # wrist and the base joint of each finger


@dataclass(frozen=True)
@toml_defaults("fitting", "retarget")
class RetargetConfig:
    """steps, lr_* (radians, metres, radians, shape units per step) and final_lr_fraction: the
    optimiser; joints, surface, betas, limits: the loss weights (mm^2, mm^2, 1, radians);
    surface_points: S; robust_mm: the Cauchy scale of surface residuals; refresh: steps between
    nearest-point updates. Defaults: configs/fitting.toml [retarget]."""

    steps: int
    lr_rot: float
    lr_transl: float
    lr_pose: float
    lr_betas: float
    final_lr_fraction: float
    joints: float
    surface: float
    betas: float
    limits: float
    surface_points: int
    robust_mm: float
    refresh: int


@dataclass(frozen=True, eq=False)
class HandFit:
    """B fitted hands: global_orient (B, 3), hand_pose (B, 45), betas (B, K), transl (B, 3),
    vertices (B, V, 3), joints (B, 21, 3); joint_error_mm (B,) mean keypoint distance,
    surface_error_mm (B,) mean two-way surface distance (module doc); seconds: wall time."""

    global_orient: torch.Tensor
    hand_pose: torch.Tensor
    betas: torch.Tensor
    transl: torch.Tensor
    vertices: torch.Tensor
    joints: torch.Tensor
    joint_error_mm: np.ndarray
    surface_error_mm: np.ndarray
    seconds: float


def kabsch(source: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The rotation R (B, 3, 3) and translation t (B, 3) with R @ source + t closest to target
    in least squares; source (P, 3) or (B, P, 3), target (B, P, 3)."""
    source = source.expand_as(target)
    cs, ct = source.mean(1, keepdim=True), target.mean(1, keepdim=True)
    h = (source - cs).transpose(1, 2) @ (target - ct)  # (B, 3, 3)
    u, _, vt = torch.linalg.svd(h)
    d = torch.sign(torch.linalg.det(vt.transpose(1, 2) @ u.transpose(1, 2)))
    fix = torch.diag_embed(torch.stack([torch.ones_like(d), torch.ones_like(d), d], dim=-1))
    rot = vt.transpose(1, 2) @ fix @ u.transpose(1, 2)
    return rot, ct[:, 0] - (rot @ cs[:, 0, :, None])[..., 0]


def rotation_between(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The smallest rotation (..., 3, 3) turning direction a (..., 3) onto direction b (..., 3)."""
    a = torch.nn.functional.normalize(a, dim=-1)
    b = torch.nn.functional.normalize(b, dim=-1)
    axis = torch.cross(a, b, dim=-1)
    sin, cos = axis.norm(dim=-1, keepdim=True), (a * b).sum(-1, keepdim=True)
    angle = torch.atan2(sin, cos)
    return axis_angle_to_matrix(axis / sin.clamp_min(1e-9) * angle)


def initial_parameters(model, joints: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Start of the fit (step 1 of the module doc): global_orient (B, 3), hand_pose (B, 45)
    and transl (B, 3) of `model` (a `hand.HandModel`, mean shape) for target keypoints
    joints (B, 21, 3)."""
    rest = model(hand_pose=torch.zeros(1, 45, dtype=joints.dtype, device=joints.device)).joints[0]  # (21, 3)
    palm = list(PALM_KEYPOINTS)
    rot0, t = kabsch(rest[palm], joints[:, palm])
    # The layer rotates about the wrist: R (p - J0) + J0 + transl = R p + t.
    transl = t + (rot0 @ rest[0, :, None])[..., 0] - rest[0]
    bsz = joints.shape[0]
    local = torch.eye(3, dtype=joints.dtype, device=joints.device).repeat(bsz, 16, 1, 1)
    for finger, chain in FINGER_JOINTS.items():
        stops = [*chain, 16 + TIP_ORDER.index(finger)]
        parent_world = rot0
        for j, child in zip(stops[:-1], stops[1:]):
            bone_rest = (rest[child] - rest[j]).expand(bsz, 3)
            bone_target = (parent_world.transpose(1, 2) @ (joints[:, child] - joints[:, j])[..., None])[..., 0]
            local[:, j] = rotation_between(bone_rest, bone_target)
            parent_world = parent_world @ local[:, j]
    hand_pose = matrix_to_axis_angle(local[:, 1:]).reshape(bsz, 45)
    return matrix_to_axis_angle(rot0), hand_pose, transl


def _cauchy(d_mm: torch.Tensor, scale: float) -> torch.Tensor:
    """Squared residuals (mm^2), capped softly beyond `scale` mm."""
    return scale**2 * torch.log1p((d_mm / scale) ** 2)


def nearest(query: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """(B, M) long: the index of each query's nearest point; query (B, M, 3), points (B, N, 3).
    A k-d tree per hand (scipy): brute force would hold B x M x N distances."""
    from scipy.spatial import cKDTree

    q, p = query.detach().cpu().numpy(), points.detach().cpu().numpy()
    idx = np.stack([cKDTree(pi).query(qi)[1] for qi, pi in zip(q, p)])
    return torch.as_tensor(idx, dtype=torch.long, device=query.device)


def _gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x (B, N, 3), idx (B, M) -> (B, M, 3)."""
    return torch.gather(x, 1, idx[..., None].expand(-1, -1, 3))


def fit_hand(model, joints: torch.Tensor, vertices: torch.Tensor, faces, config: RetargetConfig = RetargetConfig()) -> HandFit:
    """Fit `model` (a `hand.HandModel`) to B target hands (module doc).

    Args:
        model: the hand layer whose parameters are fitted.
        joints: (B, 21, 3) target keypoints, `hand.skeleton.JOINT_NAMES_21` order, metres.
        vertices: (B, W, 3) target hand vertices, metres; faces: (F, 3) their triangles.
        config: the optimiser and loss settings.
    Returns:
        HandFit; deterministic for the same inputs.
    """
    from regiongrasp_cli.geometry.normals import vertex_normals_torch
    from regiongrasp_cli.ops.fps import farthest_point_sample

    start = time.perf_counter()
    joints = joints.detach().to(torch.float32)
    target = vertices.detach().to(torch.float32)
    target_faces = torch.as_tensor(np.asarray(faces), dtype=torch.long, device=target.device)
    bsz = joints.shape[0]
    if target.shape[0] != bsz:
        raise ValueError(f"joints and vertices have batch sizes {bsz} and {target.shape[0]}")
    target_normals = vertex_normals_torch(target, target_faces)
    sample = farthest_point_sample(target, min(config.surface_points, target.shape[1]))  # (B, S)
    target_sample = _gather(target, sample)

    go0, hp0, tr0 = initial_parameters(model, joints)
    r0 = axis_angle_to_matrix(go0)
    w = torch.zeros_like(go0, requires_grad=True)
    hp = hp0.clone().requires_grad_(True)
    tr = tr0.clone().requires_grad_(True)
    betas = torch.zeros(bsz, model.num_betas, device=joints.device, requires_grad=True)
    opt = Adam([(w, config.lr_rot), (tr, config.lr_transl), (hp, config.lr_pose), (betas, config.lr_betas)])
    base_lrs = list(opt.lrs)
    best = dict(loss=torch.full((bsz,), float("inf"), device=joints.device), rot=r0, hp=hp0, tr=tr0, betas=betas.detach().clone())
    faces_fit = model.faces
    near_fit = near_target = None
    for step in range(config.steps + 1):
        rot = axis_angle_to_matrix(w) @ r0
        out = model(rotmats=torch.cat([rot[:, None], axis_angle_to_matrix(hp.reshape(bsz, 15, 3))], dim=1),
                    betas=betas, transl=tr)
        if step % config.refresh == 0:
            near_fit = nearest(out.vertices, target)  # (B, V) into W
            near_target = nearest(target_sample, out.vertices)  # (B, S) into V
            with torch.no_grad():  # the fitted planes' normals are held until the next refresh
                fit_normals = _gather(vertex_normals_torch(out.vertices, faces_fit), near_target)
        d_fit = ((out.vertices - _gather(target, near_fit)) * _gather(target_normals, near_fit)).sum(-1)
        d_target = ((target_sample - _gather(out.vertices, near_target)) * fit_normals).sum(-1)
        surface = 0.5 * (_cauchy(d_fit * 1e3, config.robust_mm).mean(1) + _cauchy(d_target * 1e3, config.robust_mm).mean(1))
        joint = ((out.joints - joints) * 1e3).pow(2).sum(-1).mean(1)
        loss = (config.joints * joint + config.surface * surface + config.betas * betas.pow(2).sum(1)
                + config.limits * model.limit_violation(hp))
        with torch.no_grad():
            better = loss < best["loss"]
            best["loss"] = torch.where(better, loss, best["loss"])
            for key, value in (("rot", rot), ("hp", hp), ("tr", tr), ("betas", betas)):
                mask = better.reshape(-1, *([1] * (value.dim() - 1)))
                best[key] = torch.where(mask, value.detach(), best[key])
        if step == config.steps:
            break
        frac = step / max(config.steps - 1, 1)
        scale = config.final_lr_fraction + (1 - config.final_lr_fraction) * 0.5 * (1 + np.cos(np.pi * frac))
        opt.lrs = [lr * scale for lr in base_lrs]
        opt.zero_grad()
        loss.sum().backward()
        opt.step()
    with torch.no_grad():
        go = matrix_to_axis_angle(best["rot"])
        out = model(global_orient=go, hand_pose=best["hp"], betas=best["betas"], transl=best["tr"])
    joint_mm = ((out.joints - joints).norm(dim=-1).mean(1) * 1e3).cpu().numpy().astype(np.float64)
    surface_mm = surface_error_mm(out.vertices.cpu().numpy(), model.faces.cpu().numpy(), target.cpu().numpy(),
                                  target_faces.cpu().numpy())
    return HandFit(go, best["hp"], best["betas"], best["tr"], out.vertices, out.joints, joint_mm, surface_mm,
                   time.perf_counter() - start)


def surface_error_mm(vertices_a: np.ndarray, faces_a: np.ndarray, vertices_b: np.ndarray, faces_b: np.ndarray) -> np.ndarray:
    """(B,) mean distance, mm, from the vertices of each mesh a (B, Va, 3) to the triangles of
    mesh b (B, Vb, 3), and from b's vertices to a's, the two means averaged (libigl)."""
    import igl

    fa = np.ascontiguousarray(faces_a, dtype=np.int64)
    fb = np.ascontiguousarray(faces_b, dtype=np.int64)
    out = np.empty(len(vertices_a))
    for i, (va, vb) in enumerate(zip(vertices_a, vertices_b)):
        va = np.ascontiguousarray(va, dtype=np.float64)
        vb = np.ascontiguousarray(vb, dtype=np.float64)
        ab = np.sqrt(igl.point_mesh_squared_distance(va, vb, fb)[0]).mean()
        ba = np.sqrt(igl.point_mesh_squared_distance(vb, va, fa)[0]).mean()
        out[i] = 500.0 * (ab + ba)
    return out
