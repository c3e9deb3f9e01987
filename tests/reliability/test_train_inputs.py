"""`train` / `pretrain` inputs that used to end in exit 1: a diverging learning rate, a seed
out of range, a manifest.json nested past the JSON depth limit. Each is exit 2 with one
`error:` line naming the problem, and nothing NaN on disk."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.reliability.bad_inputs import run_cli

pytestmark = pytest.mark.filterwarnings("ignore")
DATA = Path(__file__).resolve().parents[2] / "data" / "synth-val-v0"
SEED_RANGE = r"must be 0\.\.4294967295, got "


@pytest.fixture(scope="module")
def tiny_toml(tmp_path_factory) -> Path:
    from regiongrasp_cli.configs import to_toml
    from regiongrasp_cli.train.config import load_config
    from tests.train.conftest import tiny_overrides

    path = tmp_path_factory.mktemp("config") / "tiny.toml"
    path.write_text(to_toml(load_config("cpu", tiny_overrides())))
    return path


@pytest.fixture(autouse=True)
def cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path_factory.getbasetemp() / "train-inputs-cache"))


def error_line(argv: list[str], capsys) -> tuple[int, str]:
    """(exit code, the one stderr line) of a CLI call; asserts there is exactly one line."""
    capsys.readouterr()
    code = run_cli(argv)
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if l.strip() and not l.startswith("warning:")]
    assert "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "internal error" not in lines[0], lines[0]
    return code, lines[0]


def non_finite_files(root: Path) -> list[str]:
    """Every .safetensors file under `root` holding a NaN or inf."""
    import torch
    from safetensors.torch import load_file

    return [str(p) for p in root.rglob("*.safetensors")
            if any(v.is_floating_point() and not torch.isfinite(v).all() for v in load_file(str(p)).values())]


@pytest.mark.parametrize("command,lr,expect", [
    ("train", "optim.lr", r"^error: training diverged at step \d+ \(.+\): lower the learning rates \(optim\.lr 1e\+30"),
    ("pretrain", "pretrain.lr", r"^error: pretraining diverged at step \d+ \(.+\): lower pretrain\.lr \(1e\+30\)"),
])
def test_divergence_is_exit_2_and_leaves_only_finite_checkpoints(command, lr, expect, tiny_toml, tmp_path, capsys):
    section = "train" if command == "train" else "pretrain"
    out = tmp_path / "run"
    source = "--dataset" if command == "train" else "--objects"
    code, line = error_line([command, source, str(DATA), "--out", str(out), "--config", str(tiny_toml),
                             "--set", f"{lr}=1e30", "--set", f"{section}.checkpoint_every=1", "--max-steps", "6", "-q"],
                            capsys)
    assert code == 2 and re.search(expect, line), line
    assert non_finite_files(out) == []
    assert not (out / "model.safetensors").exists() and not (out / "o_enc.safetensors").exists()
    latest = out / "checkpoints" / (out / "checkpoints" / "latest").read_text().strip()
    assert (latest / "weights.safetensors").is_file()  # the step before the divergence, kept
    assert int(latest.name.removeprefix("step-")) < int(re.search(r"step (\d+)", line)[1])


def test_checkpoint_writer_refuses_non_finite_weights(tmp_path):
    import torch

    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.train.checkpoint import latest_checkpoint, save_checkpoint

    good = save_checkpoint(tmp_path, 1, {"w": torch.ones(2)}, {}, {"step": 1})
    for bad in (float("nan"), float("inf")):
        with pytest.raises(InputError, match=r"step 2: tensor 'w' holds NaN or inf; no checkpoint written"):
            save_checkpoint(tmp_path, 2, {"w": torch.tensor([1.0, bad])}, {}, {"step": 2})
    assert latest_checkpoint(tmp_path) == good
    assert [p.name for p in (tmp_path / "checkpoints").iterdir() if p.is_dir()] == ["step-00000001"]


def test_divergence_check_sees_weights_as_well_as_the_loss():
    """A step whose loss was finite but whose update made a weight NaN is a divergence too."""
    import torch

    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.train.run import check_diverged

    net = torch.nn.Linear(2, 2)
    check_diverged("training", 1, 0.5, net, "optim.lr")
    with torch.no_grad():
        net.bias[1] = float("inf")
    with pytest.raises(InputError, match=r"^training diverged at step 3 \(tensor 'bias' became NaN or inf\): lower optim\.lr;"):
        check_diverged("training", 3, 0.5, net, "optim.lr")


@pytest.mark.parametrize("command", ["train", "pretrain"])
@pytest.mark.parametrize("args,names", [
    (["--seed", "-1"], "--seed"),
    (["--seed", str(2**70)], "--seed"),
    (["--set", "{section}.seed=-1"], "config {section}.seed"),
    (["--set", f"{{section}}.seed={2**70}"], "config {section}.seed"),
    (["--set", "train.object_seed=-1"], "config train.object_seed"),
])
def test_seed_out_of_range_names_the_range(command, args, names, tmp_path, capsys):
    section = "train" if command == "train" else "pretrain"
    source = "--dataset" if command == "train" else "--objects"
    argv = [command, source, str(DATA), "--out", str(tmp_path / "run"), "-q", *[a.format(section=section) for a in args]]
    code, line = error_line(argv, capsys)
    assert code == 2, line
    assert line.startswith(f"error: {names.format(section=section)} ") and re.search(SEED_RANGE, line), line
    assert not (tmp_path / "run").exists()


@pytest.fixture
def deep_dataset(tmp_path) -> Path:
    """synth-val-v0's shard under a manifest.json of 100,000 nested lists."""
    import shutil

    root = tmp_path / "deep"
    root.mkdir()
    shutil.copy(DATA / "shard-00000.npz", root)
    (root / "manifest.json").write_text("[" * 100_000 + "]" * 100_000)
    return root


@pytest.mark.parametrize("argv", [["train", "--dataset"], ["pretrain", "--objects"]])
def test_deeply_nested_manifest_is_refused(argv, deep_dataset, tmp_path, capsys):
    code, line = error_line([*argv, str(deep_dataset), "--out", str(tmp_path / "run"), "-q"], capsys)
    assert code == 2, line
    assert line == f"error: {deep_dataset / 'manifest.json'} is nested deeper than 64 levels: not a manifest.json this tool wrote"
    assert not (tmp_path / "run").exists()


def test_deeply_nested_manifest_is_refused_by_metrics(deep_dataset, capsys):
    code, line = error_line(["metrics", str(deep_dataset), "-q"], capsys)
    assert code == 2 and "manifest.json is nested deeper than 64 levels" in line, line
