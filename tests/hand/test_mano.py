"""The user's MANO file: a synthetic file with MANO's layout round-trips; other pickles are refused."""

import pickle

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand import HandModel, load_hand, mano
from regiongrasp_cli.hand.asset import REQUIRED_SETS


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_synthetic_file_has_manos_layout(mano_file):
    _, fields = mano_file
    assert fields["v_template"].shape == (778, 3) and fields["f"].shape == (1538, 3)
    assert fields["J_regressor"].shape == (16, 778) and fields["posedirs"].shape == (778, 3, 135)
    assert fields["shapedirs"].shape == (778, 3, 10) and fields["kintree_table"].shape == (2, 16)


def test_round_trip_and_cache(mano_file, cache):
    path, fields = mano_file
    asset = load_hand("mano", mano_model=path)
    assert asset.hand_id.startswith("mano-") and len(asset.hand_id) == 13
    np.testing.assert_allclose(asset.v_template, fields["v_template"], atol=1e-6)
    np.testing.assert_array_equal(asset.faces, fields["f"].astype(np.int64))
    np.testing.assert_allclose(asset.j_regressor, fields["J_regressor"].toarray(), atol=1e-6)
    np.testing.assert_allclose(asset.weights, fields["weights"], atol=1e-6)
    np.testing.assert_allclose(asset.shapedirs, fields["shapedirs"], atol=1e-6)
    np.testing.assert_allclose(asset.posedirs, fields["posedirs"], atol=1e-6)
    np.testing.assert_allclose(asset.poses["rest"][3:], fields["hands_mean"], atol=1e-6)
    cached = list((cache / "hands").glob("mano-*.npz"))
    assert len(cached) == 1
    again = load_hand("mano", mano_model=path)  # from the cache
    np.testing.assert_array_equal(again.v_template, asset.v_template)
    for name in REQUIRED_SETS:
        np.testing.assert_array_equal(again.vertex_sets[name], asset.vertex_sets[name])


def test_rules_give_every_set_on_the_mano_layout(mano_file, cache):
    asset = load_hand("mano", mano_model=mano_file[0])
    for name in REQUIRED_SETS:
        assert len(asset.vertex_sets[name]) > 0, name
    assert len(asset.vertex_sets["wrist_loop"]) == 16
    mesh = trimesh.Trimesh(asset.v_template, asset.sealed_faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    tri = asset.v_template[asset.sealed_faces[len(asset.faces):]]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (normals @ normals.sum(0) > 0).all()  # the wrist fan does not fold
    pulp, dom = asset.vertex_sets["thumb_pulp"], asset.weights.argmax(1)
    assert (dom[pulp] == 15).all() and (dom[asset.tip_vertex_ids] == [15, 3, 6, 12, 9]).all()
    model = HandModel(asset)
    out = model(hand_pose=torch.zeros(1, 45))
    torch.testing.assert_close(out.vertices[0], model.v_template)
    assert out.joints.shape == (1, 21, 3)


def test_env_variable_points_at_the_file(mano_file, cache, monkeypatch):
    monkeypatch.setenv("REGIONGRASP_MANO_MODEL", str(mano_file[0]))
    assert load_hand("mano").num_vertices == 778


def test_a_pickle_naming_os_system_is_refused(tmp_path, cache):
    from synthetic_mano import malicious_bytes

    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            import os

            return (os.system, (f"touch {marker}",))

    for data in (malicious_bytes(), pickle.dumps({"v_template": Evil()}, protocol=2)):
        path = tmp_path / "MANO_RIGHT.pkl"
        path.write_bytes(data)
        with pytest.raises(InputError, match="refusing"):
            load_hand("mano", mano_model=path)
    assert not marker.exists()
    assert not (cache / "hands").exists() or not list((cache / "hands").iterdir())


@pytest.mark.parametrize("payload", [
    {"a": eval},  # builtins.eval
    {"a": pickle.Unpickler},  # any other class
    {"a": np.load},
])
def test_other_globals_are_refused(payload):
    with pytest.raises(InputError, match="refusing"):
        mano.read_mano_pickle(pickle.dumps(payload, protocol=2))


def test_bad_files(tmp_path, cache):
    with pytest.raises(InputError, match="not found"):
        load_hand("mano", mano_model=tmp_path / "missing.pkl")
    junk = tmp_path / "junk.pkl"
    junk.write_bytes(b"\x00\x01 not a pickle")
    with pytest.raises(InputError, match="cannot read"):
        load_hand("mano", mano_model=junk)
    wrong = tmp_path / "wrong.pkl"
    wrong.write_bytes(pickle.dumps({"v_template": np.zeros((778, 3))}, protocol=2))
    with pytest.raises(InputError, match="lacks"):
        load_hand("mano", mano_model=wrong)


def test_no_model_configured(monkeypatch):
    monkeypatch.delenv("REGIONGRASP_MANO_MODEL", raising=False)
    with pytest.raises(InputError, match="--mano-model"):
        load_hand("mano")
