"""rundir's readers: what `write_run` wrote reads back, and a broken folder is one InputError."""

import json

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.rundir.format import FORMAT
from regiongrasp_cli.rundir.read import find_runs, load_run, read_arrays, read_doc, read_object_mesh
from regiongrasp_cli.rundir.write import write_measurable, write_run
from tests.rundir.test_write import _grasp_set


@pytest.fixture
def run(tmp_path, box_obj):
    grasps = _grasp_set(box_obj)
    return grasps, write_run(grasps.run_content(), tmp_path / "run")


def test_written_folder_reads_back(run):
    grasps, folder = run
    doc = read_doc(folder)
    assert doc["format"] == FORMAT and len(doc["grasps"]) == len(grasps)
    arrays = read_arrays(folder, ("vertices", "object_points"))
    loaded = load_run(folder)
    assert loaded.num_grasps == len(grasps) and not loaded.is_point_cloud
    # a mesh near its origin stays where it is (tests/reliability/test_far_meshes.py: a far one)
    np.testing.assert_array_equal(loaded.origin, np.zeros(3))
    np.testing.assert_allclose(loaded.vertices + loaded.origin, arrays["vertices"] * float(arrays["unit_scale"]))
    np.testing.assert_allclose(loaded.points + loaded.origin, arrays["object_points"] * float(arrays["unit_scale"]))
    np.testing.assert_array_equal(loaded.region_point_ids, grasps.region.point_ids)
    assert find_runs([folder.parent]) == [folder]


def test_measurable_folder_reads_like_the_full_one(run, tmp_path):
    grasps, folder = run
    small = tmp_path / "small"
    small.mkdir()
    write_measurable(grasps.run_content(), small)
    a, b = load_run(folder), load_run(small)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.object_vertices, b.object_vertices)
    assert a.object_key == b.object_key


def test_object_mesh_equals_trimesh_plain_or_not(run, tmp_path):
    _, folder = run
    v, f = read_object_mesh(folder / "object.obj")
    mesh = trimesh.load(folder / "object.obj", file_type="obj", force="mesh", process=False)
    assert np.array_equal(v, mesh.vertices) and np.array_equal(f, mesh.faces)
    grouped = tmp_path / "grouped.obj"  # a group line: not plain, read by trimesh
    grouped.write_text("g part\n" + (folder / "object.obj").read_text())
    v2, f2 = read_object_mesh(grouped)
    assert v2.shape == v.shape and f2.shape == f.shape


def test_doc_is_required_by_the_viewer_only(run):
    _, folder = run
    (folder / "grasps.json").write_text(json.dumps({"format": "other/1", "grasps": []}))
    with pytest.raises(InputError, match="not a generate result"):
        read_doc(folder)
    assert read_doc(folder, required=False)["format"] == "other/1"
    (folder / "grasps.json").unlink()
    assert read_doc(folder, required=False) == {}
    with pytest.raises(InputError, match="no grasps.json"):
        read_doc(folder)


def test_missing_and_mangled_arrays_are_named(run):
    _, folder = run
    with pytest.raises(InputError, match="lacks the array 'nothing'"):
        read_arrays(folder, ("vertices", "nothing"))
    with np.load(folder / "grasps.npz") as z:
        data = {k: z[k] for k in z.files}
    data["region_point_ids"] = data["region_point_ids"] + 10_000
    np.savez(folder / "grasps.npz", **data)
    with pytest.raises(InputError, match="region_point_ids has ids outside"):
        read_arrays(folder, ())


def test_object_mesh_is_parsed_once_per_file_version(tmp_path, monkeypatch):
    from regiongrasp_cli.rundir import read

    path = tmp_path / "object.obj"
    path.write_text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\n")
    calls = []
    real = read._parse_object_mesh
    monkeypatch.setattr(read, "_parse_object_mesh", lambda p: calls.append(p) or real(p))
    v1, f1 = read.read_object_mesh(path)
    v2, f2 = read.read_object_mesh(path)
    assert len(calls) == 1 and v2 is v1 and f2 is f1
    assert not v1.flags.writeable and not f1.flags.writeable  # shared: nobody may change them
    path.write_text("v 0 0 0\nv 0.06 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 2 3\nf 1 2 4\n")  # a new file
    v3, f3 = read.read_object_mesh(path)
    assert len(calls) == 2 and v3.shape == (4, 3) and f3.shape == (2, 3)
