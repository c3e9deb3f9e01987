import json

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.view.scene import _is_closed, load_view_scene, region_weight, split_long_edges
from tests.view.conftest import NUM_GRASPS


def test_scene_holds_the_folder(run_scene, run_folder):
    doc = json.loads((run_folder / "grasps.json").read_text())
    data = np.load(run_folder / "grasps.npz")
    assert run_scene.num_grasps == NUM_GRASPS
    np.testing.assert_allclose(run_scene.hand_vertices, data["vertices"])
    np.testing.assert_array_equal(run_scene.region_ids, data["region_point_ids"])
    np.testing.assert_allclose(run_scene.anchor, data["object_points"][doc["region"]["center_point_id"]])
    assert run_scene.object_closed  # the mug is watertight
    assert run_scene.hand_faces.shape == data["sealed_faces"].shape
    # The region normal points out of the mug's side wall at -y.
    assert run_scene.region_normal[1] < -0.9


def test_region_patch_marks_the_region_and_only_near_it(run_scene):
    inside = run_scene.patch_weight >= 0.5
    assert inside.any() and (~inside).any()
    region_pts = run_scene.points[run_scene.region_ids]
    # Patch vertices marked inside lie within two point spacings of some region point.
    from scipy.spatial import cKDTree

    d, _ = cKDTree(region_pts).query(run_scene.patch_vertices[inside])
    assert d.max() < 0.012
    # Most region points have an inside patch vertex close by (the drawn area covers the region).
    d2, _ = cKDTree(run_scene.patch_vertices[inside]).query(region_pts)
    assert np.mean(d2 < 0.004) > 0.8
    assert len(run_scene.patch_faces) <= 40_000


def test_split_long_edges_keeps_a_closed_mesh_closed_and_bounds_edges():
    box = trimesh.creation.box(extents=(0.1, 0.01, 0.01))  # long thin faces
    v, f = split_long_edges(box.vertices, box.faces, 0.004, max_faces=10**6)
    edges = np.linalg.norm(v[f] - np.roll(v[f], 1, axis=1), axis=2)
    assert edges.max() <= 0.004 + 1e-12
    assert _is_closed(f)
    refined = trimesh.Trimesh(v, f, process=False)
    assert refined.is_watertight and np.isclose(refined.volume, box.volume)


def test_split_long_edges_stops_at_the_face_budget():
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    v, f = split_long_edges(box.vertices, box.faces, 1e-4, max_faces=500)
    assert 12 < len(f) <= 500 and _is_closed(f)


def test_region_weight_ignores_the_far_side_of_a_thin_wall():
    # Two parallel sheets 2 mm apart: the region is the top sheet, the query sits on the bottom one.
    xy = np.stack(np.meshgrid(np.linspace(0, 0.02, 6), np.linspace(0, 0.02, 6)), -1).reshape(-1, 2)
    top = np.c_[xy, np.full(len(xy), 0.002)]
    bottom = np.c_[xy, np.zeros(len(xy))]
    points = np.concatenate([top, bottom])
    normals = np.concatenate([np.tile([0, 0, 1.0], (len(xy), 1)), np.tile([0, 0, -1.0], (len(xy), 1))])
    in_region = np.r_[np.ones(len(xy), bool), np.zeros(len(xy), bool)]
    query = np.array([[0.01, 0.01, 0.0], [0.01, 0.01, 0.002]])
    qn = np.array([[0, 0, -1.0], [0, 0, 1.0]])
    w = region_weight(query, points, in_region, sigma=0.004, query_normals=qn, normals=normals)
    np.testing.assert_allclose(w, [0.0, 1.0], atol=1e-6)
    blind = region_weight(query, points, in_region, sigma=0.004)
    assert 0.2 < blind[0] < 0.8  # without normals the wall bleeds through


def _as_point_cloud_run(folder):
    """What a point-cloud input leaves: grasps.json says so, and there is no object mesh."""
    doc = json.loads((folder / "grasps.json").read_text())
    doc["mesh"]["is_point_cloud"] = True
    (folder / "grasps.json").write_text(json.dumps(doc))
    (folder / "object.obj").unlink()


def test_point_cloud_folder_has_no_object_mesh(run_copy):
    _as_point_cloud_run(run_copy)
    scene = load_view_scene(run_copy)
    assert scene.object_vertices is None and len(scene.patch_faces) == 0


def test_a_mesh_run_without_its_object_mesh_is_an_input_error(run_copy):
    (run_copy / "object.obj").unlink()
    with pytest.raises(InputError, match="object.obj does not exist"):
        load_view_scene(run_copy)


@pytest.mark.parametrize("breakage, message", [
    ("no_json", "no grasps.json"),
    ("bad_json", "not readable JSON"),
    ("wrong_format", "not a generate result"),
    ("no_npz", "no grasps.npz"),
    ("count", "grasps.json lists"),
])
def test_broken_folders_are_input_errors(run_copy, breakage, message):
    doc_path = run_copy / "grasps.json"
    if breakage == "no_json":
        doc_path.unlink()
    elif breakage == "bad_json":
        doc_path.write_text("{not json")
    elif breakage == "wrong_format":
        doc_path.write_text(json.dumps({"format": "something-else/1", "grasps": []}))
    elif breakage == "no_npz":
        (run_copy / "grasps.npz").unlink()
    elif breakage == "count":
        doc = json.loads(doc_path.read_text())
        doc["grasps"] = doc["grasps"][:2]
        doc_path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=message):
        load_view_scene(run_copy)


def test_a_file_is_not_a_folder(run_folder):
    with pytest.raises(InputError, match="is not a folder"):
        load_view_scene(run_folder / "grasps.json")


def test_remembered_neighbours_equal_a_fresh_query():
    """region_patch asks each vertex once (old vertices keep their place as edges split);
    the answers equal a fresh kNN query of all vertices."""
    from scipy.spatial import cKDTree

    from regiongrasp_cli.view.scene import _Neighbours

    rng = np.random.default_rng(0)
    points = rng.normal(size=(300, 3))
    ask = _Neighbours(points, 24)
    query = rng.normal(size=(50, 3))
    for grow in (0, 40, 0, 25):
        query = np.concatenate([query, rng.normal(size=(grow, 3))])
        dist, idx = ask(query)
        want_d, want_i = cKDTree(points).query(query, k=24)
        np.testing.assert_array_equal(dist, want_d)
        np.testing.assert_array_equal(idx, want_i)
    other = rng.normal(size=(30, 3))  # not an extension: asked afresh
    np.testing.assert_array_equal(ask(other)[1], cKDTree(points).query(other, k=24)[1])
