"""Push-out: move hands that sink into the object back out, by translation alone.

The network often places a hand 1-3 cm inside a narrow object (a bottle, a box): its shape
wraps the object but the whole hand sits too deep. Moving it out along the object's outward
normal, without re-posing it, keeps the sampled grasp and puts its contacts back at the
surface. Two users, each with its own view of the surface:

- the screen's last resort (`grasps.generate`: when too few draws pass, every redraw
  included, the draws refused as sunk are pushed out, `pushed_out`, and screened again):
  the resampled cloud's tangent planes (`cloud_query`, no mesh needed, so point clouds get
  it too);
- `--refine`'s first phase (`grasps.refine`): the mesh's signed-distance grid.

Each pass moves a hand along the depth-weighted mean outward normal of its vertices deeper
than the tolerance, by the deepest one's excess depth (at most `max_step`); hands within the
tolerance do not move.

Shapes: K hands, Q vertices each, N cloud points.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

Query = Callable[[torch.Tensor], tuple[torch.Tensor, torch.Tensor]]


def push_out(vertices: torch.Tensor, query: Query, tolerance: float, iterations: int,
             max_step: float = 0.03) -> torch.Tensor:
    """(K, 3) translations that move each of K hands (vertices (K, Q, 3)) out until none of
    its vertices is deeper than `tolerance` (metres) or `iterations` passes have run.
    query(points (K, Q, 3)) -> signed distance (K, Q), negative inside, and outward unit
    normal (K, Q, 3)."""
    t = torch.zeros(vertices.shape[0], 3, dtype=vertices.dtype)
    active = torch.arange(vertices.shape[0])  # the hands still deeper than the tolerance
    for _ in range(iterations):
        sd, normal = query(vertices[active] + t[active, None])
        excess = (-sd - tolerance).clamp(min=0.0)  # (A, Q)
        deep = (excess > 0).any(1)
        if not bool(deep.any()):
            break
        active, excess, normal = active[deep], excess[deep], normal[deep]
        direction = torch.nn.functional.normalize((excess[..., None] * normal).sum(1), dim=-1)
        t[active] = t[active] + direction * excess.max(1).values.clamp(max=max_step)[:, None]
    return t


def sdf_query(sdf) -> Query:
    """The query of an `objects.sdf.SDFGrid` carrying its gradient."""
    from regiongrasp_cli.objects.sdf import query_sdf_normals

    return lambda points: query_sdf_normals(sdf, points)


def cloud_query(points: np.ndarray, normals: np.ndarray, tree=None) -> Query:
    """The query of a cloud (N, 3) with outward unit normals (N, 3): the signed distance to
    the tangent plane of each point's nearest cloud point, and that point's normal
    (`geometry.tangent`); `tree`: a cKDTree over `points` to reuse."""
    from scipy.spatial import cKDTree

    from regiongrasp_cli.geometry.tangent import tangent_plane_distance

    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    tree = cKDTree(points) if tree is None else tree

    def query(queries: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        signed, nearest = tangent_plane_distance(queries.detach().double().numpy(), tree, points, normals)
        return (torch.as_tensor(signed, dtype=queries.dtype),
                torch.as_tensor(normals[nearest], dtype=queries.dtype))

    return query


def pushed_out(hands, obj, probe_ids=None, tolerance: float | None = None, iterations: int = 8):
    """The `grasps.sampler.SampledHands` that the screen refuses as sunk (a checked vertex,
    of `probe_ids` or all, deeper than its MAX_DEPTH_M) moved out of the prepared object
    `obj` (its resampled cloud, model frame) until none of those vertices is deeper than
    `tolerance` (None: the screen's PUSH_OUT_M), where that leaves a hand shallower (a hand
    closed tighter than the object is wide stays); the others as they were; the same hands
    for tolerance 0."""
    from regiongrasp_cli.grasps.sampler import SampledHands
    from regiongrasp_cli.grasps.screen import MAX_DEPTH_M, PUSH_OUT_M

    tolerance = PUSH_OUT_M if tolerance is None else tolerance
    if tolerance <= 0 or not len(hands.vertices):
        return hands
    probe = hands.vertices if probe_ids is None else hands.vertices[:, probe_ids]
    probe = torch.as_tensor(probe, dtype=torch.float64)
    query = cloud_query(obj.points_model, obj.sample.normals)
    t = np.zeros((len(probe), 3))
    depth = (-query(probe)[0]).amax(1).numpy()
    deep = np.flatnonzero(depth > MAX_DEPTH_M)
    if len(deep):
        moved = push_out(probe[deep], query, tolerance, iterations)
        better = (-query(probe[deep] + moved[:, None])[0]).amax(1).numpy() < depth[deep]
        t[deep[better]] = moved[better].numpy()
    return SampledHands(hands.rotmats, (hands.transl + t).astype(hands.transl.dtype), hands.betas,
                        (hands.vertices + t[:, None]).astype(hands.vertices.dtype))
