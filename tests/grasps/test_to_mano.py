"""generate --hand mano with open-hand weights: MANO fitted to every grasp, its parameters,
meshes and fit errors written; MANO-trained weights sample MANO directly as before."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
from regiongrasp_cli.grasps.sampler import GraspSampler
from regiongrasp_cli.hand import HandModel, load_hand

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
CENTRE = "0,-0.04,0.045"
runner = CliRunner()


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A cache folder of this module's own: the MANO file is converted once for its tests."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REGIONGRASP_CACHE", str(tmp_path_factory.mktemp("cache")))
        mp.delenv("REGIONGRASP_MANO_MODEL", raising=False)
        yield


def _obj_vertices(path: Path) -> np.ndarray:
    return np.array([[float(x) for x in line.split()[1:4]] for line in path.read_text().splitlines() if line.startswith("v ")])


def test_open_weights_with_mano_write_fitted_mano_hands(tmp_path, random_weights, mano_file, cache):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "-c", CENTRE, "-n", "3", "--weights", str(random_weights),
                                 "--hand", "mano", "--mano-model", str(mano_file), "--out", str(out),
                                 "--refine", "--refine-steps", "2", "--metrics", "quick"])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "grasps.json").read_text())
    mano = load_hand("mano", mano_model=mano_file)
    assert doc["hand"]["id"] == mano.hand_id and doc["hand"]["num_vertices"] == 778
    assert doc["mano_fit"]["from_hand"] == "open-hand-v1" and doc["weights"]["hand_id"] == "open-hand-v1"
    data = np.load(out / "grasps.npz")
    assert data["vertices"].shape == (3, 778, 3) and data["before_refine_vertices"].shape == (3, 778, 3)
    for i, g in enumerate(doc["grasps"]):  # per grasp, in grasps.json and grasps.npz
        fit = g["mano_fit"]
        assert 0 < fit["joint_error_mm"] < 3 and 0 < fit["surface_error_mm"] < 3, fit
        assert fit["joint_error_mm"] == pytest.approx(data["mano_fit_joint_error_mm"][i])
        assert fit["surface_error_mm"] == pytest.approx(data["mano_fit_surface_error_mm"][i])
        assert "cr" in g["metrics"]  # the report measured the MANO hands and kept the fit rows
    assert doc["mano_fit"]["joint_error_mm"]["max"] == pytest.approx(data["mano_fit_joint_error_mm"].max(), abs=1e-3)
    # MANO fed the written parameters reproduces the written meshes.
    t = lambda k: torch.as_tensor(data[k])  # noqa: E731
    with torch.no_grad():
        posed = HandModel(mano)(global_orient=t("global_orient"), hand_pose=t("hand_pose"), betas=t("betas"),
                                transl=t("transl")).vertices.numpy()
    np.testing.assert_allclose(posed, data["vertices"], atol=1e-5)
    np.testing.assert_allclose(posed[1], _obj_vertices(out / "hands" / "grasp_001.obj"), atol=1e-5)
    np.testing.assert_array_equal(data["faces"], mano.faces)
    assert len(data["vs_thumb_pulp"]) == len(mano.vertex_sets["thumb_pulp"])


@pytest.mark.parametrize("args,message", [
    (["--mano-model", "/nonexistent/MANO_RIGHT.pkl"], "MANO model file not found"),
    ([], "--mano-model"),
])
def test_a_bad_or_missing_mano_model_is_one_line(tmp_path, random_weights, cache, args, message):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "-c", CENTRE, "--weights", str(random_weights), "--hand", "mano",
                                 *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not out.exists()


def test_the_env_variable_names_the_mano_model(random_weights, mano_file, cache, monkeypatch):
    monkeypatch.setenv("REGIONGRASP_MANO_MODEL", str(mano_file))
    sampler = GraspSampler.load(random_weights, hand="mano", device="cpu")
    assert sampler.asset.hand_id == "open-hand-v1" and sampler.fit_to.num_vertices == 778


def test_mano_trained_weights_sample_mano_without_a_fit(tmp_path, mano_file, cache):
    from tests.grasps.tiny import tiny_weights

    mano = load_hand("mano", mano_model=mano_file)
    weights = tiny_weights(tmp_path / "mano.safetensors", asset=mano)
    sampler = GraspSampler.load(weights, hand="mano", mano_model=str(mano_file), device="cpu")
    assert sampler.fit_to is None and sampler.asset.hand_id == mano.hand_id
    (_, _, grasps), = generate([MUG], [RegionRequest(center=(0.0, -0.04, 0.045))], sampler,
                               GenerateOptions(num_grasps=2, oversample=1))
    assert grasps.hand_id == mano.hand_id and grasps.vertices.shape == (2, 778, 3)
    assert grasps.mano_fit == [] and "mano_fit" not in grasps.meta


def test_hold_refuses_mano_trained_weights(tmp_path, mano_file, cache):
    """The grip test's hand is the open hand: --hold with weights for another hand is refused."""
    from tests.grasps.tiny import tiny_weights

    mano = load_hand("mano", mano_model=mano_file)
    weights = tiny_weights(tmp_path / "mano.safetensors", asset=mano)
    sampler = GraspSampler.load(weights, hand="mano", mano_model=str(mano_file), device="cpu")
    with pytest.raises(InputError, match="--hold needs weights for the open hand"):
        generate([MUG], [RegionRequest(center=(0.0, -0.04, 0.045))], sampler, GenerateOptions(num_grasps=2, hold=True))
