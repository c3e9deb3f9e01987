"""Interpenetration volume (1 mm grid, winding numbers) and penetration depth.

IV counts the cell centres of a regular grid (pitch 1 mm by default) laid over the
intersection of the two bounding boxes, starting at its minimum corner, that are inside both
the sealed hand (fast winding number > 0.5) and the object (winding number, or the exact
pseudonormal test for a closed object mesh); IV = count x pitch^3, in cm^3.

`interpenetration_volume` gives the same count as the plain grid (`..._naive`) but classifies
whole blocks of cells at once where a block lies farther than its radius from a surface (a
block entirely outside either mesh is dropped, one entirely inside both counts in full) and
refines the rest octree-fashion, so only cells next to a surface are tested one by one.
"""

from __future__ import annotations

import numpy as np

from regiongrasp_cli.metrics.geometry import inside, signed_distance

_M3_TO_CM3 = 1e6


def _overlap_box(a_vertices: np.ndarray, b_vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    lo = np.maximum(a_vertices.min(0), b_vertices.min(0))
    hi = np.minimum(a_vertices.max(0), b_vertices.max(0))
    if np.any(hi <= lo):
        return None
    return lo, hi


def _grid_shape(lo: np.ndarray, hi: np.ndarray, pitch: float) -> np.ndarray:
    return np.maximum(np.ceil((hi - lo) / pitch - 1e-9).astype(np.int64), 1)


def _cell_centres(lo: np.ndarray, index: np.ndarray, pitch: float) -> np.ndarray:
    """(Q, 3) integer cell indices -> (Q, 3) cell centres."""
    return lo + (index + 0.5) * pitch


def interpenetration_volume_naive(
    hand_vertices: np.ndarray,
    hand_sealed_faces: np.ndarray,
    object_vertices: np.ndarray,
    object_faces: np.ndarray,
    pitch: float = 1e-3,
    object_sign: str = "winding",
    hand_sign: str = "winding",
) -> float:
    """Reference IV in cm^3: test every grid cell centre against both meshes.

    hand_vertices : (V, 3); hand_sealed_faces : (F', 3) watertight; object_vertices : (Vo, 3);
    object_faces : (Fo, 3). Metres in, cm^3 out. The inside tests are `hand_sign` and
    `object_sign` ("winding" or "pseudonormal", see metrics.geometry).
    """
    hv = np.asarray(hand_vertices, dtype=np.float64)
    ov = np.asarray(object_vertices, dtype=np.float64)
    box = _overlap_box(hv, ov)
    if box is None:
        return 0.0
    lo, hi = box
    shape = _grid_shape(lo, hi, pitch)
    index = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1).reshape(-1, 3)
    pts = _cell_centres(lo, index, pitch)
    in_hand = inside(pts, hv, hand_sealed_faces, hand_sign)
    in_both = np.zeros(len(pts), dtype=bool)
    in_both[in_hand] = inside(pts[in_hand], ov, object_faces, object_sign)
    return float(np.count_nonzero(in_both) * pitch**3 * _M3_TO_CM3)


def interpenetration_volume(
    hand_vertices: np.ndarray,
    hand_sealed_faces: np.ndarray,
    object_vertices: np.ndarray,
    object_faces: np.ndarray,
    pitch: float = 1e-3,
    block: int = 8,
    object_sign: str = "winding",
    hand_sign: str = "winding",
) -> float:
    """IV in cm^3 on the same grid as `interpenetration_volume_naive`, by octree refinement.

    The grid is covered by blocks of block^3 cells (block a power of 2). A block whose centre
    is farther than the block's cell-centre radius from a surface is on one side of it as a
    whole: dropped when outside either mesh, counted in full when inside both; the others
    split into 8 and are looked at again, down to single cells, which are classified by the
    sign of their signed distance (the same inside tests as the naive version).
    """
    if block < 1 or block & (block - 1):
        raise ValueError(f"block must be a power of 2, got {block}")
    hv = np.asarray(hand_vertices, dtype=np.float64)
    ov = np.asarray(object_vertices, dtype=np.float64)
    box = _overlap_box(hv, ov)
    if box is None:
        return 0.0
    lo, hi = box
    shape = _grid_shape(lo, hi, pitch)
    nblocks = -(-shape // block)  # ceil
    starts = np.stack(np.meshgrid(*[np.arange(n) for n in nblocks], indexing="ij"), -1).reshape(-1, 3) * block
    children = np.stack(np.meshgrid(*[np.arange(2)] * 3, indexing="ij"), -1).reshape(-1, 3)
    size = block
    count = 0
    while len(starts):
        centre = lo + (starts + size / 2.0) * pitch
        radius = np.sqrt(3.0) * (size - 1) / 2.0 * pitch
        sd_hand = signed_distance(centre, hv, hand_sealed_faces, hand_sign)
        alive = np.flatnonzero(sd_hand <= radius)
        sd_obj = signed_distance(centre[alive], ov, object_faces, object_sign)
        keep = sd_obj <= radius
        alive, sd_obj = alive[keep], sd_obj[keep]
        if size == 1:
            count += int(np.count_nonzero((sd_hand[alive] < 0) & (sd_obj < 0)))
            break
        full = (sd_hand[alive] < -radius) & (sd_obj < -radius)
        if full.any():
            # Cells of the block that lie on the grid (a full block is inside both boxes anyway).
            extent = np.clip(shape - starts[alive[full]], 0, size)
            count += int(extent.prod(axis=1).sum())
        size //= 2
        starts = (starts[alive[~full]][:, None, :] + children[None] * size).reshape(-1, 3)
        starts = starts[(starts < shape).all(1)]
    return float(count * pitch**3 * _M3_TO_CM3)


def penetration_depth(hand_sd: np.ndarray) -> float:
    """Deepest hand vertex inside the object, in cm (0 when none is inside).

    hand_sd : (V,) signed distances of the hand vertices to the object, metres, negative inside.
    """
    sd = np.asarray(hand_sd)
    if sd.size == 0:
        return 0.0
    return float(max(0.0, -sd.min()) * 100.0)
