"""Batched grasp optimisation: B hands on one object, Adam on (rotation, translation, pose).

Shape letters: B hands, V hand vertices, N object points.

The global rotation is optimised as an axis-angle offset composed with the initial rotation
(R = exp(w) R0, w starting at 0), so the parametrisation is well conditioned near the start
whatever R0 is. Translation is optimised directly; the finger pose as per-joint (flexion,
abduction, twist) angles about the asset's joint axes (`hand.limits`), so that a step moves
a finger along its anatomical axes and the limits are boxes in the optimised coordinates. Adam's
per-coordinate normalisation plays the role of DexGraspNet's RMSProp-normalised steps; the
learning rate follows a cosine decay. Hands are independent: the batch loss is the sum of
per-hand energies, so a hand's trajectory does not depend on its batch mates.

Adam is `Adam` below, the same update as `torch.optim.Adam` (defaults, no weight decay)
written out: constructing any `torch.optim` optimiser imports `torch._dynamo` on first use,
about 1.6 s of a `generate --refine` process here, more than the refinement's own steps.

The result keeps, for each hand, the parameters of the lowest total energy seen (a cheap
stand-in for Metropolis acceptance: a late step that makes a hand worse is not kept).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import torch

from regiongrasp_cli.configs import toml_defaults
from regiongrasp_cli.fitting.energies import EnergyWeights, grasp_energy
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix, matrix_to_axis_angle


class Adam:
    """Adam (Kingma and Ba) on a few parameter groups, the update of `torch.optim.Adam` with its
    defaults: groups is a list of (tensor, lr); `lrs` may be changed between steps; `step`
    uses each tensor's `.grad` and updates it in place without autograd."""

    def __init__(self, groups, betas=(0.9, 0.999), eps=1e-8):
        self.params = [p for p, _ in groups]
        self.lrs = [float(lr) for _, lr in groups]
        self.betas, self.eps, self.t = betas, eps, 0
        self.m = [torch.zeros_like(p) for p in self.params]
        self.v = [torch.zeros_like(p) for p in self.params]

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        b1, b2 = self.betas
        self.t += 1
        c1, c2 = 1 - b1**self.t, 1 - b2**self.t
        for p, m, v, lr in zip(self.params, self.m, self.v, self.lrs):
            if p.grad is None:
                continue
            g = p.grad
            m.lerp_(g, 1 - b1)
            v.mul_(b2).addcmul_(g, g, value=1 - b2)
            p.addcdiv_(m, (v.sqrt() / c2**0.5).add_(self.eps), value=-lr / c1)


@dataclass(frozen=True)
@toml_defaults("fitting", "optim")
class OptimConfig:
    """steps : Adam steps; lr_* : learning rates (radians, metres, radians per step),
    cosine-decayed to final_lr_fraction of each; project_limits : keep every joint angle
    within the hand's anatomical limits (the start projected, then every step; hard bounds,
    where the `joint` energy term is only a soft pull). Defaults: configs/fitting.toml
    [optim], the synthesiser's."""

    steps: int
    lr_rot: float
    lr_transl: float
    lr_pose: float
    final_lr_fraction: float
    project_limits: bool


@dataclass(frozen=True, eq=False)
class OptimResult:
    """global_orient (B, 3), hand_pose (B, 45), transl (B, 3): the best parameters seen;
    energy (B,) their total; history (steps,) the mean total per step; terms: name -> (B,)
    unweighted terms at the best parameters; seconds: wall time."""

    global_orient: torch.Tensor
    hand_pose: torch.Tensor
    transl: torch.Tensor
    energy: torch.Tensor
    history: torch.Tensor
    terms: dict
    seconds: float


def evaluate(hand, scene, rot, hand_pose, transl, target, target_normal, prior_mean, weights, betas=None):
    """Energy of hands given rotation matrices rot (B, 3, 3), hand_pose (B, 45), transl (B, 3)
    and shape betas (B, nb) or None (the mean shape)."""
    rotmats = torch.cat([rot[:, None], axis_angle_to_matrix(hand_pose.reshape(-1, 15, 3))], dim=1)
    out = hand.model(rotmats=rotmats, betas=betas, transl=transl)
    return grasp_energy(
        out.vertices,
        out.joints,
        hand_pose,
        hand.faces,
        hand.sets,
        scene.sdf,
        scene.points,
        scene.centre,
        scene.scale,
        target,
        target_normal,
        hand.limit_fn,
        hand.self_pen_fn,
        prior_mean,
        weights,
    )


