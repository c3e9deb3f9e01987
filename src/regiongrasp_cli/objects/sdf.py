"""Signed distance to an object: a precomputed grid and a differentiable trilinear query.

Sign convention (metres):

- negative inside the object, positive outside, zero on the surface;
- beyond the grid the value is the grid value at the nearest grid point plus the distance to
  that point (positive, continuous, an upper bound on the true distance).

Grid values are exact point-to-mesh distances (`geometry.distance`, libigl; sign
"pseudonormal" by default, for closed solids) at every grid node inside the object
and within a band outside it (d below one coarse-cell diagonal, 4 * sqrt(3) * spacing);
further out they are trilinear from a 4x coarser exact grid (positive, within that band of
the truth), which keeps the build cheap where nothing touches the object.

Outward normals: `SDFGrid.with_gradient()` adds the grid's central-difference gradient as
three more channels, and `query_sdf_normals` interpolates distance and gradient in one
`grid_sample` call (the grasp synthesiser's energies need both at every step). A query
beyond the grid takes the normal at its clamped point.
Shapes: N query points, (X, Y, Z) grid nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

from typing import TYPE_CHECKING

import numpy as np

from regiongrasp_cli.geometry.distance import signed_distance

if TYPE_CHECKING:  # torch is imported where it is used, so cache builders need not load it
    import torch

COARSE = 4  # fine nodes per coarse cell


@dataclass(frozen=True, eq=False)
class SDFGrid:
    """values : (X, Y, Z) signed distances at nodes origin + spacing * (i, j, k);
    origin : (3,) metres; spacing : metres between nodes; gradient : (3, X, Y, Z) the
    distance's x, y, z derivatives at the nodes, or None (see `with_gradient`)."""

    values: torch.Tensor
    origin: torch.Tensor
    spacing: float
    gradient: torch.Tensor | None = None

    @property
    def upper(self) -> torch.Tensor:
        """(3,) position of the last grid node."""
        import torch

        return self.origin + self.spacing * (torch.tensor(self.values.shape, dtype=self.origin.dtype) - 1)

    def to(self, device=None, dtype=None) -> "SDFGrid":
        grad = None if self.gradient is None else self.gradient.to(device=device, dtype=dtype)
        return SDFGrid(self.values.to(device=device, dtype=dtype), self.origin.to(device=device, dtype=dtype),
                       self.spacing, grad)

    def with_gradient(self) -> "SDFGrid":
        """This grid with its `gradient` channels (central differences inside, one-sided at
        the faces), for `query_sdf_normals`."""
        import torch

        if self.gradient is not None:
            return self
        grad = torch.stack(torch.gradient(self.values, spacing=self.spacing), 0)  # (3, X, Y, Z)
        return SDFGrid(self.values, self.origin, self.spacing, grad.contiguous())


def _prepare(grid: SDFGrid, points: "torch.Tensor"):
    """Shared by the queries: grid in the points' dtype/device, clamped points (N, 3) and
    the distance (N,) from each point to the grid box (0 inside it)."""
    import torch

    if points.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {tuple(points.shape)}")
    values = grid.values.to(device=points.device, dtype=points.dtype)
    origin = grid.origin.to(device=points.device, dtype=points.dtype)
    size = torch.tensor([n - 1 for n in values.shape], device=points.device, dtype=points.dtype)
    upper = origin + grid.spacing * size
    flat = points.reshape(-1, 3)  # (N, 3)
    inside = torch.minimum(torch.maximum(flat, origin), upper)
    gap = torch.linalg.vector_norm(flat - inside, dim=-1)  # (N,)
    return values, origin, upper, size, inside, gap


def query_sdf(grid: SDFGrid, points: "torch.Tensor") -> "torch.Tensor":
    """Signed distance at `points` (..., 3) -> (...), trilinear in the grid, differentiable
    with respect to `points`. Computed in the points' dtype and on their device.

    Uses `torch.nn.functional.grid_sample` (one fused op; on this project's 2-core CPU its
    forward pass ran ~1.3x the speed of `query_sdf_reference`'s 8-corner gather, and
    forward + backward about 0.8x; it is tested against that reference)."""
    import torch.nn.functional as F

    values, origin, upper, _, inside, gap = _prepare(grid, points)
    u = (inside - origin) / (upper - origin) * 2 - 1  # (N, 3) in [-1, 1]
    # grid_sample's input is (1, C, D, H, W) = (1, 1, X, Y, Z) and its last coordinate
    # indexes W, so the query coordinates go in (z, y, x) order
    coords = u.flip(-1).reshape(1, 1, 1, -1, 3)
    d = F.grid_sample(values[None, None], coords, mode="bilinear", padding_mode="border", align_corners=True)
    return (d.reshape(-1) + gap).reshape(points.shape[:-1])


