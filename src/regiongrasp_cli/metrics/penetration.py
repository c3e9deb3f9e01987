"""Interpenetration volume (1 mm grid, winding numbers) and penetration depth.

The grid: cells of side `pitch` (1 mm) on a lattice anchored at the object's bounding-box
minimum corner. IV counts the cells whose centres lie in the intersection of the hand's and
the object's bounding boxes and inside both the sealed hand and the object, each by fast
winding number > 0.5 (robust to a posed hand's self-intersections, where the cheaper
pseudonormal sign test measurably fails: a fist around a ball lost 40 % of the volume);
IV = count x pitch^3, in cm^3.

`interpenetration_volume_naive` tests every such cell against both meshes. The fast path
gives the same count with two savings:
- the object's occupancy of the lattice is computed once per object (`ObjectOccupancy`) and
  kept as a pyramid of "any cell inside" / "all cells inside" flags per block of 2^L cells;
- the hand is then tested octree-fashion: a block whose centre is farther than the block's
  radius from the hand surface is on one side of it as a whole (dropped if outside, counted
  in full where the object fills it); the rest split into 8 down to single cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from regiongrasp_cli.geometry.distance import MeshDistance, inside, signed_distance

_M3_TO_CM3 = 1e6
_CHILDREN = np.stack(np.meshgrid(*[np.arange(2)] * 3, indexing="ij"), -1).reshape(-1, 3)


def _overlap_box(a_vertices: np.ndarray, b_vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    lo = np.maximum(a_vertices.min(0), b_vertices.min(0))
    hi = np.minimum(a_vertices.max(0), b_vertices.max(0))
    if np.any(hi <= lo):
        return None
    return lo, hi


def _cell_range(origin: np.ndarray, lo: np.ndarray, hi: np.ndarray, pitch: float) -> tuple[np.ndarray, np.ndarray]:
    """Index range [i0, i1) of the cells whose centres origin + (i + 0.5) pitch lie in [lo, hi]."""
    i0 = np.ceil((lo - origin) / pitch - 0.5).astype(np.int64)
    i1 = np.floor((hi - origin) / pitch - 0.5).astype(np.int64) + 1
    return np.maximum(i0, 0), i1


def _centres(origin: np.ndarray, index: np.ndarray, pitch: float, size: int = 1) -> np.ndarray:
    """Centres of blocks of size^3 cells starting at integer cell indices (Q, 3)."""
    return origin + (index + size / 2.0) * pitch


def _radius(size: int, pitch: float) -> float:
    """Largest distance from a block's centre to one of its cell centres."""
    return float(np.sqrt(3.0) * (size - 1) / 2.0 * pitch)


def interpenetration_volume_naive(
    hand_vertices: np.ndarray,
    hand_sealed_faces: np.ndarray,
    object_vertices: np.ndarray,
    object_faces: np.ndarray,
    pitch: float = 1e-3,
) -> float:
    """Reference IV in cm^3: every cell of the overlap tested against both meshes.

    hand_vertices : (V, 3); hand_sealed_faces : (F', 3) watertight; object_vertices : (Vo, 3);
    object_faces : (Fo, 3). Metres in, cm^3 out.
    """
    hv = np.asarray(hand_vertices, dtype=np.float64)
    ov = np.asarray(object_vertices, dtype=np.float64)
    box = _overlap_box(hv, ov)
    if box is None:
        return 0.0
    origin = ov.min(0)
    i0, i1 = _cell_range(origin, *box, pitch)
    if np.any(i1 <= i0):
        return 0.0
    index = np.stack(np.meshgrid(*[np.arange(a, b) for a, b in zip(i0, i1)], indexing="ij"), -1).reshape(-1, 3)
    pts = _centres(origin, index, pitch)
    in_hand = inside(pts, hv, hand_sealed_faces)
    count = np.count_nonzero(inside(pts[in_hand], ov, object_faces))
    return float(count * pitch**3 * _M3_TO_CM3)


