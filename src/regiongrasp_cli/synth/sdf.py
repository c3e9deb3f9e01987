"""A dense signed-distance grid of one object, queried differentiably in torch.

Sign convention (the project's): NEGATIVE INSIDE the object, positive outside, metres.
The grid holds the exact signed distance (libigl, fast-winding-number sign, via
`metrics.geometry.signed_distance`) at the nodes of a regular lattice over the object's
bounding box padded by `pad`; queries interpolate trilinearly (torch `grid_sample`, so
gradients flow to the query points). A query outside the lattice is clamped onto its box
and the distance from the box added: an upper bound that keeps pulling hands inwards.
The gradient channels (central differences of the grid) give outward surface normals.

Used by the optimiser only; the acceptance filters re-measure with exact distances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F


@dataclass(frozen=True, eq=False)
class SDFGrid:
    """values : (4, D, H, W) float32: signed distance, then its x, y, z gradient; indexed
    [c, z, y, x] as grid_sample wants; lo, hi : (3,) box corners (metres); pitch : metres."""

    values: torch.Tensor
    lo: torch.Tensor
    hi: torch.Tensor
    pitch: float

    def query(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Signed distance and outward unit normal at points.

        points : (B, Q, 3) metres -> sd (B, Q), normal (B, Q, 3). Differentiable in points.
        """
        return query_sdf(self, points)


def build_sdf_grid(vertices: np.ndarray, faces: np.ndarray, pitch: float = 0.004, pad: float = 0.03,
                   max_cells: int = 72) -> SDFGrid:
    """Sample the signed distance of a mesh on a lattice.

    vertices : (Vo, 3) metres; faces : (Fo, 3). The pitch is coarsened when the padded box
    would need more than `max_cells` nodes along a side (cost grows with the cube).
    """
    from regiongrasp_cli.metrics.geometry import signed_distance

    v = np.asarray(vertices, dtype=np.float64)
    lo = v.min(0) - pad
    hi = v.max(0) + pad
    pitch = max(pitch, float((hi - lo).max()) / (max_cells - 1))
    n = np.ceil((hi - lo) / pitch).astype(int) + 1
    hi = lo + (n - 1) * pitch
    axes = [lo[i] + pitch * np.arange(n[i]) for i in range(3)]
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")  # (nx, ny, nz)
    pts = np.stack([gx, gy, gz], -1).reshape(-1, 3)
    sd = signed_distance(pts, v, faces).reshape(n[0], n[1], n[2])
    grads = np.gradient(sd, pitch)  # list of three (nx, ny, nz)
    vol = np.stack([sd, *grads], 0)  # (4, nx, ny, nz)
    vol = np.ascontiguousarray(vol.transpose(0, 3, 2, 1))  # (4, nz, ny, nx) for grid_sample
    return SDFGrid(
        values=torch.from_numpy(vol.astype(np.float32)),
        lo=torch.tensor(lo, dtype=torch.float32),
        hi=torch.tensor(hi, dtype=torch.float32),
        pitch=float(pitch),
    )


def query_sdf(grid: SDFGrid, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """See `SDFGrid.query`. points : (B, Q, 3) -> ((B, Q), (B, Q, 3))."""
    like = dict(dtype=points.dtype, device=points.device)
    lo, hi = grid.lo.to(**like), grid.hi.to(**like)
    clamped = torch.minimum(torch.maximum(points, lo), hi)
    outside = (points - clamped).norm(dim=-1)  # (B, Q)
    coords = 2.0 * (clamped - lo) / (hi - lo) - 1.0  # (B, Q, 3) in [-1, 1], x first
    bsz, q = points.shape[:2]
    vol = grid.values.to(**like)[None].expand(bsz, -1, -1, -1, -1)  # (B, 4, D, H, W)
    out = F.grid_sample(vol, coords.reshape(bsz, q, 1, 1, 3), mode="bilinear", align_corners=True)
    out = out.reshape(bsz, 4, q)
    sd = out[:, 0] + outside
    normal = F.normalize(out[:, 1:].transpose(1, 2), dim=-1, eps=1e-9)  # (B, Q, 3)
    return sd, normal