def query_sdf_normals(grid: SDFGrid, points: "torch.Tensor") -> tuple["torch.Tensor", "torch.Tensor"]:
    """Signed distance and outward unit normal at `points`: (B, Q, 3) -> ((B, Q), (B, Q, 3)).

    The same distance as `query_sdf` (trilinear, plus the distance to the grid box beyond
    it), differentiable in `points`; the normal is the trilinear gradient, normalised. The
    grid must carry its gradient (`SDFGrid.with_gradient()`)."""
    import torch
    import torch.nn.functional as F

    if grid.gradient is None:
        raise ValueError("query_sdf_normals needs a grid with gradient channels (SDFGrid.with_gradient())")
    values, origin, upper, _, inside, gap = _prepare(grid, points)
    grad = grid.gradient.to(device=points.device, dtype=points.dtype)
    vol = torch.cat([values[None], grad], 0)[None]  # (1, 4, X, Y, Z)
    u = (inside - origin) / (upper - origin) * 2 - 1  # (N, 3) in [-1, 1]
    coords = u.flip(-1).reshape(1, 1, 1, -1, 3)  # (z, y, x) order, as in `query_sdf`
    out = F.grid_sample(vol, coords, mode="bilinear", padding_mode="border", align_corners=True).reshape(4, -1)
    lead = points.shape[:-1]
    sd = (out[0] + gap).reshape(lead)
    normal = F.normalize(out[1:].T, dim=-1, eps=1e-9).reshape(*lead, 3)
    return sd, normal


def query_sdf_reference(grid: SDFGrid, points: "torch.Tensor") -> "torch.Tensor":
    """The same as `query_sdf`, written out: gather the 8 cell corners and blend them."""
    import torch

    values, origin, _, size, inside, gap = _prepare(grid, points)
    X, Y, Z = values.shape
    u = (inside - origin) / grid.spacing  # (N, 3) in node units
    cell = torch.minimum(torch.floor(u).detach(), size - 1).clamp_min(0)
    t = u - cell  # (N, 3) in [0, 1]
    i, j, k = cell.long().unbind(-1)
    flat = values.reshape(-1)
    base = (i * Y + j) * Z + k  # (N,)
    c000, c001 = flat[base], flat[base + 1]
    c010, c011 = flat[base + Z], flat[base + Z + 1]
    c100, c101 = flat[base + Y * Z], flat[base + Y * Z + 1]
    c110, c111 = flat[base + Y * Z + Z], flat[base + Y * Z + Z + 1]
    tx, ty, tz = t.unbind(-1)
    c00 = c000 + (c001 - c000) * tz
    c01 = c010 + (c011 - c010) * tz
    c10 = c100 + (c101 - c100) * tz
    c11 = c110 + (c111 - c110) * tz
    c0 = c00 + (c01 - c00) * ty
    c1 = c10 + (c11 - c10) * ty
    d = c0 + (c1 - c0) * tx  # (N,)
    return (d + gap).reshape(points.shape[:-1])


def _trilinear_np(coarse: np.ndarray, fx: np.ndarray, fy: np.ndarray, fz: np.ndarray) -> np.ndarray:
    """Trilinear upsampling of a (x, y, z) array at fractional node coordinates (separable)."""

    def along(a: np.ndarray, f: np.ndarray, axis: int) -> np.ndarray:
        i = np.minimum(np.floor(f).astype(int), a.shape[axis] - 2)
        t = (f - i).reshape([-1 if d == axis else 1 for d in range(3)])
        return np.take(a, i, axis=axis) * (1 - t) + np.take(a, i + 1, axis=axis) * t

    return along(along(along(coarse, fx, 0), fy, 1), fz, 2)


def build_sdf_values(mesh, spacing: float = 0.002, padding: float = 0.01, max_nodes: int = 160,
                     sign: str = "pseudonormal") -> tuple[np.ndarray, np.ndarray, float]:
    """Grid of signed distances around `mesh` (see module docstring).

    spacing : node step in metres (raised if an axis would need more than `max_nodes`);
    padding : margin around the mesh bounds. Returns (values (X, Y, Z) float64, origin (3,), spacing).
    """
    lo, hi = np.asarray(mesh.bounds[0], dtype=np.float64), np.asarray(mesh.bounds[1], dtype=np.float64)
    span = hi - lo + 2 * padding
    spacing = float(max(spacing, span.max() / (max_nodes - 1)))
    coarse_cells = np.maximum(np.ceil(span / (spacing * COARSE)).astype(int), 1)
    nodes = coarse_cells * COARSE + 1  # fine nodes per axis, aligned with the coarse grid
    origin = (lo + hi) / 2 - spacing * (nodes - 1) / 2
    coarse_axes = [origin[a] + spacing * COARSE * np.arange(coarse_cells[a] + 1) for a in range(3)]
    cg = np.stack(np.meshgrid(*coarse_axes, indexing="ij"), axis=-1).reshape(-1, 3)
    coarse = signed_distance(cg, mesh.vertices, mesh.faces, sign).reshape([len(a) for a in coarse_axes])
    f = [np.arange(n) / COARSE for n in nodes]
    values = _trilinear_np(coarse, *f)
    band = COARSE * spacing * np.sqrt(3.0)
    near = values < band  # inside (penetration depths matter) or close outside
    idx = np.nonzero(near)
    pts = origin + spacing * np.column_stack(idx)
    values[idx] = signed_distance(pts, mesh.vertices, mesh.faces, sign)
    return values, origin, spacing


def build_sdf_grid(mesh, spacing: float = 0.002, padding: float = 0.01, max_nodes: int = 160,
                   sign: str = "pseudonormal") -> SDFGrid:
    """`build_sdf_values` wrapped as a float32 `SDFGrid`."""
    import torch

    values, origin, spacing = build_sdf_values(mesh, spacing, padding, max_nodes, sign)
    return SDFGrid(torch.as_tensor(values, dtype=torch.float32), torch.as_tensor(origin, dtype=torch.float32), spacing)
