"""Point patches as in Point-BERT / the paper: G FPS centres, each with its S nearest points.

The same function groups object clouds (G = 128, S = 32), hand vertices, and drives region
selection, so training and `generate` see identical patches.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from regiongrasp_cli.ops.fps import farthest_point_sample
from regiongrasp_cli.ops.knn import knn_points


class Patches(NamedTuple):
    centers: torch.Tensor  # (B, G, 3)
    center_idx: torch.Tensor  # (B, G) indices of the centres among the N points
    idx: torch.Tensor  # (B, G, S) indices of each patch's points, nearest first
    neighborhoods: torch.Tensor  # (B, G, S, 3) patch points relative to their centre


def group_patches(points: torch.Tensor, num_patches: int = 128, patch_size: int = 32) -> Patches:
    """Group (B, N, 3) points into `num_patches` patches of `patch_size` points."""
    center_idx = farthest_point_sample(points, num_patches)  # (B, G)
    centers = torch.gather(points, 1, center_idx[..., None].expand(-1, -1, 3))  # (B, G, 3)
    idx = knn_points(centers, points, patch_size).idx  # (B, G, S)
    batch = torch.arange(points.shape[0], device=points.device)[:, None, None]
    neighborhoods = points[batch, idx] - centers[:, :, None, :]  # (B, G, S, 3)
    return Patches(centers, center_idx, idx, neighborhoods)
