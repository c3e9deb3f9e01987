import numpy as np
import pytest
import trimesh

from regiongrasp_cli.objects.convex import cap_hull, convex_parts
from regiongrasp_cli.objects.families import make_object


def test_cap_hull_respects_the_vertex_cap():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    hull = cap_hull(sphere.vertices, 16)
    assert len(hull.vertices) <= 16 and hull.is_watertight and hull.volume > 0.5 * sphere.volume


@pytest.mark.parametrize("name,seed", [("mug", 0), ("toy", 1)])
def test_parts_are_capped_convex_and_cover_the_object(name, seed):
    mesh = make_object(name, seed)
    parts = convex_parts(mesh, max_hull_vertices=32)
    assert parts
    for p in parts:
        assert len(p.vertices) <= 32
        assert p.is_watertight and p.volume > 0
        assert p.is_convex
    # surface points lie in (or within 3 mm of) some part
    pts, _ = trimesh.sample.sample_surface(mesh, 500, seed=0)
    dist = np.min([np.maximum(trimesh.proximity.signed_distance(p, pts) * -1, 0) for p in parts], axis=0)
    assert np.quantile(dist, 0.95) < 0.003


def test_parts_are_deterministic():
    mesh = make_object("cup", 2)
    a, b = convex_parts(mesh), convex_parts(mesh)
    assert len(a) == len(b)
    for p, q in zip(a, b):
        np.testing.assert_array_equal(p.vertices, q.vertices)
