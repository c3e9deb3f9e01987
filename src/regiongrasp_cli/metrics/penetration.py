"""Interpenetration volume (1 mm grid, winding numbers) and penetration depth.

IV counts the cell centres of a regular grid (pitch 1 mm by default) laid over the
intersection of the two bounding boxes, starting at its minimum corner, that are inside both
the sealed hand and the object (fast winding number > 0.5); IV = count x pitch^3, in cm^3.

`interpenetration_volume` gives the same count as the plain grid (`..._naive`) but classifies
whole blocks of B^3 cells at once where the block lies farther than its half-diagonal from a
surface (a block entirely outside either mesh is skipped, one entirely inside both counts in
full); only blocks near a surface are tested cell by cell.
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
) -> float:
    """Reference IV in cm^3: test every grid cell centre against both meshes.

    hand_vertices : (V, 3); hand_sealed_faces : (F', 3) watertight; object_vertices : (Vo, 3);
    object_faces : (Fo, 3). Metres in, cm^3 out.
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
    in_hand = inside(pts, hv, hand_sealed_faces)
    in_both = np.zeros(len(pts), dtype=bool)
    in_both[in_hand] = inside(pts[in_hand], ov, object_faces)
    return float(np.count_nonzero(in_both) * pitch**3 * _M3_TO_CM3)


def interpenetration_volume(
    hand_vertices: np.ndarray,
    hand_sealed_faces: np.ndarray,
    object_vertices: np.ndarray,
    object_faces: np.ndarray,
    pitch: float = 1e-3,
    block: int = 4,
) -> float:
    """IV in cm^3 on the same grid as `interpenetration_volume_naive`, by blocks of block^3 cells.

    A block whose centre is farther than the block's cell-centre radius from a surface is on
    one side of it as a whole: skipped when outside either mesh, counted in full when inside
    both. The rest are tested cell by cell (hand first, then the object on the hand's hits).
    """
    hv = np.asarray(hand_vertices, dtype=np.float64)
    ov = np.asarray(object_vertices, dtype=np.float64)
    box = _overlap_box(hv, ov)
    if box is None:
        return 0.0
    lo, hi = box
    shape = _grid_shape(lo, hi, pitch)
    nblocks = -(-shape // block)  # ceil
    bindex = np.stack(np.meshgrid(*[np.arange(n) for n in nblocks], indexing="ij"), -1).reshape(-1, 3)
    bcentre = lo + (bindex * block + block / 2.0) * pitch
    # Farthest cell centre of a block from the block centre.
    radius = np.sqrt(3.0) * (block - 1) / 2.0 * pitch
    sd_hand = signed_distance(bcentre, hv, hand_sealed_faces)
    keep = sd_hand <= radius
    sd_obj = np.full(len(bcentre), np.inf)
    sd_obj[keep] = signed_distance(bcentre[keep], ov, object_faces)
    keep &= sd_obj <= radius
    full = keep & (sd_hand < -radius) & (sd_obj < -radius)
    # Cells of full blocks that fall outside the grid (ceil padding) are outside a bounding box.
    count = 0
    local = np.stack(np.meshgrid(*[np.arange(block)] * 3, indexing="ij"), -1).reshape(-1, 3)
    for sel, exact in ((full, False), (keep & ~full, True)):
        if not sel.any():
            continue
        cells = (bindex[sel][:, None, :] * block + local[None]).reshape(-1, 3)
        cells = cells[(cells < shape).all(1)]
        if not exact:
            count += len(cells)
            continue
        pts = _cell_centres(lo, cells, pitch)
        in_hand = inside(pts, hv, hand_sealed_faces)
        count += int(np.count_nonzero(inside(pts[in_hand], ov, object_faces)))
    return float(count * pitch**3 * _M3_TO_CM3)


def penetration_depth(hand_sd: np.ndarray) -> float:
    """Deepest hand vertex inside the object, in cm (0 when none is inside).

    hand_sd : (V,) signed distances of the hand vertices to the object, metres, negative inside.
    """
    sd = np.asarray(hand_sd)
    if sd.size == 0:
        return 0.0
    return float(max(0.0, -sd.min()) * 100.0)
