"""`regiongrasp train` and `regiongrasp pretrain` through the Typer app and main()."""

import io
import json
import sys

import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app, main
from regiongrasp_cli.train import handspec
from regiongrasp_cli.configs import to_toml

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


def _one_error_line(capsys, argv, match):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and err[0].startswith("error:") and match in err[0], err
    return err[0]


def test_plain_train_never_freezes_a_random_o_enc(tiny_dataset, tiny_toml, tmp_path, capsys):
    """A frozen O-Enc with nothing to load is the bundled one; one that cannot be is refused."""
    base = ["train", "--dataset", str(tiny_dataset), "--out", str(tmp_path / "r"), "--config", str(tiny_toml)]
    _one_error_line(capsys, base + ["--set", "train.freeze_o_enc=true"], "needs a pretrained O-Enc")
    assert not (tmp_path / "r" / "checkpoints").exists()


def test_resume_with_max_steps_extends_a_finished_run(tiny_dataset, tiny_toml, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--dataset", str(tiny_dataset), "--out", str(out), "--config", str(tiny_toml), "--json"]
    r = runner.invoke(app, args + ["--max-steps", "2"])
    assert r.exit_code == 0 and json.loads(r.stdout)["step"] == 2
    r = runner.invoke(app, args + ["--resume", "--max-steps", "4"])
    assert r.exit_code == 0, r.output
    facts = json.loads(r.stdout)
    assert facts["step"] == 4 and facts["model"]
    assert [row.split(",")[0] for row in (out / "log.csv").read_text().splitlines()[1:]] == ["1", "2", "3", "4"]
    assert "max_steps = 4" in (out / "config.toml").read_text()
    _one_error_line(capsys, args + ["--resume", "--max-steps", "3"], "at step 4")
    # pretrain extends the same way
    d = tmp_path / "meshes"
    d.mkdir()
    for i in range(5):
        trimesh.creation.box((0.03 + 0.01 * i, 0.04, 0.05)).export(d / f"b{i}.obj")
    pargs = ["pretrain", "--objects", str(d), "--out", str(tmp_path / "p"), "--config", str(tiny_toml), "--json"]
    assert json.loads(runner.invoke(app, pargs + ["--max-steps", "2"]).stdout)["step"] == 2
    r = runner.invoke(app, pargs + ["--resume", "--max-steps", "3"])
    assert r.exit_code == 0 and json.loads(r.stdout)["step"] == 3


def test_train_refuses_non_finite_numbers_and_negative_steps(tiny_dataset, tiny_toml, tmp_path, capsys):
    base = ["train", "--dataset", str(tiny_dataset), "--out", str(tmp_path / "r"), "--config", str(tiny_toml)]
    _one_error_line(capsys, base + ["--set", "optim.lr=nan"], "optim.lr must be a finite number, got nan")
    _one_error_line(capsys, base + ["--set", "optim.lr=inf"], "optim.lr must be a finite number, got inf")
    _one_error_line(capsys, base + ["--set", "loss.kl=-inf"], "loss.kl must be a finite number")
    _one_error_line(capsys, base + ["--max-steps", "-1"], "--max-steps must be positive, got -1")
    _one_error_line(capsys, base + ["--set", "train.max_steps=-1"], "train.max_steps must be >= 0")
    pre = ["pretrain", "--objects", str(tiny_dataset), "--out", str(tmp_path / "p"), "--config", str(tiny_toml)]
    _one_error_line(capsys, pre + ["--set", "pretrain.lr=nan"], "pretrain.lr must be a finite number")
    _one_error_line(capsys, pre + ["--max-steps", "-1"], "--max-steps must be positive")
    assert not (tmp_path / "r").exists() and not (tmp_path / "p").exists()


@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_signal_checkpoints_then_exits_non_zero(tiny_dataset, tiny_toml, tmp_path, sig, code):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from regiongrasp_cli.train.checkpoint import latest_checkpoint

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src"), "OMP_NUM_THREADS": "1"}
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("cli_worker.py")), "--dataset", str(tiny_dataset),
                             "--out", str(out), "--config", str(tiny_toml), "--max-steps", "40"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = out / "log.csv"
    deadline = time.time() + 60
    while time.time() < deadline and (not log.is_file() or len(log.read_text().splitlines()) < 3):
        time.sleep(0.2)
    proc.send_signal(getattr(signal, sig))
    stdout, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = err.strip().splitlines()
    step = int(latest_checkpoint(out).name.split("-")[1])
    assert len(lines) == 1 and f"stopped by {sig} at step {step}" in lines[0] and "--resume" in lines[0], err
    assert 2 <= step < 40 and stdout == "" and not (out / "model.safetensors").exists()


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_training_reports_each_step_and_prints_nothing(tiny_config, tiny_dataset, hand_spec, tmp_path, monkeypatch):
    """The loops call progress(step, total, note); the bar is the command's (tests/cli/test_progress.py)."""
    from regiongrasp_cli.train.loop import run_training
    from regiongrasp_cli.train.pretrain import run_pretraining

    from .conftest import euclidean_region

    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)
    calls = []
    run_training(tiny_config, tiny_dataset, tmp_path / "a", hand=hand_spec, region_fn=euclidean_region,
                 progress=lambda *a: calls.append(a), stop_after=3)
    assert [c[:2] for c in calls] == [(0, 8), (1, 8), (2, 8), (3, 8)]
    assert calls[0][2] == "" and all(c[2].startswith("loss ") for c in calls[1:])
    d = tmp_path / "meshes"
    d.mkdir()
    for i in range(5):
        trimesh.creation.box((0.03 + 0.01 * i, 0.04, 0.05)).export(d / f"b{i}.obj")
    calls.clear()
    run_pretraining(tiny_config, d, tmp_path / "p", progress=lambda *a: calls.append(a), stop_after=2)
    assert [c[0] for c in calls] == [0, 1, 2] and calls[-1][2].startswith("loss ")
    assert stream.getvalue() == ""  # the library never prints
