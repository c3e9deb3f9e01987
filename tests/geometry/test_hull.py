"""The capped hull: at most the cap, the extremes kept, the input itself when under it."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from regiongrasp_cli.geometry.hull import capped_hull_points, farthest_first, outward_hull


def test_under_the_cap_the_points_are_returned_as_they_are():
    box = np.asarray(trimesh.creation.box((0.02, 0.03, 0.04)).vertices)
    assert np.array_equal(capped_hull_points(box, 8), box)
    assert np.array_equal(capped_hull_points(box, 3), box)  # a cap below 4 caps nothing


def test_over_the_cap_a_spread_subset_of_hull_vertices():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    pts = capped_hull_points(sphere.vertices, 20)
    v, f = outward_hull(pts)
    assert len(v) <= 20
    assert cKDTree(sphere.vertices).query(pts)[0].max() == 0.0  # picked among the hull's vertices
    hull = trimesh.Trimesh(v, f, process=False)
    assert hull.is_watertight and hull.volume > 0.5 * sphere.volume  # outward: positive volume


def test_farthest_first_starts_at_the_extreme():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0.1, 0, 0], [-0.2, 0, 0]])
    assert farthest_first(pts, 2).tolist() == [1, 3]
