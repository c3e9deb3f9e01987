import numpy as np
import pytest
import trimesh

from regiongrasp_cli.mesh.load import mesh_from_arrays
from regiongrasp_cli.points.crop import crop_object, region_within_reach
from regiongrasp_cli.points.prepare import prepare_object
from regiongrasp_cli.points.region import select_region


def _prepared(mesh: trimesh.Trimesh, shift=(0.0, 0.0, 0.0), cloud: bool = False):
    v = np.asarray(mesh.vertices, dtype=np.float64) + np.asarray(shift)
    if cloud:
        pts, _ = trimesh.sample.sample_surface(mesh, 20000, seed=0)
        return prepare_object(mesh_from_arrays(pts + np.asarray(shift), None), num_points=512, num_patches=32, patch_size=16)
    return prepare_object(mesh_from_arrays(v, np.asarray(mesh.faces)), num_points=512, num_patches=32, patch_size=16)


def test_a_hand_sized_object_is_left_whole():
    obj = _prepared(trimesh.creation.box((0.08, 0.06, 0.1)))
    region = select_region(obj, center=(0.04, 0.0, 0.0), region_size=4)
    near, again = region_within_reach(obj, region, 0.15)
    assert near is obj and again is region and obj.within_m is None


@pytest.mark.parametrize("cloud", [False, True])
def test_a_long_rod_is_cropped_around_its_end(cloud):
    obj = _prepared(trimesh.creation.box((0.5, 0.03, 0.03)), cloud=cloud)
    end = (0.25, 0.0, 0.0)
    region = select_region(obj, center=end, region_size=4)
    near, again = region_within_reach(obj, region, 0.15)
    assert near.within_m == 0.15 and near.sample.points.shape == obj.sample.points.shape
    d = np.linalg.norm(near.sample.points - region.center, axis=1)
    assert d.max() <= 0.15 + 1e-9
    assert d.max() > 0.14  # the crop is filled out to its radius, not a sliver
    # the model frame sits in the crop (about 7 cm in from the end), not at the rod's middle
    assert 0.15 < near.frame.offset[0] < 0.2 and abs(obj.frame.offset[0]) < 0.01
    assert len(near.center_idx) == len(obj.center_idx) and near.patch_idx.shape == obj.patch_idx.shape
    # the region is chosen again on the crop, at the same place, the request kept as given
    assert np.linalg.norm(again.center - region.center) < 0.01
    np.testing.assert_array_equal(again.requested, region.requested)
    assert len(again.patch_ids) == 4 and again.mask.sum() == 4


def test_the_crop_does_not_depend_on_where_the_mesh_sits():
    rod = trimesh.creation.box((0.5, 0.03, 0.03))
    shift = np.array([1234.5, -20.25, 7.125])
    a, b = _prepared(rod), _prepared(rod, shift=shift)
    ra = select_region(a, center=(0.25, 0.0, 0.0), region_size=4)
    rb = select_region(b, center=tuple(np.array([0.25, 0.0, 0.0]) + shift), region_size=4)
    na, nb = crop_object(a, ra.center, 0.15, seed=0), crop_object(b, rb.center, 0.15, seed=0)
    np.testing.assert_allclose(nb.sample.points - shift, na.sample.points, atol=1e-9)
    np.testing.assert_array_equal(na.center_idx, nb.center_idx)


def test_a_crop_too_small_for_the_points_keeps_the_object_whole():
    """A cloud with fewer points within the reach than the model needs is used whole."""
    rod = trimesh.creation.box((0.5, 0.03, 0.03))
    pts, _ = trimesh.sample.sample_surface(rod, 1500, seed=0)
    obj = prepare_object(mesh_from_arrays(pts, None), num_points=512, num_patches=32, patch_size=16)
    region = select_region(obj, center=(0.25, 0.0, 0.0), region_size=4)
    near, again = region_within_reach(obj, region, 0.05)  # ~150 of the 1500 points lie within 5 cm
    assert near is obj and again is region


@pytest.mark.filterwarnings("ignore:mesh arrays is 2.083 m across")  # large on purpose
def test_big_faces_around_a_small_crop_are_sampled_within_it():
    """A 2 m box of 12 triangles, region at a corner: the crop is filled from the few big faces."""
    obj = _prepared(trimesh.creation.box((2.0, 0.5, 0.3)))
    corner = (1.0, 0.25, 0.15)
    region = select_region(obj, center=corner, region_size=4)
    near, _ = region_within_reach(obj, region, 0.15)
    assert near.within_m == 0.15
    assert np.linalg.norm(near.sample.points - region.center, axis=1).max() <= 0.15 + 1e-9
    # the three faces meeting at the corner all get points
    p = near.sample.points
    assert (np.abs(p[:, 0] - 1.0) < 1e-9).sum() > 50 and (np.abs(p[:, 1] - 0.25) < 1e-9).sum() > 50
    assert (np.abs(p[:, 2] - 0.15) < 1e-9).sum() > 50
