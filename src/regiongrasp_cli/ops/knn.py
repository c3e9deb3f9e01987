"""k nearest neighbours by brute force (torch.cdist): exact, batched, fine for N of a few thousand."""

from __future__ import annotations

from typing import NamedTuple

import torch


class KNN(NamedTuple):
    dists: torch.Tensor  # (B, M, K) squared Euclidean distances, ascending
    idx: torch.Tensor  # (B, M, K) long indices into the N reference points


def knn_points(query: torch.Tensor, points: torch.Tensor, k: int) -> KNN:
    """The k nearest of `points` (B, N, 3) to each of `query` (B, M, 3).

    Ties are broken by the lower index (stable sort), so results are deterministic.
    """
    if query.dim() != 3 or points.dim() != 3 or query.shape[0] != points.shape[0]:
        raise ValueError(f"query (B, M, D) and points (B, N, D) expected, got {tuple(query.shape)} and {tuple(points.shape)}")
    if not 0 < k <= points.shape[1]:
        raise ValueError(f"k must be in 1..{points.shape[1]}, got {k}")
    d2 = torch.cdist(query, points).pow(2)  # (B, M, N)
    dists, idx = torch.sort(d2, dim=-1, stable=True)
    return KNN(dists[..., :k], idx[..., :k])


def knn_points_naive(query: torch.Tensor, points: torch.Tensor, k: int) -> KNN:
    """Reference: explicit squared differences and a stable argsort (tests only)."""
    d2 = ((query[:, :, None, :] - points[:, None, :, :]) ** 2).sum(-1)
    idx = torch.argsort(d2, dim=-1, stable=True)[..., :k]
    return KNN(torch.gather(d2, -1, idx), idx)
