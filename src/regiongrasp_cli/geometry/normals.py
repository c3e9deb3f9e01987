"""Area-weighted vertex normals of triangle meshes: each vertex gets the sum of its faces'
cross products (length twice the area, so larger faces weigh more), normalised. Outward for
outward-wound faces.

Three entry points over the same definition, for three callers' shapes and libraries:
- `vertex_normals`: one mesh, numpy (V, 3) -> (V, 3) (the hand's vertex sets, the viewer);
- `vertex_normals_at`: a batch of posed meshes and a subset of their vertices, numpy
  (M, V, 3) -> (M, P, 3), one sparse product for all M (the screen of grasps);
- `vertex_normals_torch`: a batch, torch (B, V, 3) -> (B, V, 3), differentiable (the fitting
  energies' inner loop).
tests/geometry/test_normals.py checks them against each other and the torch one against
its plain reference (tests/geometry/reference.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # torch is imported where it is used: the numpy callers need not load it
    import torch


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) area-weighted unit vertex normals of a triangle mesh (zero where undefined)."""
    tri = vertices[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # (F, 3), length = 2 area
    vn = np.zeros_like(vertices, dtype=np.float64)
    for corner in range(3):
        np.add.at(vn, faces[:, corner], fn)
    length = np.linalg.norm(vn, axis=1, keepdims=True)
    return np.divide(vn, length, out=np.zeros_like(vn), where=length > 0)


def vertex_normals_at(vertices: np.ndarray, faces: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """(M, V, 3) posed meshes, (F, 3) faces, (P,) vertex ids -> (M, P, 3) unit area-weighted
    normals of those vertices (only the faces round them are used)."""
    from scipy.sparse import csr_matrix

    ids = np.asarray(ids, dtype=np.int64)
    mine = np.zeros(vertices.shape[1], dtype=bool)
    mine[ids] = True
    faces = faces[mine[faces].any(axis=1)]  # only the faces round these vertices, in their order
    rows = np.repeat(np.arange(len(faces)), 3)
    incidence = csr_matrix((np.ones(len(rows)), (faces.reshape(-1), rows)), shape=(vertices.shape[1], len(faces)))[ids]
    a, b, c = (vertices[:, faces[:, k]] for k in range(3))
    face_n = np.cross(b - a, c - a)  # (M, F', 3), length = twice the area
    count = len(vertices)
    out = (incidence @ face_n.transpose(1, 0, 2).reshape(len(faces), count * 3))  # all meshes in one product
    out = out.reshape(len(ids), count, 3).transpose(1, 0, 2)  # (M, P, 3)
    return out / np.maximum(np.linalg.norm(out, axis=-1, keepdims=True), 1e-12)


def vertex_normals_torch(vertices: "torch.Tensor", faces: "torch.Tensor") -> "torch.Tensor":
    """Area-weighted outward vertex normals. vertices (B, V, 3), faces (F, 3) -> (B, V, 3).

    Written for speed in the optimiser's inner loop (forward + backward at B = 32 measured
    about 1.5x faster than gathering (B, F, 3, 3) triangles, `torch.cross` and three
    scatters): the corners are gathered with `index_select` (its backward is one
    `index_add`, not an accumulating `index_put`), the cross product is written out, and
    the three corners are scattered in one `index_add`. tests/geometry/reference.py has the
    plain version it is tested against."""
    import torch

    a = vertices.index_select(1, faces[:, 0])  # (B, F, 3)
    e1 = vertices.index_select(1, faces[:, 1]) - a
    e2 = vertices.index_select(1, faces[:, 2]) - a
    x1, y1, z1 = e1.unbind(-1)
    x2, y2, z2 = e2.unbind(-1)
    fn = torch.stack([y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2], dim=-1)  # (B, F, 3)
    vn = torch.zeros_like(vertices).index_add(1, faces.T.reshape(-1), fn.repeat(1, 3, 1))
    return torch.nn.functional.normalize(vn, dim=-1, eps=1e-12)
