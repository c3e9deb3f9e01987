"""Vertex-clustering decimation (Rossignac & Borrel 1993) for drawing large meshes.

The vertices are snapped to a regular grid, each occupied cell's vertices merged into their
mean, and faces that collapse (two corners in one cell) or repeat dropped; the grid is made
coarser until at most `max_faces` remain. Orientation of the surviving faces is kept. The
result is only for looking at (a picture at a few hundred pixels): it need not be closed.
"""

from __future__ import annotations

import numpy as np


def cluster_decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int, values: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(V, 3), (F, 3) -> (V', 3) float64, (F', 3) int64 with F' <= max_faces, and `values`
    (V,) per vertex averaged over each merged cell (None when not given); the input unchanged
    when it already has no more faces."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) <= max_faces:
        return v, f, values
    if max_faces < 1:
        raise ValueError(f"max_faces must be positive, got {max_faces}")
    lo = v.min(axis=0)
    extent = float((v.max(axis=0) - lo).max()) or 1.0
    cells = max(2, int(np.sqrt(max_faces / 2.0)))  # a surface of C x C cells has about 2 C^2 faces
    while True:
        key = np.floor((v - lo) / (extent / cells)).astype(np.int64)
        _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.reshape(-1)
        centres = np.zeros((len(counts), 3))
        np.add.at(centres, inverse, v)
        centres /= counts[:, None]
        nf = inverse[f]
        nf = nf[(nf[:, 0] != nf[:, 1]) & (nf[:, 1] != nf[:, 2]) & (nf[:, 0] != nf[:, 2])]
        _, first = np.unique(np.sort(nf, axis=1), axis=0, return_index=True)
        nf = nf[np.sort(first)]
        if len(nf) <= max_faces or cells <= 2:
            used = np.unique(nf)
            remap = np.full(len(centres), -1, dtype=np.int64)
            remap[used] = np.arange(len(used))
            merged = None
            if values is not None:
                merged = np.zeros(len(counts))
                np.add.at(merged, inverse, np.asarray(values, dtype=np.float64))
                merged = (merged / counts)[used]
            return centres[used], remap[nf], merged
        cells = max(2, int(cells * 0.8))
