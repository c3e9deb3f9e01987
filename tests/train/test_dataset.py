"""The grasp dataset format: round trip, validation, object geometry, region masks."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.dataset.format import FORMAT, read_grasp_dataset, write_grasp_dataset
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.train.dataset import load_training_data, split_by_object

from .conftest import euclidean_region, make_dataset


def test_round_trip_and_hash(tmp_path):
    root = make_dataset(tmp_path / "g", num_grasps=16)
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["format"] == FORMAT and manifest["num_grasps"] == 16 and len(manifest["shards"]) == 3
    data = read_grasp_dataset(root)
    assert data.num_grasps == 16
    assert data.arrays["hand_pose"].shape == (16, 45) and data.arrays["hand_pose"].dtype == np.float32
    assert data.arrays["object_id"].tolist()[:2] == ["sphere", "box"]
    assert "q_penetration_mm" in data.arrays
    again = read_grasp_dataset(root)
    assert again.dataset_hash == data.dataset_hash
    other = read_grasp_dataset(make_dataset(tmp_path / "h", num_grasps=16, seed=1))
    assert other.dataset_hash != data.dataset_hash


def test_writer_refuses_bad_arrays_and_existing_folder(tmp_path):
    root = make_dataset(tmp_path / "g", num_grasps=4)
    arrays = {k: v for k, v in read_grasp_dataset(root).arrays.items()}
    with pytest.raises(InputError, match="already exists"):
        write_grasp_dataset(root, arrays, hand_id="x", made={})
    bad = dict(arrays, hand_pose=arrays["hand_pose"][:, :10])
    with pytest.raises(InputError, match="hand_pose"):
        write_grasp_dataset(tmp_path / "bad", bad, hand_id="x", made={})
    assert not (tmp_path / "bad").exists()
    with pytest.raises(InputError, match="missing arrays"):
        write_grasp_dataset(tmp_path / "bad", {"object_id": arrays["object_id"]}, hand_id="x", made={})
    with pytest.raises(InputError, match="unexpected array"):
        write_grasp_dataset(tmp_path / "bad", dict(arrays, quality=arrays["region_size"]), hand_id="x", made={})
    assert not list(tmp_path.glob(".bad*"))  # no temporary folder left behind


def test_reader_refuses_shards_with_different_columns(tmp_path):
    """Shards of one dataset hold the same columns; otherwise the concatenated columns would
    be of different lengths and misaligned rows."""
    root = make_dataset(tmp_path / "g", num_grasps=16)
    shards = json.loads((root / "manifest.json").read_text())["shards"]
    last = root / shards[-1]["file"]
    with np.load(last) as data:
        arrays = {k: data[k] for k in data.files if k != "q_penetration_mm"}
    np.savez(last, **arrays)
    with pytest.raises(InputError, match=r"columns differ from the first shard's \(q_penetration_mm\)"):
        read_grasp_dataset(root)


def test_index_columns_stay_integers(tmp_path):
    root = make_dataset(tmp_path / "g", num_grasps=4)
    arrays = dict(read_grasp_dataset(root).arrays)
    arrays["region_anchor"] = np.arange(4) * 500
    arrays["grasp_type"] = np.array([0, 1, 2, 1])
    out = read_grasp_dataset(write_grasp_dataset(tmp_path / "h", arrays, hand_id="x", made={})).arrays
    assert out["region_anchor"].dtype == np.int64 and out["region_anchor"].tolist() == [0, 500, 1000, 1500]
    assert out["grasp_type"].dtype == np.int64


def test_reader_rejects_foreign_folders(tmp_path):
    with pytest.raises(InputError, match="no manifest"):
        read_grasp_dataset(tmp_path)
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "other/1"}))
    with pytest.raises(InputError, match="format"):
        read_grasp_dataset(tmp_path)


def test_training_set_is_object_centred_with_region_masks(tmp_path):
    root = make_dataset(tmp_path / "g", num_grasps=8)
    ts = load_training_data(root, num_points=256, num_patches=16, patch_size=16, region_size=4, region_fn=euclidean_region)
    assert len(ts) == 8 and ts.hand_id == "tiny-hand"
    assert torch.allclose(ts.objects.points.mean(1), torch.zeros(2, 3), atol=1e-6)
    assert (ts.region_mask.sum(1) == 4).all()
    assert (ts.region_points.sum(1) > 0).all()
    # the region's points lie near its centre, which lies on the object
    raw = read_grasp_dataset(root).arrays
    for i in range(8):
        k = int(ts.object_index[i])
        centre = torch.as_tensor(raw["region_center"][i]) - ts.objects.centroid[k]
        pts = ts.objects.points[k][ts.region_points[i]]
        assert (pts - centre).norm(dim=1).min() < 0.01
    b = ts.batch(torch.tensor([0, 3]))
    assert b["neighborhoods"].shape == (2, 16, 16, 3) and b["region_mask"].shape == (2, 16)


def test_objects_from_meshes_use_the_shared_sampler_and_region(tmp_path):
    """Meshes listed in the manifest are resampled with points.sample and regions picked by
    points.region (the code path `generate` uses)."""
    mesh_dir = tmp_path / "meshes"
    mesh_dir.mkdir()
    trimesh.creation.box((0.05, 0.05, 0.05)).export(mesh_dir / "box.obj")
    arrays = {
        "object_id": np.array(["box"] * 2), "global_orient": np.zeros((2, 3)), "hand_pose": np.zeros((2, 45)),
        "betas": np.zeros((2, 10)), "transl": np.zeros((2, 3)),
        "region_center": np.array([[0.025, 0.0, 0.0], [0.0, 0.0, -0.025]]), "region_size": np.array([16, 16]),
    }
    root = tmp_path / "g"
    write_grasp_dataset(root, arrays, hand_id="tiny-hand", made={}, objects={"box": "../meshes/box.obj"})
    ts = load_training_data(root, num_points=2048, num_patches=128, patch_size=32, region_size=16)
    assert ts.objects.points.shape == (1, 2048, 3)
    # region around the +x face centre: mostly on that face, never on the far side
    on_px = ts.objects.points[0][ts.region_points[0]][:, 0]
    assert (on_px > 0.0).all() and (on_px > 0.024).float().mean() > 0.8
    on_nz = ts.objects.points[0][ts.region_points[1]][:, 2]
    assert (on_nz < 0.0).all() and (on_nz < -0.024).float().mean() > 0.8


def test_split_by_object_is_disjoint_and_stable():
    ids = [f"o{i}" for i in range(40)]
    a, b = split_by_object(ids, 0.1, 0)
    assert len(b) == 4 and not a & b and a | b == set(ids)
    assert split_by_object(ids, 0.1, 0) == (a, b)
    assert split_by_object(["x"], 0.5, 0) == ({"x"}, set())


def test_region_masks_are_cached(tmp_path, monkeypatch):
    from regiongrasp_cli.train import dataset as ds

    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "cache"))
    root = make_dataset(tmp_path / "g", num_grasps=4)
    first = load_training_data(root, num_points=256, num_patches=16, patch_size=16, region_size=4)
    assert len(list((tmp_path / "cache" / "regions").glob("*.npz"))) == 1
    calls = []
    monkeypatch.setattr("regiongrasp_cli.points.region.region_patch_ids", lambda *a: calls.append(a))
    again = load_training_data(root, num_points=256, num_patches=16, patch_size=16, region_size=4)
    assert not calls and torch.equal(first.region_mask, again.region_mask)
    assert torch.equal(first.region_points, again.region_points)
