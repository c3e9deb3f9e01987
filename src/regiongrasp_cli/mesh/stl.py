"""Read a binary STL with numpy alone.

A binary STL is an 80-byte header, a uint32 face count and 50 bytes a face (normal, three
corners as float32, a uint16 attribute). The count in the header is often wrong (exporters
leave it 0 or stale), so the file size decides: 84 + 50 n bytes is a binary STL of n faces.
The result is what trimesh gives with `process=False`: three vertices a face, in file order.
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
    """((3F, 3) float64 vertices, (F, 3) int64 faces) of a binary STL of `faces` faces."""
    records = np.fromfile(Path(path), dtype=_FACE, count=faces, offset=84)
    vertices = records["corners"].reshape(-1, 3).astype(np.float64)
    return vertices, np.arange(len(vertices), dtype=np.int64).reshape(-1, 3)
