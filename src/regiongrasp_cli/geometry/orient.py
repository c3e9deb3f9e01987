"""Wind a triangle mesh's faces consistently and outward, keeping its vertices as they are.

Meshes come wound every way: a CAD export inside out, a scan or a merged scene with patches
wound against the rest. Everything downstream reads the winding as the outside (the sampled
points' normals, the screen's tangent planes, the signed distances of the metrics), so an
inside-out mug gets no grasp through the screen. `orient_outward`:

1. welds the vertices by exact position (for adjacency only: an OBJ's texture seams and an
   unwelded triangle soup still share edges), pairs the faces across each edge that exactly
   two faces share (edges of more faces, or of one, join nothing);
2. within each connected piece, flips the faces that traverse a shared edge in the same
   direction as their neighbour, by a breadth-first walk from the piece's first face (its
   winding is the piece's until step 3);
3. flips a closed piece (every edge shared by two of its faces) whose signed volume about
   its own centroid is negative (inside out), and the open pieces all together when their
   total signed volume about their common centroid is: an open piece alone may be concave
   though it faces out (a cup's inner wall cut off by a CAD export's T-junctions), and a
   scan's holes leave its surface open. A piece too flat or small to have an inside (`FLAT`)
   is left as step 2 wound it.

The vertices, their order and the face order are unchanged; only the columns of flipped
faces are reversed. A piece nested inside another as a cavity (a hollow ball modelled as two
shells) is wound outward like the rest: such meshes are not told apart, nor two separate
open objects of which one is inside out. Cost: about 1 s for a million faces already
consistent, 2-3 s where the walk turns faces.
"""

from __future__ import annotations

import numpy as np

# A piece is inside out when its signed volume is below -FLAT x its area^1.5 (both as summed
# here: 6 V and 2 A); a sphere's ratio is 0.2, a closed 10 x 10 x 0.1 cm plate's 0.007.
FLAT = 1e-4


def _face_pairs(welded: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(F, 3) welded faces -> the pairs of faces that share an edge of exactly two faces:
    (P,) first faces, (P,) second faces, (P,) whether the two traverse it the same way (one
    of them then wound against the other); and (F,) which faces have an edge in no pair (an
    open piece's border, an edge of three or more faces)."""
    edges = welded[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)  # face i owns rows 3i .. 3i + 2
    lo, hi = edges.min(axis=1), edges.max(axis=1)
    forward = edges[:, 0] < edges[:, 1]
    real = lo != hi  # a degenerate face's collapsed edge joins nothing
    rows = np.flatnonzero(real)
    key = lo[rows] * (int(welded.max()) + 1) + hi[rows]
    order = np.argsort(key, kind="stable")
    key, rows = key[order], rows[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    counts = np.diff(np.r_[starts, len(key)])
    two = starts[counts == 2]
    a, b = rows[two], rows[two + 1]
    fa, fb = a // 3, b // 3
    keep = fa != fb
    paired = np.zeros(len(key), dtype=bool)
    paired[two[keep]] = paired[two[keep] + 1] = True
    open_face = np.zeros(len(welded), dtype=bool)
    open_face[rows[~paired] // 3] = True  # an edge of one face, of three or more, or twice its own
    return fa[keep], fb[keep], (forward[a] == forward[b])[keep], open_face


def _consistent_flips(count: int, fa: np.ndarray, fb: np.ndarray, against: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which of `count` faces to flip so that every paired face agrees with its piece's first
    face, and each face's piece label: a breadth-first walk over the pairs from a virtual
    root joined to every piece's first face."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    graph = coo_matrix((np.ones(len(fa)), (fa, fb)), shape=(count, count)).tocsr()
    pieces, label = connected_components(graph, directed=False)
    if not against.any():
        return np.zeros(count, dtype=bool), label
    first = np.full(pieces, count)
    np.minimum.at(first, label, np.arange(count))
    root = count
    rows = np.r_[fa, fb, np.full(pieces, root)]
    cols = np.r_[fb, fa, first]
    walk = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(count + 1, count + 1)).tocsr()
    order, parent = breadth_first_order(walk, root, directed=True, return_predecessors=True)
    pair_key = np.minimum(fa, fb) * count + np.maximum(fa, fb)
    sort = np.argsort(pair_key)
    pair_key, pair_against = pair_key[sort], against[sort]
    nodes = order[1:].astype(np.int64)  # every face, parents first (csgraph gives int32)
    up = parent[nodes].astype(np.int64)
    tree_key = np.minimum(nodes, up) * count + np.maximum(nodes, up)
    found = np.searchsorted(pair_key, tree_key).clip(0, max(len(pair_key) - 1, 0))
    step = np.zeros(len(nodes), dtype=bool)
    if len(pair_key):
        step = (up != root) & (pair_key[found] == tree_key) & pair_against[found]
    flip = [False] * (count + 1)
    for node, above, s in zip(nodes.tolist(), up.tolist(), step.tolist()):
        flip[node] = flip[above] != s
    return np.asarray(flip[:count], dtype=bool), label


def _weld(v: np.ndarray) -> np.ndarray:
    """(V,) ids of the distinct positions of (V, 3) vertices (np.unique(axis=0)'s inverse, 3x faster)."""
    v = v + 0.0  # -0.0 and 0.0 are one position
    order = np.lexsort((v[:, 2], v[:, 1], v[:, 0]))
    ordered = v[order]
    new = np.r_[True, (ordered[1:] != ordered[:-1]).any(axis=1)]
    ids = np.empty(len(v), dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids


def _volume_area(tri: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per face of (F, 3, 3) triangles about (F, 3) or (3,) centres: 6 x its signed volume
    (the tetrahedron to the centre) and 2 x its area."""
    a, b, c = (tri[:, k] - centre for k in range(3))
    return np.einsum("ij,ij->i", a, np.cross(b, c)), np.linalg.norm(np.cross(b - a, c - a), axis=1)


def orient_outward(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, int]:
    """(V, 3) vertices, (F, 3) faces -> the faces wound consistently and outward (a copy
    where any changed, the input otherwise), and how many were flipped."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return f, 0
    welded = _weld(v)[f]
    fa, fb, against, open_face = _face_pairs(welded)
    flip, label = _consistent_flips(len(f), fa, fb, against)
    wound = np.where(flip[:, None], f[:, ::-1], f)
    tri = v[wound]
    pieces = int(label.max()) + 1
    centre = np.zeros((pieces, 3))
    np.add.at(centre, label, tri.mean(axis=1))
    centre /= np.bincount(label, minlength=pieces)[:, None]
    face_volume, face_area = _volume_area(tri, centre[label])
    volume = np.bincount(label, weights=face_volume, minlength=pieces)
    area = np.bincount(label, weights=face_area, minlength=pieces)
    closed = np.bincount(label, weights=open_face, minlength=pieces) == 0
    turn = closed & (volume < -FLAT * area ** 1.5)  # a flat or tiny piece has no inside: left as wound
    # Open pieces (a scan's holes; a CAD export's patches split by T-junctions, where an inner
    # wall's own volume is negative though it faces out) are judged together, about one centre.
    if not closed.all():
        part = ~closed[label]
        total, total_area = (x.sum() for x in _volume_area(tri[part], tri[part].reshape(-1, 3).mean(axis=0)))
        if total < -FLAT * total_area ** 1.5:
            turn |= ~closed
    flip ^= turn[label]
    changed = int(flip.sum())
    return (np.where(flip[:, None], f[:, ::-1], f) if changed else f), changed
