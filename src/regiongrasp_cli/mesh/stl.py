"""Read a binary STL with numpy alone, and weld an STL's corners into shared vertices.

A binary STL is an 80-byte header, a uint32 face count and 50 bytes a face (normal, three
corners as float32, a uint16 attribute). The count in the header is often wrong (exporters
leave it 0 or stale), so the file size decides: 84 + 50 n bytes is a binary STL of n faces.

An STL has no vertex list: each face stores its own three corners. `weld_corners` makes one
vertex of each set of exactly equal corners (bit for bit, -0 = +0), numbered in the order of
first appearance in the file, so vertex i is the i-th distinct corner met reading the faces
in order (what `--point-index` counts for an STL, binary or ASCII).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

_FACE = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])


def binary_stl_face_count(path: str | Path, size: int) -> int | None:
    """The number of faces if `path` (of `size` bytes) is a binary STL, else None (ASCII STL)."""
    with Path(path).open("rb") as f:
        head = f.read(4096)
    if len(head) < 84 or (size - 84) % 50:
        return None
    if head[:5].lower() == b"solid" and b"facet" in head:
        return None  # ASCII that happens to have a binary-looking size
    return (size - 84) // 50


def read_binary_stl(path: str | Path, faces: int) -> tuple[np.ndarray, np.ndarray]:
    """((V, 3) float64 welded vertices, (F, 3) int64 faces) of a binary STL of `faces` faces."""
    records = np.fromfile(Path(path), dtype=_FACE, count=faces, offset=84)
    return weld_corners(records["corners"].reshape(-1, 3))


def weld_corners(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((V, 3) float64 vertices, (F, 3) int64 faces) of (3F, 3) face corners, three a face in
    order: equal corners become one vertex, numbered by first appearance (module docstring)."""
    corners = np.ascontiguousarray(corners) + 0.0  # -0.0 + 0.0 is +0.0: equal values, equal bits
    if len(corners) == 0:
        return corners.astype(np.float64).reshape(0, 3), np.zeros((0, 3), dtype=np.int64)
    if corners.dtype == np.float32:  # x and y bits in one uint64: a two-key sort, twice as fast
        bits = corners.view(np.uint32)
        keys = [bits[:, 2].astype(np.uint64), (bits[:, 0].astype(np.uint64) << np.uint64(32)) | bits[:, 1]]
    else:
        bits = corners.astype(np.float64).view(np.uint64)
        keys = [bits[:, 2], bits[:, 1], bits[:, 0]]
    order = np.lexsort(keys)  # stable: equal corners keep their file order
    starts = np.zeros(len(order), dtype=bool)
    starts[0] = True
    for key in keys:
        ordered = key[order]
        starts[1:] |= ordered[1:] != ordered[:-1]
    first = order[starts]  # (V,) each distinct corner's first index in the file
    label = np.empty(len(first), dtype=np.int64)
    label[np.argsort(first)] = np.arange(len(first))
    index = np.empty(len(order), dtype=np.int64)
    index[order] = label[np.cumsum(starts) - 1]
    return corners[np.sort(first)].astype(np.float64), index.reshape(-1, 3)
