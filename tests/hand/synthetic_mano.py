"""A synthetic MANO_RIGHT.pkl: MANO's exact layout (778 vertices, 1538 faces, sparse 16 x 778
J_regressor, posedirs 778 x 3 x 135, shapedirs 778 x 3 x 10, kintree_table 2 x 16, chumpy
objects) with a hand-shaped mesh: the open hand decimated by libigl to 1542 faces, then four
wrist-boundary edges collapsed (a disk with 778 vertices and 1538 faces has a 16-edge boundary,
as MANO's wrist does). The real MANO file cannot be shipped.
"""

from __future__ import annotations

import pickle
import sys
import types

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


def _collapse_boundary_edges(v: np.ndarray, f: np.ndarray, birth: np.ndarray, count: int):
    from regiongrasp_cli.hand.derive import boundary_loops

    for _ in range(count):
        loop = boundary_loops(f)[0]
        nxt = np.roll(loop, -1)
        for i in np.argsort(np.linalg.norm(v[loop] - v[nxt], axis=1)):
            a, b = int(loop[i]), int(nxt[i])
            has_a, has_b = (f == a).any(1), (f == b).any(1)
            shared = np.flatnonzero(has_a & has_b)
            neighbours = lambda x: set(f[(f == x).any(1)].ravel()) - {x}  # noqa: E731
            if len(shared) != 1 or len(neighbours(a) & neighbours(b)) != 1:
                continue
            v[a] = (v[a] + v[b]) / 2
            f = np.delete(f, shared[0], axis=0)
            f[f == b] = a
            f[f > b] -= 1
            v = np.delete(v, b, axis=0)
            birth = np.delete(birth, b)
            break
    return v, f, birth


def synthetic_mano_fields(seed: int = 0) -> dict:
    import igl

    from regiongrasp_cli.hand import load_hand

    hand = load_hand("open")
    v, f, _, birth = igl.decimate(hand.v_template.astype(np.float64), hand.faces.astype(np.int64), 1542)
    v, f, birth = _collapse_boundary_edges(np.asarray(v), np.asarray(f, dtype=np.int64), np.asarray(birth), 4)
    assert v.shape == (778, 3) and f.shape == (1538, 3), (v.shape, f.shape)
    rng = np.random.default_rng(seed)
    # Regressor: move each open-hand vertex's weight to its nearest synthetic vertex.
    nearest = cKDTree(v).query(hand.v_template.astype(np.float64))[1]
    reg = np.zeros((16, 778))
    for j in range(16):
        np.add.at(reg[j], nearest, hand.j_regressor[j].astype(np.float64))
    kintree = np.array([[4294967295, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14], list(range(16))], dtype=np.int64)
    return dict(
        v_template=v,
        f=f.astype(np.uint32),
        J_regressor=sp.csc_matrix(reg),
        weights=hand.weights[birth].astype(np.float64),
        posedirs=rng.normal(scale=1e-4, size=(778, 3, 135)),
        shapedirs=hand.shapedirs[birth].astype(np.float64),
        kintree_table=kintree,
        hands_mean=rng.normal(scale=0.1, size=45),
        hands_components=np.eye(45),
        bs_style="lbs",
        bs_type="lrotmin",
    )


def _fake_chumpy():
    """A module `chumpy.ch` with a class `Ch` that pickles its array as state['x'], like chumpy."""
    pkg = types.ModuleType("chumpy")
    mod = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, x):
            self.x = x
            self._dirty_vars = set()

        def __getstate__(self):
            return {"x": self.x, "_dirty_vars": self._dirty_vars}

    Ch.__module__ = "chumpy.ch"
    Ch.__qualname__ = "Ch"
    mod.Ch = Ch
    pkg.ch = mod
    return pkg, mod, Ch


def synthetic_mano_bytes(seed: int = 0) -> tuple[bytes, dict]:
    """(pickle bytes, the fields as plain arrays) with v_template and shapedirs as chumpy objects."""
    fields = synthetic_mano_fields(seed)
    pkg, mod, ch = _fake_chumpy()
    saved = {k: sys.modules.get(k) for k in ("chumpy", "chumpy.ch")}
    sys.modules["chumpy"], sys.modules["chumpy.ch"] = pkg, mod
    try:
        payload = dict(fields)
        payload["v_template"] = ch(fields["v_template"])
        payload["shapedirs"] = ch(fields["shapedirs"])
        data = pickle.dumps(payload, protocol=2)
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v
    return data, fields


class _Evil:
    def __reduce__(self):
        import os

        return (os.system, ("echo pwned > /dev/null",))


def malicious_bytes() -> bytes:
    """A pickle that would run os.system if loaded with pickle's default unpickler."""
    return pickle.dumps({"v_template": _Evil()}, protocol=2)
