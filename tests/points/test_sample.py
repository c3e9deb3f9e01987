import numpy as np
import pytest
from scipy.spatial import cKDTree

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.points.sample import (
    estimate_normals, resample, sample_point_cloud, sample_surface, sample_triangles, triangle_areas_normals,
)
from tests.conftest import surface_distance


def test_count_on_surface_and_outward_normals(sphere_mesh):
    sample = sample_surface(sphere_mesh, 2048, seed=0)
    assert sample.points.shape == (2048, 3) and sample.normals.shape == (2048, 3)
    assert sample.points.dtype == np.float64  # float64: where the mesh sits costs no precision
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


@pytest.mark.parametrize("seed", [0, 7])
def test_triangle_sampling_gives_trimesh_points_for_the_same_seed(box_mesh, sphere_mesh, seed):
    """Our sampler draws as trimesh.sample.sample_surface does: the very same points and
    faces, so the resampled clouds (and everything trained on them) are unchanged."""
    import trimesh

    for mesh in (box_mesh, sphere_mesh, trimesh.creation.annulus(0.03, 0.04, 0.1)):
        want, want_faces = trimesh.sample.sample_surface(mesh, 5000, seed=seed)
        got, got_faces = sample_triangles(mesh.vertices, mesh.faces, 5000, seed)
        np.testing.assert_array_equal(got_faces, want_faces)
        np.testing.assert_array_equal(got, want)
        areas, normals = triangle_areas_normals(mesh.vertices, mesh.faces)
        np.testing.assert_array_equal(areas, mesh.area_faces)
        np.testing.assert_allclose(normals, mesh.face_normals, atol=1e-15)


def test_zero_area_faces_get_zero_normals_and_no_points():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 1, 3]])  # the second is a line
    areas, normals = triangle_areas_normals(vertices, faces)
    assert areas.tolist() == [0.5, 0.0] and normals[1].tolist() == [0.0, 0.0, 0.0]
    _, face_ids = sample_triangles(vertices, faces, 200, seed=0)
    assert (face_ids == 0).all()


def test_resample_of_a_loaded_mesh_matches_the_trimesh_surface(box_obj):
    from regiongrasp_cli.mesh.load import load_mesh

    loaded = load_mesh(box_obj)
    a, b = resample(loaded, 512, seed=2), sample_surface(loaded.trimesh, 512, seed=2)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.normals, b.normals)
    np.testing.assert_array_equal(a.face_ids, b.face_ids)


def test_normals_of_a_box_stay_the_faces_normals(box_mesh):
    """A crease of 90 degrees is two sides: every point keeps its own face's normal exactly."""
    sample = sample_surface(box_mesh, 2048, seed=0)
    own = box_mesh.face_normals[sample.face_ids]
    assert np.abs(sample.normals - own).max() < 1e-6


def _noisy_sphere(noise_m: float, seed: int = 0):
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=6, radius=0.04)  # 82k faces, 0.6 mm edges
    rng = np.random.default_rng(seed)
    return trimesh.Trimesh(sphere.vertices + rng.normal(0.0, noise_m, sphere.vertices.shape), sphere.faces, process=False)


def test_normals_of_a_noisy_scan_follow_the_surface_not_its_faces():
    """0.15 mm of vertex noise on 0.6 mm faces scatters the face normals; a kept point's
    normal is the surface's over its neighbourhood, and none points inward."""
    noisy = _noisy_sphere(0.00015)
    sample = sample_surface(noisy, 2048, seed=0)
    radial = sample.points / np.linalg.norm(sample.points, axis=1, keepdims=True)
    ours = (radial * sample.normals).sum(1)
    raw = (radial * noisy.face_normals[sample.face_ids]).sum(1)
    assert np.median(raw) < np.cos(np.radians(15))  # the faces' normals: 18 degrees off, some inward
    assert raw.min() < 0.0
    assert np.median(ours) > np.cos(np.radians(7))  # ours: 5 degrees, none more than 21
    assert ours.min() > np.cos(np.radians(30))


