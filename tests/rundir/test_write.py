import json

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.grasps.result import GraspSet
from regiongrasp_cli.points.prepare import prepare_object
from regiongrasp_cli.points.region import select_region
from regiongrasp_cli.rundir.write import write_run


def _grasp_set(path, units="m", k=3):
    obj = prepare_object(path, units=units)
    region = select_region(obj, point_index=0)
    hand = trimesh.creation.box(extents=(0.02, 0.08, 0.1))  # a stand-in hand surface, model frame
    vertices = np.stack([np.asarray(hand.vertices) + (0.01 * i, 0, 0.1) for i in range(k)])
    return GraspSet(
        obj=obj, region=region, hand_id="test-box",
        global_orient=np.zeros((k, 3)), hand_pose=np.zeros((k, 45)), betas=np.zeros((k, 10)),
        transl=np.tile([0.0, 0.0, 0.1], (k, 1)), vertices=vertices,
        faces=np.asarray(hand.faces), sealed_faces=np.asarray(hand.faces),
        vertex_sets={"thumb_pulp": np.array([0, 1])},
        metrics=[{"cr": 1.0}] * k, meta={"version": "test", "seed": 0},
    )


def test_every_file_is_written_and_consistent(tmp_path, box_obj):
    grasps = _grasp_set(box_obj)
    out = write_run(grasps.run_content(), tmp_path / "run")
    names = {p.name for p in out.iterdir()}
    assert names == {"grasps.json", "grasps.npz", "hands", "object.obj", "region.ply", "scene.glb"}
    doc = json.loads((out / "grasps.json").read_text())
    assert doc["format"] == "regiongrasp-generate/1" and len(doc["grasps"]) == 3
    assert doc["hand"]["thumb_pulp_vertex_ids"] == [0, 1]
    assert len(doc["grasps"][0]["hand_pose"]) == 45 and doc["grasps"][0]["metrics"] == {"cr": 1.0}
    data = np.load(out / "grasps.npz")
    assert data["vertices"].shape == (3, 8, 3) and data["object_points"].shape == (2048, 3)
    hand0 = trimesh.load(out / "hands" / "grasp_000.obj", process=False)
    np.testing.assert_allclose(hand0.vertices, data["vertices"][0], atol=1e-6)
    scene = trimesh.load(out / "scene.glb")
    assert {"object", "grasp_000", "grasp_002"} <= set(scene.graph.nodes_geometry)
    # Hand vertices come back in the mesh's frame: model frame + offset.
    np.testing.assert_allclose(data["vertices"], grasps.vertices + grasps.obj.frame.offset, atol=1e-6)
    np.testing.assert_allclose(doc["grasps"][1]["transl"], grasps.transl[1] + grasps.obj.frame.offset, atol=1e-8)


def test_meshes_go_back_to_the_file_units(tmp_path):
    path = tmp_path / "box_cm.obj"
    trimesh.creation.box(extents=(8, 6, 4)).apply_translation((10, 0, 0)).export(path)
    grasps = _grasp_set(path, units="cm")
    out = write_run(grasps.run_content(), tmp_path / "run")
    data = np.load(out / "grasps.npz")
    np.testing.assert_allclose(data["vertices"], (grasps.vertices + grasps.obj.frame.offset) * 100, atol=1e-4)
    np.testing.assert_allclose(data["object_points"].mean(0), (10, 0, 0), atol=0.5)


def test_existing_folder_is_refused_then_replaced_with_overwrite(tmp_path, box_obj):
    grasps = _grasp_set(box_obj)
    out = write_run(grasps.run_content(), tmp_path / "run")
    with pytest.raises(InputError, match="already exists"):
        write_run(grasps.run_content(), out)
    write_run(_grasp_set(box_obj, k=2).run_content(), out, overwrite=True)
    assert len(json.loads((out / "grasps.json").read_text())["grasps"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box.obj", "run"]  # no .partial or .old left


def test_a_crash_mid_write_leaves_nothing(tmp_path, box_obj, monkeypatch):
    grasps = _grasp_set(box_obj)

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr("regiongrasp_cli.rundir.write.scene_glb", boom)  # the scene.glb writer
    with pytest.raises(RuntimeError):
        write_run(grasps.run_content(), tmp_path / "run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box.obj"]


def test_shape_mismatch_is_caught():
    with pytest.raises(ValueError, match="hand_pose"):
        GraspSet(obj=None, region=None, hand_id="x", global_orient=np.zeros((2, 3)), hand_pose=np.zeros((2, 44)),
                 betas=np.zeros((2, 10)), transl=np.zeros((2, 3)), vertices=np.zeros((2, 5, 3)),
                 faces=np.zeros((1, 3), int), sealed_faces=np.zeros((1, 3), int), vertex_sets={})


def test_outputs_get_the_usual_permissions_not_mkstemp_ones(tmp_path, box_obj):
    import os
    import stat

    umask = os.umask(0o022)
    try:
        out = write_run(_grasp_set(box_obj).run_content(), tmp_path / "run")
    finally:
        os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert stat.S_IMODE((out / "grasps.json").stat().st_mode) == 0o644


def test_scene_glb_reads_back_in_trimesh_with_names_geometry_and_colours():
    from regiongrasp_cli.outputs import scene_glb

    box = trimesh.creation.box(extents=(0.08, 0.06, 0.04))
    rgba = np.tile(np.array([10, 20, 30, 255], np.uint8), (len(box.vertices), 1))
    hand_faces = np.asarray(box.faces)
    parts = [("object", box.vertices, box.faces, rgba)]
    parts += [(f"grasp_{i:03d}", box.vertices + i, hand_faces, rgba) for i in range(3)]
    cloud = np.random.default_rng(0).normal(size=(50, 3))
    parts.append(("cloud", cloud, None, np.full((50, 4), 200, np.uint8)))
    data = scene_glb(parts)
    assert data[:4] == b"glTF" and int.from_bytes(data[8:12], "little") == len(data) and len(data) % 4 == 0
    import io

    scene = trimesh.load(io.BytesIO(data), file_type="glb")
    assert set(scene.graph.nodes_geometry) == {"object", "grasp_000", "grasp_001", "grasp_002", "cloud"}
    for i in range(3):
        mesh = scene.geometry[scene.graph[f"grasp_{i:03d}"][1]]
        np.testing.assert_allclose(mesh.vertices, box.vertices + i, atol=1e-6)
        np.testing.assert_array_equal(mesh.faces, box.faces)
        np.testing.assert_array_equal(mesh.visual.vertex_colors, rgba)
    points = scene.geometry[scene.graph["cloud"][1]]
    np.testing.assert_allclose(points.vertices, cloud, atol=1e-6)
    import json

    doc = json.loads(data[20:20 + int.from_bytes(data[12:16], "little")])
    assert len(doc["accessors"]) == 2 + 3 + 2 * 1 + 1 + 1  # faces and colours shared: 1 each for the hands
