"""The pruned exact point-to-surface distance agrees with trimesh's (tree-based) one."""

import numpy as np
import trimesh

from regiongrasp_cli.points.region import point_to_triangles_distance


def test_matches_trimesh_closest_point():
    mesh = trimesh.creation.annulus(0.03, 0.04, 0.1)
    rng = np.random.default_rng(0)
    queries = rng.uniform(-0.08, 0.08, (40, 3))
    expected = trimesh.proximity.closest_point(mesh, queries)[1]
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    for q, e in zip(queries, expected):
        upper = float(np.linalg.norm(v - q, axis=1).min())
        assert abs(point_to_triangles_distance(v, f, q, upper=upper) - e) < 1e-9
        assert abs(point_to_triangles_distance(v, f, q) - e) < 1e-9
