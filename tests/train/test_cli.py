"""`regiongrasp train` and `regiongrasp pretrain` through the Typer app and main()."""

import json

import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app, main
from regiongrasp_cli.train import handspec
from regiongrasp_cli.model.config import to_toml

runner = CliRunner()


@pytest.fixture
def tiny_toml(tiny_config, tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(to_toml(tiny_config))
    return path


@pytest.fixture(autouse=True)
def stand_in_hand(monkeypatch, hand_spec):
    monkeypatch.setattr(handspec, "load_hand_spec", lambda name, num_points, mano_model=None: hand_spec)


def test_train_then_resume(tiny_dataset, tiny_toml, tmp_path):
    out = tmp_path / "run"
    args = ["train", "--dataset", str(tiny_dataset), "--out", str(out), "--config", str(tiny_toml)]
    r = runner.invoke(app, args + ["--max-steps", "2", "--set", "train.val_every=2", "--json"])
    assert r.exit_code == 0, r.output
    facts = json.loads(r.stdout)
    assert facts["step"] == 2 and facts["best_val_cr"] is not None and facts["model"].endswith("model.safetensors")
    assert (out / "log.csv").is_file() and (out / "config.toml").is_file()
    r = runner.invoke(app, args + ["--resume", "--json"])  # max_steps=2 is saved: nothing more to do
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["step"] == 2


def test_train_rejects_bad_config_and_mixed_resume(tiny_dataset, tiny_toml, tmp_path):
    base = ["train", "--dataset", str(tiny_dataset), "--out", str(tmp_path / "r"), "--config", str(tiny_toml)]
    r = runner.invoke(app, base + ["--set", "model.o_enc.widht=3"])
    assert r.exit_code == 2 and "unknown config key 'model.o_enc.widht'" in r.output
    r = runner.invoke(app, base + ["--set", "train.epochs=lots"])
    assert r.exit_code == 2 and "train.epochs must be an integer" in r.output
    r = runner.invoke(app, base + ["--resume", "--seed", "3"])
    assert r.exit_code == 2 and "--resume" in r.output
    r = runner.invoke(app, base[:-1] + ["nonexistent"])
    assert r.exit_code == 2 and "neither a file nor a bundled config" in r.output
    assert not (tmp_path / "r").exists()


def test_pretrain_command(tmp_path, tiny_toml, capsys):
    d = tmp_path / "meshes"
    d.mkdir()
    for i in range(5):
        trimesh.creation.box((0.03 + 0.01 * i, 0.04, 0.05)).export(d / f"b{i}.obj")
    r = runner.invoke(app, ["pretrain", "--objects", str(d), "--out", str(tmp_path / "p"), "--config", str(tiny_toml),
                            "--max-steps", "3", "--json"])
    assert r.exit_code == 0, r.output
    facts = json.loads(r.stdout)
    assert facts["step"] == 3 and facts["o_enc"].endswith("o_enc.safetensors")
    with pytest.raises(SystemExit) as exc:
        main(["pretrain", "--objects", str(tmp_path / "missing"), "--out", str(tmp_path / "q")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and len(err.strip().splitlines()) == 1