@dataclass(frozen=True, eq=False)
class ObjectOccupancy:
    """Which lattice cells of an object's bounding box are inside it, as a block pyramid.

    origin : (3,) the object's bounding-box minimum; pitch : cell side (m); shape : (3,) cells,
    padded to a multiple of 2^top_level; any_inside[L], all_inside[L] : bool grids of blocks of
    2^L cells (L = 0 is the cells themselves).
    """

    origin: np.ndarray
    pitch: float
    shape: np.ndarray
    any_inside: tuple
    all_inside: tuple

    @property
    def top_level(self) -> int:
        return len(self.any_inside) - 1

    @classmethod
    def build(cls, vertices: np.ndarray, faces: np.ndarray, pitch: float = 1e-3, top_level: int = 3,
              sign: str = "winding", distance: MeshDistance | None = None) -> "ObjectOccupancy":
        """Occupancy by octree refinement of signed distances (winding-number sign).

        vertices : (Vo, 3) metres; faces : (Fo, 3). Costs about a second for a mug-sized
        object; done once per object. distance: the object's `MeshDistance` when the caller
        has one (the same values; its trees serve every level, else built here once).
        """
        v = np.asarray(vertices, dtype=np.float64)
        if sign == "winding" and distance is None:
            distance = MeshDistance(v, faces)
        origin = v.min(0)
        top = 2**top_level
        cells = np.maximum(np.ceil((v.max(0) - origin) / pitch).astype(np.int64), 1)
        shape = -(-cells // top) * top
        occ = np.zeros(tuple(shape), dtype=bool)
        nblocks = shape // top
        starts = np.stack(np.meshgrid(*[np.arange(n) for n in nblocks], indexing="ij"), -1).reshape(-1, 3) * top
        size = top
        while len(starts):
            centres = _centres(origin, starts, pitch, size)
            sd = distance.signed_distance(centres) if sign == "winding" else signed_distance(centres, v, faces, sign)
            r = _radius(size, pitch)
            if size == 1:
                hit = starts[sd < 0]
                occ[hit[:, 0], hit[:, 1], hit[:, 2]] = True
                break
            full = starts[sd < -r]
            for s in full:
                occ[s[0]:s[0] + size, s[1]:s[1] + size, s[2]:s[2] + size] = True
            size //= 2
            near = starts[np.abs(sd) <= r]
            starts = (near[:, None, :] + _CHILDREN[None] * size).reshape(-1, 3)
        return cls._from_cells(origin, pitch, occ, top_level)

    def to_arrays(self) -> dict:
        """Plain arrays for an npz file (cell occupancy bit-packed; the pyramid is rebuilt)."""
        return {"origin": self.origin, "pitch": np.float64(self.pitch), "shape": self.shape,
                "top_level": np.int64(self.top_level), "bits": np.packbits(self.any_inside[0].reshape(-1))}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "ObjectOccupancy":
        shape = np.asarray(arrays["shape"], dtype=np.int64)
        occ = np.unpackbits(arrays["bits"], count=int(shape.prod())).astype(bool).reshape(tuple(shape))
        return cls._from_cells(np.asarray(arrays["origin"], np.float64), float(arrays["pitch"]), occ,
                               int(arrays["top_level"]))

    @classmethod
    def _from_cells(cls, origin: np.ndarray, pitch: float, occ: np.ndarray, top_level: int) -> "ObjectOccupancy":
        shape = np.asarray(occ.shape, dtype=np.int64)
        any_l, all_l = [occ], [occ]
        for level in range(1, top_level + 1):
            s = 2**level
            n = shape // s
            blocks = occ.reshape(n[0], s, n[1], s, n[2], s)
            any_l.append(blocks.any(axis=(1, 3, 5)))
            all_l.append(blocks.all(axis=(1, 3, 5)))
        return cls(origin, float(pitch), shape, tuple(any_l), tuple(all_l))

    def volume_cm3(self) -> float:
        """The object's volume as counted on the lattice (a check), cm^3."""
        return float(self.any_inside[0].sum() * self.pitch**3 * _M3_TO_CM3)


def interpenetration_volume(
    hand_vertices: np.ndarray,
    hand_sealed_faces: np.ndarray,
    object_vertices: np.ndarray,
    object_faces: np.ndarray,
    pitch: float = 1e-3,
    occupancy: ObjectOccupancy | None = None,
) -> float:
    """IV in cm^3, the same count as `interpenetration_volume_naive`, fast (see module doc).

    Pass the object's `occupancy` (ObjectOccupancy.build, same pitch) to reuse it across
    grasps; without it, it is built here.
    """
    hv = np.asarray(hand_vertices, dtype=np.float64)
    ov = np.asarray(object_vertices, dtype=np.float64)
    box = _overlap_box(hv, ov)
    if box is None:
        return 0.0
    occ = occupancy if occupancy is not None else ObjectOccupancy.build(ov, object_faces, pitch)
    if occ.pitch != pitch:
        raise ValueError(f"occupancy pitch {occ.pitch} differs from pitch {pitch}")
    i0, i1 = _cell_range(occ.origin, *box, pitch)
    i1 = np.minimum(i1, occ.shape)
    if np.any(i1 <= i0):
        return 0.0
    size = 2**occ.top_level
    b0, b1 = i0 // size, -(-i1 // size)
    starts = np.stack(np.meshgrid(*[np.arange(a, b) for a, b in zip(b0, b1)], indexing="ij"), -1).reshape(-1, 3) * size
    count = 0
    level = occ.top_level
    hand = None  # the hand's distance trees, built at the first query and kept for every level
    while len(starts):
        blocks = starts // size
        any_in = occ.any_inside[level][blocks[:, 0], blocks[:, 1], blocks[:, 2]]
        starts, blocks = starts[any_in], blocks[any_in]
        if not len(starts):
            break
        # Cells outside [i0, i1) are outside the overlap box, hence outside one of the meshes'
        # boxes; a block is only counted in full if the hand surely contains it, so they add 0.
        if hand is None:
            hand = MeshDistance(hv, hand_sealed_faces)  # = signed_distance(..., hv, faces), trees kept
        centres = _centres(occ.origin, starts, pitch, size)
        if size == 1:
            count += int(np.count_nonzero(hand.negative(centres)))  # any_inside at level 0 is the occupancy
            break
        sd = hand.signed_distance(centres)
        r = _radius(size, pitch)
        full = (sd < -r) & occ.all_inside[level][blocks[:, 0], blocks[:, 1], blocks[:, 2]]
        count += int(full.sum()) * size**3
        size //= 2
        level -= 1
        rest = starts[(sd <= r) & ~full]
        starts = (rest[:, None, :] + _CHILDREN[None] * size).reshape(-1, 3)
    return float(count * pitch**3 * _M3_TO_CM3)


def penetration_depth(hand_sd: np.ndarray) -> float:
    """Deepest hand vertex inside the object, in cm (0 when none is inside).

    hand_sd : (V,) signed distances of the hand vertices to the object, metres, negative inside.
    """
    sd = np.asarray(hand_sd)
    if sd.size == 0:
        return 0.0
    return float(max(0.0, -sd.min()) * 100.0)