def test_a_face_folded_over_by_noise_does_not_turn_its_point_inward():
    from regiongrasp_cli.points.sample import surface_normals

    rng = np.random.default_rng(0)
    candidates = np.c_[rng.uniform(-0.01, 0.01, (400, 2)), np.zeros(400)]  # a flat patch, normal +z
    normals = np.tile([0.0, 0.0, 1.0], (400, 1))
    normals[0] = [0.0, 0.0, -1.0]  # point 0's face is folded over
    out = surface_normals(candidates, normals, np.array([0, 1, 2]))
    assert np.allclose(out, [0.0, 0.0, 1.0], atol=1e-6)


@pytest.mark.parametrize("thickness, most", [(0.003, 0), (0.002, 0), (0.001, 10)])
def test_thin_plates_keep_each_side_its_own_normal(thickness, most):
    """A point's neighbours on a thin plate's far side face away: they do not overrule it (at
    1 mm, 3 of 2048 still take the far side's normal; without the check 281 did)."""
    import trimesh

    plate = trimesh.creation.box(extents=(0.1, 0.1, thickness))
    sample = sample_surface(plate, 2048, seed=0)
    assert ((sample.normals * plate.face_normals[sample.face_ids]).sum(1) < 0).sum() <= most


def test_a_cup_cloud_has_its_inner_wall_facing_into_the_cup():
    """Normals pointing away from the centroid turn a cup's inner wall inward (the example
    mug's cloud: 43 %); the walk over the neighbour graph keeps every side outward."""
    from pathlib import Path

    import trimesh

    mug = trimesh.load(Path(__file__).resolve().parents[2] / "examples" / "mug.obj", force="mesh")
    points, _ = trimesh.sample.sample_surface(mug, 20000, seed=1)
    sample = sample_point_cloud(np.asarray(points))
    _, _, tri = trimesh.proximity.closest_point(mug, sample.points)
    agree = (sample.normals * mug.face_normals[tri]).sum(1)
    assert (agree < 0).mean() < 0.005
    assert np.median(agree) > np.cos(np.radians(5))


def test_a_large_cloud_is_thinned_before_its_normals_are_estimated():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(300_000, 3))
    points = 0.05 * points / np.linalg.norm(points, axis=1, keepdims=True)
    sample = sample_point_cloud(points, 2048)
    assert ((sample.normals * sample.points).sum(1) > 0.95 * 0.05).all()  # outward and radial


def _cloud_inward_share(mesh, count: int, noise_m: float, seed: int) -> float:
    import trimesh

    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    points = np.asarray(points) + np.random.default_rng(seed).normal(0.0, noise_m, (count, 3))
    sample = sample_point_cloud(points)
    _, _, tri = trimesh.proximity.closest_point(mesh, sample.points)
    return float(((sample.normals * mesh.face_normals[tri]).sum(1) < 0).mean())


@pytest.mark.parametrize("seed", [2, 3])
def test_the_walk_does_not_cross_a_noisy_mug_wall(seed):
    """0.3 mm of noise on a 20k-point mug cloud: the walk once went through the 4 mm wall and
    turned the inside out (42 % inward on these seeds)."""
    from pathlib import Path

    import trimesh

    mug = trimesh.load(Path(__file__).resolve().parents[2] / "examples" / "mug.obj", force="mesh")
    assert _cloud_inward_share(mug, 20000, 0.0003, seed) < 0.01


def test_a_5_mm_board_cloud_keeps_both_faces_outward():
    import trimesh

    board = trimesh.creation.box(extents=(0.3, 0.2, 0.005))
    assert _cloud_inward_share(board, 100000, 0.0, 1) < 0.01


def test_one_stray_point_does_not_turn_a_cloud_inside_out():
    rng = np.random.default_rng(0)
    for trial in range(10):
        points = rng.normal(size=(20000, 3))
        points = 0.05 * points / np.linalg.norm(points, axis=1, keepdims=True)
        stray = rng.normal(size=3)
        points[0] = (0.07 + 0.08 * rng.random()) * stray / np.linalg.norm(stray)
        sample = sample_point_cloud(points)
        radial = sample.points / np.linalg.norm(sample.points, axis=1, keepdims=True)
        assert ((radial * sample.normals).sum(1) < 0).mean() < 0.01, trial
