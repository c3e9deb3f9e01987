"""The pruned exact point-to-surface distance agrees with trimesh's (tree-based) one."""

import numpy as np
import trimesh

from regiongrasp_cli.points.region import closest_point_on_triangles, point_to_triangles_distance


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


def test_closest_point_on_triangles_matches_trimesh_in_every_region():
    """Random triangles and points far and near: every corner, edge and face case."""
    rng = np.random.default_rng(1)
    tri = rng.normal(size=(5000, 3, 3))
    for scale in (0.1, 1.0, 10.0):
        point = rng.normal(size=3) * scale
        want = trimesh.triangles.closest_point(tri, np.tile(point, (len(tri), 1)))
        np.testing.assert_allclose(closest_point_on_triangles(tri, point), want, atol=1e-12)


def test_closest_point_on_degenerate_triangles_is_finite():
    tri = np.array([[[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 0], [0, 0, 0], [0, 0, 0]]], dtype=float)
    got = closest_point_on_triangles(tri, np.array([0.5, 1.0, 0.0]))
    np.testing.assert_allclose(got, [[0.5, 0, 0], [0, 0, 0]])
