"""Training with the project's real open hand (1609 vertices, 10 betas)."""

import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.train.config import load_config
from regiongrasp_cli.train.handspec import load_hand_spec
from regiongrasp_cli.train.loop import run_training

from .conftest import euclidean_region, make_dataset, tiny_overrides

import pytest


def test_open_hand_spec_and_two_steps(tmp_path):
    spec = load_hand_spec("open", 64)
    assert spec.hand_id == "open-hand-v1" and spec.num_betas == 10
    assert spec.point_idx.shape == (64,) and len(torch.unique(spec.point_idx)) == 64
    assert len(spec.thumb_pulp) > 0 and spec.edges.shape[1] == 2
    root = make_dataset(tmp_path / "g", num_grasps=8, hand_id="open-hand-v1")
    cfg = load_config("cpu", tiny_overrides() + ["model.h_enc.num_points=64", "train.max_steps=2", "train.val_every=2"])
    result = run_training(cfg, root, tmp_path / "run", hand=spec, region_fn=euclidean_region, progress=False)
    assert result.step == 2 and 0.0 <= result.best_val_cr <= 1.0
    assert all(torch.isfinite(torch.tensor(result.last_losses)))


def test_dataset_hand_must_match(tmp_path, hand_spec):
    root = make_dataset(tmp_path / "g", num_grasps=8, hand_id="open-hand-v1")
    cfg = load_config("cpu", tiny_overrides() + ["train.max_steps=1"])
    with pytest.raises(InputError, match="made with hand 'open-hand-v1'"):
        run_training(cfg, root, tmp_path / "run", hand=hand_spec, region_fn=euclidean_region, progress=False)
