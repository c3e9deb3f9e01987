"""Loss functions as pure tensor maths: Chamfer-L2, KL to N(0, I), vertex and edge L1, and a
point-cloud penetration depth.

Shapes: B batch, P / Q points, V hand vertices, E edges, L latent size.
"""

from __future__ import annotations

import torch

from regiongrasp_cli.geometry.tangent import tangent_plane_distance_torch


def chamfer_l2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Symmetric squared-L2 Chamfer distance per cloud (the paper's L_pretrain).

    a (B, P, 3), b (B, Q, 3) -> (B,): mean over a of min ||a - b||^2 plus mean over b of the same.
    """
    d2 = torch.cdist(a, b).pow(2)  # (B, P, Q)
    return d2.min(dim=2).values.mean(dim=1) + d2.min(dim=1).values.mean(dim=1)


def chamfer_l2_naive(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Reference for tests: explicit differences."""
    d2 = ((a[:, :, None, :] - b[:, None, :, :]) ** 2).sum(-1)
    return d2.min(dim=2).values.mean(dim=1) + d2.min(dim=1).values.mean(dim=1)


def kl_standard_normal(mean: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mean, exp(logvar)) || N(0, I)), summed over the latent, averaged over the batch.

    mean, logvar (B, L) -> scalar.
    """
    return (-0.5 * (1.0 + logvar - mean.pow(2) - logvar.exp()).sum(dim=-1)).mean()


def edge_vectors(vertices: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
    """vertices (B, V, 3), edges (E, 2) long -> (B, E, 3) vectors v[e1] - v[e0]."""
    return vertices[:, edges[:, 1]] - vertices[:, edges[:, 0]]


def unique_edges(faces: torch.Tensor) -> torch.Tensor:
    """faces (F, 3) long -> (E, 2) long, each undirected edge once, lower index first."""
    e = torch.cat([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], dim=0)
    e = torch.sort(e, dim=1).values
    return torch.unique(e, dim=0)


def vertex_l1(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean absolute coordinate error: (B, V, 3) x 2 -> scalar (metres)."""
    return (pred - target).abs().mean()


def edge_l1(pred: torch.Tensor, target: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
    """Mean absolute error of edge vectors: (B, V, 3) x 2, (E, 2) -> scalar (metres)."""
    return (edge_vectors(pred, edges) - edge_vectors(target, edges)).abs().mean()


def point_penetration(vertices: torch.Tensor, points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
    """How deep each hand point lies inside the object, judged against the object's cloud.

    vertices (B, V, 3), points (B, N, 3), normals (B, N, 3) outward unit -> (B, V) metres >= 0.
    Each vertex is compared with its nearest cloud point p (normal n): depth = max(0, -(v - p).n),
    the tangent-plane distance of `geometry.tangent` (nearest point picked without gradient;
    the depth is differentiable in the vertices).
    """
    return torch.relu(-tangent_plane_distance_torch(vertices, points, normals))


def penetration_loss(vertices: torch.Tensor, points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
    """Mean penetration depth over hand points and batch (metres): (B,V,3), (B,N,3) x 2 -> scalar."""
    return point_penetration(vertices, points, normals).mean()


def region_distance(vertices: torch.Tensor, points: torch.Tensor, in_region: torch.Tensor) -> torch.Tensor:
    """Distance of each vertex to the nearest region point.

    vertices (B, P, 3), points (B, N, 3), in_region (B, N) bool (at least one True per row)
    -> (B, P) metres; differentiable in the vertices.
    """
    d = torch.cdist(vertices, points)  # (B, P, N)
    return d.masked_fill(~in_region[:, None, :], float("inf")).amin(dim=-1)


def pose_prior(hand_pose: torch.Tensor, axes: torch.Tensor, limits: torch.Tensor,
               betas: torch.Tensor | None = None, betas_sd: float = 2.0) -> torch.Tensor:
    """How far a hand is from an anatomical one: per sample, the angle (radians) by which its
    finger joints leave their limits (summed over joints and axes) plus the squared excess of
    each shape coefficient beyond `betas_sd` standard deviations (summed).

    hand_pose (B, 45) axis-angle of joints 1-15; axes (15, 3, 3) rows (flexion, abduction,
    twist); limits (15, 3, 2) radians (lo, hi); betas (B, nb) or None -> (B,). Differentiable.
    """
    from regiongrasp_cli.hand.limits import joint_limit_violation

    out = joint_limit_violation(hand_pose, axes, limits)
    if betas is not None and betas.shape[1]:
        out = out + torch.relu(betas.abs() - betas_sd).pow(2).sum(1)
    return out


def finger_contact_distance(vertices: torch.Tensor, points: torch.Tensor, tips: list[torch.Tensor],
                            fingers: int = 2) -> torch.Tensor:
    """How far a hand's closest fingers are from the object: each finger's distance is that of
    its nearest tip vertex to the cloud; per hand, the mean of the `fingers` smallest.

    vertices (B, V, 3), points (B, N, 3), tips: F tensors of tip vertex ids -> (B,) metres;
    differentiable in the vertices.
    """
    per_finger = torch.stack([torch.cdist(vertices[:, t], points).amin(dim=(1, 2)) for t in tips], dim=1)  # (B, F)
    return per_finger.topk(min(fingers, per_finger.shape[1]), dim=1, largest=False).values.mean(dim=1)
