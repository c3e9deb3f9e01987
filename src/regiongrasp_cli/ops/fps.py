"""Farthest point sampling: batched in torch (the patch centres of Point-BERT / Point-MAE), and
one small cloud in numpy (the same picks)."""

from __future__ import annotations

import numpy as np
import torch


def farthest_point_sample(points: torch.Tensor, num_samples: int, start_index: int = 0) -> torch.Tensor:
    """Pick `num_samples` indices per cloud, each the point farthest from those already picked.

    Args:
        points: (B, N, 3).
        num_samples: G <= N.
        start_index: the first pick (deterministic: no hidden random state).

    Returns:
        (B, G) long indices into N. Ties go to the lowest index.
    """
    if points.dim() != 3 or points.shape[-1] != 3:
        raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")
    batch, n, _ = points.shape
    if not 0 < num_samples <= n:
        raise ValueError(f"num_samples must be in 1..{n}, got {num_samples}")
    if not 0 <= start_index < n:
        raise ValueError(f"start_index must be in 0..{n - 1}, got {start_index}")
    pts = points.detach()
    idx = torch.empty(batch, num_samples, dtype=torch.long, device=points.device)
    dist = torch.full((batch, n), float("inf"), dtype=pts.dtype, device=points.device)
    current = torch.full((batch,), start_index, dtype=torch.long, device=points.device)
    rows = torch.arange(batch, device=points.device)
    for i in range(num_samples):
        idx[:, i] = current
        chosen = pts[rows, current]  # (B, 3)
        dist = torch.minimum(dist, ((pts - chosen[:, None, :]) ** 2).sum(-1))
        current = dist.argmax(dim=1)
    return idx


def farthest_point_sample_naive(points: torch.Tensor, num_samples: int, start_index: int = 0) -> torch.Tensor:
    """Reference implementation, one cloud at a time in plain Python loops (tests only)."""
    out = []
    for cloud in points.detach().tolist():
        chosen = [start_index]
        best = [float("inf")] * len(cloud)
        while len(chosen) < num_samples:
            last = cloud[chosen[-1]]
            for j, p in enumerate(cloud):
                d = sum((p[k] - last[k]) ** 2 for k in range(3))
                best[j] = min(best[j], d)
            chosen.append(max(range(len(cloud)), key=lambda j: (best[j], -j)))
        out.append(chosen)
    return torch.tensor(out, dtype=torch.long)


def farthest_point_indices(points: np.ndarray, num_samples: int, start_index: int = 0) -> np.ndarray:
    """`farthest_point_sample` of one cloud in numpy, for small clouds where torch's per-op
    cost dominates: (N, 3) float64 -> (G,) int64, the same picks in the same order (the same
    squared distances, summed x, y, z in that order; ties to the lowest index)."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[-1] != 3:
        raise ValueError(f"points must be (N, 3), got {pts.shape}")
    n = len(pts)
    if not 0 < num_samples <= n:
        raise ValueError(f"num_samples must be in 1..{n}, got {num_samples}")
    if not 0 <= start_index < n:
        raise ValueError(f"start_index must be in 0..{n - 1}, got {start_index}")
    idx = np.empty(num_samples, dtype=np.int64)
    dist = np.full(n, np.inf)
    current = start_index
    for i in range(num_samples):
        idx[i] = current
        d = pts - pts[current]
        d *= d
        dist = np.minimum(dist, d[:, 0] + d[:, 1] + d[:, 2])
        current = int(dist.argmax())
    return idx
