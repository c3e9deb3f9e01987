"""A pickle that would run a command is refused on every path that reads files, and no
source file reads with an unrestricted unpickler."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from tests.reliability.bad_inputs import Boom, evil_pickle

SRC = Path(__file__).resolve().parents[2] / "src" / "regiongrasp_cli"


@pytest.fixture(autouse=True)
def no_marker():
    Path(Boom.marker).unlink(missing_ok=True)
    yield
    assert not Path(Boom.marker).exists(), "the pickle ran a command"


def evil_npz(path: Path, **arrays) -> Path:
    """An npz whose `vertices` (or given key) is an object array: np.savez pickles it."""
    np.savez(path, **{**arrays, "evil": np.array([Boom()], dtype=object)})
    return path


def test_no_unrestricted_unpickler_in_the_source():
    bad = []
    for path in SRC.rglob("*.py"):
        text = path.read_text()
        for pattern in (r"pickle\.loads?\(", r"allow_pickle\s*=\s*True", r"torch\.load\((?![^)]*weights_only=True)",
                        r"import dill|import joblib|import cloudpickle", r"np\.load\((?![^)]*allow_pickle=False)"):
            bad += [f"{path.relative_to(SRC)}: {m.group(0)}" for m in re.finditer(pattern, text)]
    assert bad == []


def test_every_npz_reader_bounds_its_arrays_first():
    """Each np.load in the source follows a limits.check_npz of the same file (zip bombs)."""
    unchecked = []
    for path in SRC.rglob("*.py"):
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            if "np.load(" in line and not any("check_npz(" in before for before in lines[max(0, i - 4):i]):
                unchecked.append(f"{path.relative_to(SRC)}:{i + 1}")
    assert unchecked == []


@pytest.mark.parametrize("suffix", [".pt", ".pkl", ".safetensors"])
def test_weights(tmp_path, suffix):
    from regiongrasp_cli.model.weights import load_weights

    path = tmp_path / f"w{suffix}"
    path.write_bytes(evil_pickle())
    with pytest.raises(InputError, match="not a readable safetensors file"):
        load_weights(path)


def test_trainer_state(tmp_path):
    """--resume of train and pretrain read trainer.pt through load_trainer_state."""
    from regiongrasp_cli.train.checkpoint import load_trainer_state

    path = tmp_path / "trainer.pt"
    path.write_bytes(evil_pickle())
    with pytest.raises(InputError, match="refused by the safe loader"):
        load_trainer_state(path)
    import torch

    torch.save({"step": 3, "rng": torch.zeros(2)}, path)  # a plain state still loads
    assert load_trainer_state(path)["step"] == 3


def test_mano_file():
    from regiongrasp_cli.hand.mano import read_mano_pickle

    with pytest.raises(InputError, match="not an array type"):
        read_mano_pickle(evil_pickle())


def test_hand_asset_cache(tmp_path):
    from regiongrasp_cli.hand.asset import read_asset

    with pytest.raises(InputError, match="cannot read hand asset"):
        read_asset(evil_npz(tmp_path / "mano-12345678.npz", v_template=np.zeros((3, 3))))


def test_grasps_file_metrics_and_viewer(tmp_path):
    from regiongrasp_cli.rundir.read import load_run, read_arrays
    from regiongrasp_cli.view.scene import NPZ_KEYS

    run = tmp_path / "run"
    run.mkdir()
    evil_npz(run / "grasps.npz", vertices=np.zeros((1, 3, 3)))
    (run / "grasps.json").write_text(json.dumps({"format": "regiongrasp-generate/1", "grasps": [{}]}))
    with pytest.raises(InputError, match="allow_pickle=False|Python objects"):
        load_run(run)
    with pytest.raises(InputError, match="allow_pickle=False|Python objects"):
        read_arrays(run, NPZ_KEYS)  # the viewer's read


def _pickled_dataset(tmp_path):
    """A one-shard grasp dataset folder whose shard holds a pickled object array."""
    root = tmp_path / "ds"
    root.mkdir()
    evil_npz(root / "shard-00000.npz", object_id=np.array(["a"]))
    (root / "manifest.json").write_text(json.dumps({"format": "regiongrasp-grasps/1", "num_grasps": 1,
                                                    "shards": [{"file": "shard-00000.npz", "num_grasps": 1}]}))
    return root


def test_grasp_dataset_shard(tmp_path):
    """train and synth --resume read shards through dataset.format (allow_pickle=False)."""
    from regiongrasp_cli.dataset.format import read_grasp_dataset, read_npz

    root = _pickled_dataset(tmp_path)
    with pytest.raises((InputError, ValueError), match="allow_pickle=False|pickle"):
        read_npz(root / "shard-00000.npz")
    with pytest.raises((InputError, ValueError), match="allow_pickle=False|pickle"):
        read_grasp_dataset(root)


def test_obman_and_grab_files(tmp_path):
    """ObMan's pickles and GRAB's object arrays go through the restricted unpickler."""
    from regiongrasp_cli.train.external import read_npz_objects, read_pickle_file

    pkl = tmp_path / "00000.pkl"
    pkl.write_bytes(evil_pickle())
    with pytest.raises(InputError):
        read_pickle_file(pkl)
    with pytest.raises(InputError):
        read_npz_objects(evil_npz(tmp_path / "s1_mug.npz", transl=np.zeros(3)))


def test_occupancy_cache_is_rebuilt_not_unpickled(tmp_path):
    from regiongrasp_cli.metrics.geometry import ObjectGeometry

    box = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    cache = evil_npz(tmp_path / "occupancy.npz", pitch=np.float64(2e-3))
    geom = ObjectGeometry(np.asarray(box.vertices), np.asarray(box.faces), np.zeros((1, 3)), np.zeros(1, np.int64))
    occ = geom.occupancy(pitch=2e-3, cache_file=str(cache))
    assert occ.pitch == 2e-3
    with np.load(cache, allow_pickle=False) as z:  # and the tampered file was replaced
        assert "evil" not in z.files


def test_object_cache_is_rebuilt_not_unpickled(tmp_path, monkeypatch):
    from regiongrasp_cli.objects import cache

    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path))
    box = trimesh.creation.box(extents=(0.04, 0.05, 0.06))
    folder = cache.ensure_geometry(box)
    (folder / "geometry.safetensors").write_bytes(evil_pickle())
    assert len(cache.geometry(box).mesh.faces) > 0


def test_train_on_a_pickled_shard_is_one_line(tmp_path):
    """The CLI path, not just the reader: one line, exit 2, no traceback."""
    from typer.testing import CliRunner

    from regiongrasp_cli.cli import app

    root = _pickled_dataset(tmp_path)
    result = CliRunner().invoke(app, ["train", "--dataset", str(root), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "error:" in lines[0] and "Traceback" not in result.output
    assert not (tmp_path / "run").exists()
