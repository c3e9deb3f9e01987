import numpy as np
import pytest
from scipy.spatial import cKDTree

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.points.sample import estimate_normals, sample_point_cloud, sample_surface
from tests.conftest import surface_distance


def test_count_on_surface_and_outward_normals(sphere_mesh):
    sample = sample_surface(sphere_mesh, 2048, seed=0)
    assert sample.points.shape == (2048, 3) and sample.normals.shape == (2048, 3)
    assert sample.points.dtype == np.float32
    assert surface_distance(sphere_mesh, sample.points).max() < 1e-6
    radial = sample.points / np.linalg.norm(sample.points, axis=1, keepdims=True)
    assert (radial * sample.normals).sum(1).min() > 0.95


def test_same_seed_same_points_other_seed_other_points(box_mesh):
    a, b = sample_surface(box_mesh, 512, seed=3), sample_surface(box_mesh, 512, seed=3)
    np.testing.assert_array_equal(a.points, b.points)
    c = sample_surface(box_mesh, 512, seed=4)
    assert not np.array_equal(a.points, c.points)


def test_coverage_is_even(sphere_mesh):
    """FPS spreads points: the largest gap is far smaller than for plain random sampling."""
    import trimesh

    sample = sample_surface(sphere_mesh, 1024, seed=0)
    rand, _ = trimesh.sample.sample_surface(sphere_mesh, 1024, seed=0)
    probe, _ = trimesh.sample.sample_surface(sphere_mesh, 20000, seed=1)
    gap_fps = cKDTree(sample.points).query(probe)[0].max()
    gap_rand = cKDTree(rand).query(probe)[0].max()
    assert gap_fps < 0.75 * gap_rand
    spacing_fps = cKDTree(sample.points).query(sample.points, k=2)[0][:, 1].min()
    spacing_rand = cKDTree(rand).query(rand, k=2)[0][:, 1].min()
    assert spacing_fps > 5 * spacing_rand


def test_area_weighting_on_a_box(box_mesh):
    """Each box face gets points in proportion to its area."""
    sample = sample_surface(box_mesh, 4096, seed=0)
    areas = box_mesh.area_faces
    share_by_normal = {}
    for axis in range(3):
        on = np.abs(sample.normals[:, axis]) > 0.9
        face_on = np.abs(box_mesh.face_normals[:, axis]) > 0.9
        share_by_normal[axis] = (on.mean(), areas[face_on].sum() / areas.sum())
    for got, want in share_by_normal.values():
        assert got == pytest.approx(want, abs=0.02)


def test_point_cloud_is_thinned_and_gets_normals(sphere_mesh):
    import trimesh

    points, _ = trimesh.sample.sample_surface(sphere_mesh, 5000, seed=0)
    sample = sample_point_cloud(points, 1024)
    assert sample.points.shape == (1024, 3) and sample.face_ids is None
    radial = sample.points / np.linalg.norm(sample.points, axis=1, keepdims=True)
    assert (radial * sample.normals).sum(1).min() > 0.9
    assert np.allclose(np.linalg.norm(estimate_normals(points[:200]), axis=1), 1.0)
    with pytest.raises(InputError, match="fewer than"):
        sample_point_cloud(points[:100], 1024)
