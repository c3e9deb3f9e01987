import numpy as np
import pytest

from regiongrasp_cli.errors import InputError, RegionGraspWarning
from regiongrasp_cli.points.prepare import prepare_object
from regiongrasp_cli.points.region import region_patch_ids, select_region


def test_region_has_r_patches_nearest_the_centre(box_obj):
    obj = prepare_object(box_obj)
    region = select_region(obj, center=(0.14, 0.2, 0.3), region_size=16)  # middle of the +x face
    assert region.patch_ids.shape == (16,) and region.mask.sum() == 16
    assert region.off_surface == pytest.approx(0.0, abs=1e-9)
    centers = obj.sample.points[obj.center_idx]
    chosen = np.linalg.norm(centers[region.patch_ids] - region.center, axis=1)
    others = np.linalg.norm(centers[~region.mask] - region.center, axis=1)
    assert chosen.max() < others.min() + 0.01  # surface distance ~ straight distance on one face
    assert set(region.point_ids) <= set(obj.patch_idx[region.patch_ids].ravel())


def test_centre_and_vertex_index_select_the_same_region(box_obj):
    obj = prepare_object(box_obj)
    vertex = 3
    by_index = select_region(obj, point_index=vertex)
    by_centre = select_region(obj, center=tuple(obj.mesh.vertices[vertex]))
    assert by_index.anchor_index == by_centre.anchor_index
    np.testing.assert_array_equal(by_index.patch_ids, by_centre.patch_ids)


def test_region_stays_on_the_side_of_a_thin_wall(tube_obj):
    obj = prepare_object(tube_obj)
    region = select_region(obj, center=(0.04, 0.0, 0.0))
    radius = np.linalg.norm(obj.sample.points[region.point_ids][:, :2], axis=1)
    assert (radius > 0.035).all()  # all on the outer wall, none on the inner one 1 cm away


def test_disconnected_parts_fall_back_to_straight_distance():
    # Two separate clusters: the region fills the near cluster first, then takes the far one.
    g = np.random.default_rng(0)
    points = np.concatenate([g.normal(size=(64, 3)) * 0.01, g.normal(size=(64, 3)) * 0.01 + 1.0])
    ids = region_patch_ids(points, None, np.arange(128), anchor=0, region_size=70)
    assert set(range(64)) <= set(ids.tolist())


def test_frame_round_trip(tmp_path):
    import trimesh

    path = tmp_path / "box_cm.obj"
    trimesh.creation.box(extents=(8, 6, 4)).apply_translation((3, 1, 2)).export(path)
    obj = prepare_object(path, units="cm")
    x = np.array([[1.0, 2.0, 3.0], [10.0, 20.0, 30.0]])
    np.testing.assert_allclose(obj.frame.to_file(obj.frame.to_model(x)), x)
    assert abs(obj.points_model.mean(axis=0)).max() < 1e-6


def test_far_centre_is_an_error_and_near_one_warns(box_obj):
    obj = prepare_object(box_obj)
    with pytest.raises(InputError, match="from the surface"):
        select_region(obj, center=(0.3, 0.2, 0.3))
    with pytest.warns(RegionGraspWarning, match="off the surface") as caught:
        select_region(obj, center=(0.16, 0.2, 0.3))  # 2 cm off the +x face
    # a batch user learns which mesh and centre: the warning names both
    message = str(caught[0].message)
    assert obj.mesh.path.name in message and "--center 0.16,0.2,0.3" in message


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"point_index": 8}, "out of range"),
        ({"point_index": -1}, "out of range"),
        ({"center": (0.14, 0.2, 0.3), "region_size": 0}, "positive"),
        ({"center": (0.14, 0.2, 0.3), "region_size": 129}, "larger than"),
        ({}, "exactly one"),
        ({"center": (0.14, 0.2, 0.3), "point_index": 1}, "exactly one"),
    ],
)
def test_bad_region_arguments(box_obj, kwargs, message):
    obj = prepare_object(box_obj)
    with pytest.raises(InputError, match=message):
        select_region(obj, **kwargs)


def test_region_points_partition_the_cloud_and_contain_the_centre(tube_obj):
    from regiongrasp_cli.points.region import nearest_centers

    obj = prepare_object(tube_obj)
    points = obj.sample.points.astype(float)
    owner = nearest_centers(points, obj.sample.normals, obj.center_idx)
    assert owner.shape == (2048,) and owner.min() >= 0 and owner.max() < 128
    assert (owner[obj.center_idx] == np.arange(128)).all()  # each centre owns itself
    for centre in ((0.04, 0.0, 0.0), (0.0, 0.03, 0.02), (0.035, 0.0, 0.05)):
        region = select_region(obj, center=centre)
        assert region.anchor_index in set(region.point_ids)
        assert set(np.flatnonzero(np.isin(owner, region.patch_ids))) == set(region.point_ids)
