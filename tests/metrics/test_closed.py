"""holding._closed (sort-based) against a plain edge count: closed and consistently oriented."""

from collections import Counter

import numpy as np
import trimesh

from regiongrasp_cli.metrics.holding import _closed


def _naive_closed(faces) -> bool:
    directed = Counter((int(a), int(b)) for f in faces for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])))
    return bool(len(faces)) and all(n == 1 and directed.get((b, a)) == 1 for (a, b), n in directed.items())


def test_closed_matches_an_edge_count():
    box = np.asarray(trimesh.creation.box().faces)
    sphere = np.asarray(trimesh.creation.icosphere(subdivisions=2).faces)
    flipped = box.copy()
    flipped[0] = flipped[0, ::-1]
    fin = np.concatenate([box, [[0, 1, 7]]])  # a third face on an edge
    cases = {"box": box, "sphere": sphere, "open": box[1:], "flipped": flipped, "fin": fin,
             "twice": np.concatenate([box, box]), "empty": np.zeros((0, 3), np.int64)}
    got = {name: _closed(f) for name, f in cases.items()}
    assert got == {name: _naive_closed(f) for name, f in cases.items()}
    assert got["box"] and got["sphere"] and not got["open"] and not got["flipped"]