def optimise_grasps(
    hand,
    scene,
    global_orient: torch.Tensor,
    hand_pose: torch.Tensor,
    transl: torch.Tensor,
    target: torch.Tensor,
    target_normal: torch.Tensor,
    prior_mean: torch.Tensor,
    weights: EnergyWeights = EnergyWeights(),
    config: OptimConfig = OptimConfig(),
    betas: torch.Tensor | None = None,
    on_step: Callable[[int, int], None] | None = None,
) -> OptimResult:
    """Minimise `grasp_energy` for B hands from the given start.

    hand: `fitting.hand.FitHand`; scene: `fitting.scene.Scene` (sdf, points, centre, scale);
    global_orient (B, 3), hand_pose (B, 45), transl (B, 3) start; target (B, 3),
    target_normal (B, 3); prior_mean (B, 45); betas (B, nb) fixed hand shapes, or None for
    the mean shape (the synthesiser's hands; `generate --refine` passes the sampled shapes);
    on_step(step, steps) after each step's energy is known (step 0 is the start).
    """
    t0 = time.perf_counter()
    r0 = axis_angle_to_matrix(global_orient.detach())
    w = torch.zeros_like(global_orient, requires_grad=True)
    from regiongrasp_cli.hand.limits import joint_angles, pose_from_angles

    ang = joint_angles(hand_pose.detach(), hand.axes).clone()  # (B, 15, 3)
    lim = hand.limits.to(ang)  # (15, 3, 2)
    if config.project_limits:
        ang = ang.clamp(lim[..., 0], lim[..., 1])
    ang.requires_grad_(True)
    tr = transl.detach().clone().requires_grad_(True)
    opt = Adam([(w, config.lr_rot), (tr, config.lr_transl), (ang, config.lr_pose)])
    base_lrs = list(opt.lrs)
    bsz = global_orient.shape[0]
    best_e = torch.full((bsz,), float("inf"), dtype=global_orient.dtype)
    best_rot = r0.clone()
    best_hp = hand_pose.detach().clone()
    best_tr = tr.detach().clone()
    history = []
    for step in range(config.steps + 1):
        rot = axis_angle_to_matrix(w) @ r0
        hp = pose_from_angles(ang, hand.axes)
        res = evaluate(hand, scene, rot, hp, tr, target, target_normal, prior_mean, weights, betas)
        e = res.total.detach()
        better = e < best_e
        best_e = torch.where(better, e, best_e)
        best_rot = torch.where(better[:, None, None], rot.detach(), best_rot)
        best_hp = torch.where(better[:, None], hp.detach(), best_hp)
        best_tr = torch.where(better[:, None], tr.detach(), best_tr)
        history.append(float(e.mean()))
        if on_step is not None:
            on_step(step, config.steps)
        if step == config.steps:
            break
        frac = step / max(config.steps - 1, 1)
        scale = config.final_lr_fraction + (1 - config.final_lr_fraction) * 0.5 * (1 + torch.cos(torch.tensor(torch.pi * frac)).item())
        opt.lrs = [lr * scale for lr in base_lrs]
        opt.zero_grad()
        res.total.sum().backward()
        opt.step()
        if config.project_limits:
            with torch.no_grad():
                ang.copy_(ang.clamp(lim[..., 0], lim[..., 1]))
    with torch.no_grad():
        final = evaluate(hand, scene, best_rot, best_hp, best_tr, target, target_normal, prior_mean, weights, betas)
    return OptimResult(
        global_orient=matrix_to_axis_angle(best_rot),
        hand_pose=best_hp,
        transl=best_tr,
        energy=final.total,
        history=torch.tensor(history),
        terms={k: v.detach() for k, v in final.terms.items()},
        seconds=time.perf_counter() - t0,
    )
