"""Where a mesh sits changes nothing: a mesh 1,000 km from its origin gives the grasps (and
files, and metrics) it gives at the origin, and a translated mesh gives the very same grasps
moved by the translation (issue 19: "translation exact for every mesh").

float32 has 24 bits: at 1e6 m its spacing is 6 cm, so every step that goes to float32 first
centres in float64 (`points.sample.centred`, the model frame, `rundir.read.RunInput.origin`)
and every file keeps float64 positions for such a mesh (`outputs.far_from_origin`)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
from regiongrasp_cli.mesh.load import mesh_from_arrays
from regiongrasp_cli.points.prepare import prepare_object
from tests.reliability.bad_inputs import box, run_cli

pytestmark = pytest.mark.filterwarnings("ignore")
FAR = np.array([1e6, -1e6, 1e6])  # 1,000 km along each axis
CENTRE = np.array([0.03, 0.0, 0.0])  # on the box's +x face


@pytest.fixture(scope="module")
def home_and_far(shared, tmp_path_factory):
    """The same box at the origin and FAR away through `generate` (full metrics, no simulation:
    a simulation tells 1e-8 m apart, see the test below)."""
    root = tmp_path_factory.mktemp("far")
    folders = []
    for name, shift in (("home", np.zeros(3)), ("far", FAR)):
        mesh = box()
        mesh.apply_translation(shift)
        mesh.export(root / f"{name}.obj")
        centre = ",".join(repr(float(c)) for c in CENTRE + shift)
        run_cli(["generate", str(root / f"{name}.obj"), "--center", centre, "-n", "3", "--weights", str(shared["weights"]),
                 "--metrics", "full", "--no-simulate", "--out", str(root / name)], expect_ok=True)
        folders.append(root / name)
    return folders


def test_the_far_run_holds_the_home_grasps_moved(home_and_far):
    home, far = home_and_far
    a, b = (np.load(f / "grasps.npz") for f in (home, far))
    assert b["vertices"].dtype == np.float64 and a["vertices"].dtype == np.float32  # float64 only where needed
    for key in ("vertices", "transl", "object_points", "region_center"):
        np.testing.assert_allclose(b[key] - FAR, a[key], atol=1e-6, err_msg=key)
    np.testing.assert_array_equal(b["region_point_ids"], a["region_point_ids"])
    np.testing.assert_allclose(b["global_orient"], a["global_orient"], atol=1e-5)
    ja, jb = (json.loads((f / "grasps.json").read_text()) for f in (home, far))
    np.testing.assert_allclose(np.array(jb["region"]["center"]) - FAR, ja["region"]["center"], atol=1e-6)
    for ga, gb in zip(ja["grasps"], jb["grasps"]):
        np.testing.assert_allclose(np.array(gb["transl"]) - FAR, ga["transl"], atol=1e-6)


@pytest.mark.parametrize("name", ["object.obj", "hands/grasp_001.obj", "region.ply", "scene.glb"])
def test_every_file_keeps_the_far_positions(home_and_far, name):
    home, far = home_and_far

    def vertices(path):
        loaded = trimesh.load(path, process=False)
        return np.asarray(loaded.to_geometry().vertices if isinstance(loaded, trimesh.Scene) else loaded.vertices)

    np.testing.assert_allclose(vertices(far / name) - FAR, vertices(home / name), atol=1e-6)


def test_metrics_and_viewer_see_the_same_grasps(home_and_far):
    from regiongrasp_cli.view.scene import load_view_scene

    home, far = home_and_far
    ja, jb = (json.loads((f / "grasps.json").read_text()) for f in (home, far))
    for ga, gb in zip(ja["grasps"], jb["grasps"]):
        assert set(ga["metrics"]) == set(gb["metrics"]) and "iv_cm3" in ga["metrics"]
        for key, value in ga["metrics"].items():
            if isinstance(value, float):
                assert gb["metrics"][key] == pytest.approx(value, rel=1e-3, abs=1e-4), key
            else:
                assert gb["metrics"][key] == value, key
    sa, sb = load_view_scene(home), load_view_scene(far)
    np.testing.assert_allclose(sb.hand_vertices - FAR, sa.hand_vertices, atol=1e-6)
    np.testing.assert_allclose(sb.patch_vertices - FAR, sa.patch_vertices, atol=1e-6)


def test_the_metrics_reader_centres_the_run(home_and_far):
    from regiongrasp_cli.rundir.read import load_run

    home, far = home_and_far
    a, b = load_run(home), load_run(far)
    np.testing.assert_allclose(b.origin - FAR, a.origin, atol=1e-9)
    for key in ("vertices", "points", "object_vertices", "transl"):
        np.testing.assert_allclose(getattr(b, key), getattr(a, key), atol=1e-6, err_msg=key)
    assert np.abs(b.object_vertices).max() < 0.05  # float32 maths downstream get centimetres, not 1e6


def _own_meshes():
    """Meshes that are not bundled: a tilted capsule (trimesh) and a library mug exported."""
    from regiongrasp_cli.objects.library import load_mesh

    capsule = trimesh.creation.capsule(height=0.08, radius=0.02)
    capsule.apply_transform(trimesh.transformations.rotation_matrix(0.3, [1, 1, 0]))
    return {"capsule": capsule, "mug-0003": load_mesh("mug-0003")}


@pytest.mark.parametrize("shift", [(0.37, -1.25, 2.5), tuple(FAR)], ids=["metres", "1000km"])
@pytest.mark.parametrize("name", ["capsule", "mug-0003"])
def test_a_translated_mesh_gives_identical_grasps_moved(shared, name, shift):
    """The resampling, the patches, the region and the grasps do not depend on where the mesh
    sits: in the model frame they are the same numbers (to float64 rounding of the shift)."""
    from regiongrasp_cli.grasps.sampler import GraspSampler

    mesh, shift = _own_meshes()[name], np.asarray(shift)
    here = mesh_from_arrays(mesh.vertices, mesh.faces, name="here.obj")
    there = mesh_from_arrays(mesh.vertices + shift, mesh.faces, name="there.obj")
    a, b = prepare_object(here), prepare_object(there)
    np.testing.assert_array_equal(a.sample.face_ids, b.sample.face_ids)
    np.testing.assert_array_equal(a.center_idx, b.center_idx)
    np.testing.assert_array_equal(a.patch_idx, b.patch_idx)
    np.testing.assert_allclose(b.sample.points - shift, a.sample.points, atol=1e-9)
    np.testing.assert_allclose(b.points_model, a.points_model, atol=1e-8)
    centre = tuple(a.sample.points[100])
    sampler = GraspSampler.load(shared["weights"], device="cpu")
    opts = GenerateOptions(num_grasps=3, seed=0)
    ga = generate([here], [RegionRequest(center=centre)], sampler, opts)[0][2]
    gb = generate([there], [RegionRequest(center=tuple(np.asarray(centre) + shift))], sampler, opts)[0][2]
    np.testing.assert_array_equal(ga.region.point_ids, gb.region.point_ids)
    np.testing.assert_allclose(gb.vertices, ga.vertices, atol=1e-6)  # model frame
    np.testing.assert_allclose(gb.vertices_file() - shift, ga.vertices_file(), atol=1e-6)


def test_the_surface_sample_is_translation_exact_for_a_point_cloud():
    from regiongrasp_cli.points.sample import sample_point_cloud

    cloud, _ = trimesh.sample.sample_surface(trimesh.creation.icosphere(radius=0.04), 5000, seed=0)
    a, b = sample_point_cloud(cloud, 1024), sample_point_cloud(cloud + FAR, 1024)
    np.testing.assert_allclose(b.points - FAR, a.points, atol=1e-9)
    np.testing.assert_allclose(b.normals, a.normals, atol=1e-5)


def test_far_from_origin_decides_the_stored_precision():
    from regiongrasp_cli.outputs import far_from_origin, position_dtype

    cube = np.asarray(box().vertices)
    assert not far_from_origin(cube) and not far_from_origin(cube + 0.5)  # 16 sizes (1.4 m) out is near
    assert far_from_origin(cube + 2.0) and far_from_origin(cube + FAR)
    assert position_dtype(cube) is np.float32 and position_dtype(cube + FAR) is np.float64
    assert not far_from_origin(np.zeros((0, 3)))


def test_ply_and_glb_writers_keep_far_positions():
    from regiongrasp_cli.outputs import point_cloud_ply, scene_glb
    import io

    pts = np.asarray(box().vertices) + FAR
    ply = point_cloud_ply(pts, np.zeros_like(pts), np.zeros((len(pts), 3), np.uint8))
    assert b"property double x" in ply
    read = trimesh.load(io.BytesIO(ply), file_type="ply", process=False)
    np.testing.assert_allclose(np.asarray(read.vertices), pts, atol=1e-9)
    mesh = box()
    glb = scene_glb([("object", mesh.vertices + FAR, mesh.faces, np.full((8, 4), 255, np.uint8))])
    scene = trimesh.load(io.BytesIO(glb), file_type="glb", process=False)
    np.testing.assert_allclose(np.asarray(scene.to_geometry().vertices), mesh.vertices + FAR, atol=1e-6)
    near = scene_glb([("object", mesh.vertices, mesh.faces, np.full((8, 4), 255, np.uint8))])
    assert b"translation" not in near and b"property float x" in point_cloud_ply(
        mesh.vertices, np.zeros((8, 3)), np.zeros((8, 3), np.uint8))
