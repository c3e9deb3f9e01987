"""`regiongrasp merge`: every row of every source, the common columns, objects carried along."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.dataset.format import read_grasp_dataset, write_grasp_dataset
from regiongrasp_cli.dataset.merge import merge_datasets
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.train.dataset import load_training_data

from .conftest import euclidean_region, make_dataset


def _mesh_dataset(root, extra_column: str | None = None, size=0.05, seed=3):
    """Library-free grasps on one mesh the manifest lists (meshes/cube.obj)."""
    (root.parent / "meshes").mkdir(parents=True, exist_ok=True)
    trimesh.creation.box((size, size, size)).export(root.parent / "meshes" / "cube.obj")
    rng = np.random.default_rng(seed)
    arrays = {"object_id": np.array(["cube"] * 4), "global_orient": rng.normal(size=(4, 3)),
              "hand_pose": rng.normal(size=(4, 45)), "betas": np.zeros((4, 10)), "transl": rng.normal(size=(4, 3)),
              "region_center": rng.normal(size=(4, 3)), "region_size": np.full(4, 4)}
    if extra_column:
        arrays[f"q_{extra_column}"] = rng.uniform(size=4)
    return write_grasp_dataset(root, arrays, hand_id="tiny-hand", made={}, objects={"cube": "../meshes/cube.obj"},
                               quality={extra_column: "a test value"} if extra_column else None)


def test_merge_keeps_every_row_and_the_common_columns(tmp_path):
    a = make_dataset(tmp_path / "a", num_grasps=8, seed=0)
    b_src = read_grasp_dataset(make_dataset(tmp_path / "b0", num_grasps=6, seed=0)).arrays
    b_arrays = {k: v for k, v in b_src.items() if k != "q_penetration_mm"}
    b_arrays["q_epsilon"] = np.linspace(0, 1, 6)
    clouds = {oid: (np.load(tmp_path / "a" / "object_clouds.npz")[f"{oid}/points"],
                    np.load(tmp_path / "a" / "object_clouds.npz")[f"{oid}/normals"]) for oid in ("sphere", "box")}
    b = write_grasp_dataset(tmp_path / "b", b_arrays, hand_id="tiny-hand", made={}, object_clouds=clouds)
    s = merge_datasets([a, b], tmp_path / "m")
    got = read_grasp_dataset(tmp_path / "m")
    ra, rb = read_grasp_dataset(a).arrays, read_grasp_dataset(b).arrays
    assert s.rows == (8, 6) and got.num_grasps == 14 and s.objects == 2
    assert set(got.arrays) == set(ra) - {"q_penetration_mm"}
    for k in got.arrays:
        assert np.array_equal(got.arrays[k], np.concatenate([ra[k], rb[k]])), k
    made = got.manifest["made"]
    assert made["dropped_columns"] == {str(a): ["q_penetration_mm"], str(b): ["q_epsilon"]}
    assert [m["num_grasps"] for m in made["merged_from"]] == [8, 6]
    # the merged folder trains: the clouds came along
    ts = load_training_data(tmp_path / "m", num_points=256, num_patches=16, patch_size=16, region_size=4,
                            region_fn=euclidean_region)
    assert len(ts) == 14 and ts.object_index.max().item() == 1


def test_merge_copies_the_meshes_a_manifest_lists(tmp_path):
    a = _mesh_dataset(tmp_path / "x" / "a", "epsilon")
    b = _mesh_dataset(tmp_path / "y" / "b", "epsilon", seed=4)
    merge_datasets([a, b], tmp_path / "m")
    manifest = json.loads((tmp_path / "m" / "manifest.json").read_text())
    assert manifest["objects"] == {"cube": "meshes/0/cube.obj"}
    assert (tmp_path / "m" / "meshes" / "0" / "cube.obj").read_bytes() == (tmp_path / "x" / "meshes" / "cube.obj").read_bytes()
    assert manifest["quality"] == {"epsilon": "a test value"} and manifest["num_grasps"] == 8


def test_merge_refuses_what_it_cannot_keep_apart(tmp_path):
    a = _mesh_dataset(tmp_path / "x" / "a")
    b = _mesh_dataset(tmp_path / "y" / "b", size=0.06)  # another cube under the same id
    with pytest.raises(InputError, match="'cube' has different meshes"):
        merge_datasets([a, b], tmp_path / "m")
    t = make_dataset(tmp_path / "t", num_grasps=4, hand_id="other-hand")
    with pytest.raises(InputError, match="different hands"):
        merge_datasets([a, t], tmp_path / "m")
    c = make_dataset(tmp_path / "c", num_grasps=4, hand_id="tiny-hand")  # clouds for its objects only
    with pytest.raises(InputError, match="'cube' has no cloud"):
        merge_datasets([a, c], tmp_path / "m")
    with pytest.raises(InputError, match="are the same dataset"):
        merge_datasets([a, a], tmp_path / "m")
    with pytest.raises(InputError, match="at least two"):
        merge_datasets([a], tmp_path / "m")
    assert not (tmp_path / "m").exists() and not list(tmp_path.glob(".m*"))


def test_merge_command_writes_and_refuses_in_one_line(tmp_path):
    a, b = make_dataset(tmp_path / "a", num_grasps=4), make_dataset(tmp_path / "b", num_grasps=6)
    runner = CliRunner()
    res = runner.invoke(app, ["merge", str(a), str(b), "--out", str(tmp_path / "m")])
    assert res.exit_code == 0, res.output
    assert read_grasp_dataset(tmp_path / "m").num_grasps == 10
    res = runner.invoke(app, ["merge", str(a), str(b), "--out", str(tmp_path / "m")])
    assert res.exit_code != 0 and "already exists" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["merge", str(a), str(tmp_path / "nowhere"), "--out", str(tmp_path / "n")])
    assert res.exit_code != 0 and "no manifest.json" in res.output and not (tmp_path / "n").exists()
