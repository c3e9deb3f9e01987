"""Point-MAE pretraining: augmentation, learning, resume, and O-Enc hand-over to training."""

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.model.weights import load_weights
from regiongrasp_cli.train.config import load_config
from regiongrasp_cli.ops.rotations import random_rotations
from regiongrasp_cli.train.pretrain import augment, load_clouds, run_pretraining

from .conftest import tiny_overrides


def test_random_rotations_are_rotations():
    r = random_rotations(16, torch.Generator().manual_seed(0))
    assert torch.allclose(r @ r.transpose(1, 2), torch.eye(3).expand(16, 3, 3), atol=1e-5)
    assert torch.allclose(torch.linalg.det(r), torch.ones(16), atol=1e-5)


def test_augment_scales_within_bounds_and_is_seeded():
    pts = torch.randn(4, 100, 3)
    a = augment(pts, torch.Generator().manual_seed(1), (2 / 3, 1.5), False, 0.0)
    ratio = a / pts
    assert ((ratio > 2 / 3 - 1e-5) & (ratio < 1.5 + 1e-5)).all()
    b = augment(pts, torch.Generator().manual_seed(1), (2 / 3, 1.5), True, 0.1)
    c = augment(pts, torch.Generator().manual_seed(1), (2 / 3, 1.5), True, 0.1)
    assert torch.equal(b, c)


@pytest.fixture
def mesh_folder(tmp_path):
    d = tmp_path / "meshes"
    d.mkdir()
    for i in range(6):
        trimesh.creation.box((0.04 + 0.01 * i, 0.05, 0.03)).export(d / f"box{i}.obj")
    trimesh.creation.icosphere(radius=0.04).export(d / "sphere.ply")
    return d


def test_pretrain_learns_resumes_and_feeds_training(mesh_folder, tmp_path, tiny_dataset, hand_spec):
    ids, clouds = load_clouds(mesh_folder, 256)
    assert len(ids) == 7 and clouds.shape == (7, 256, 3)
    cfg = load_config("cpu", tiny_overrides() + ["pretrain.max_steps=30", "pretrain.checkpoint_every=10",
                                                 "pretrain.lr=3e-3", "pretrain.rotate=false"])
    full = run_pretraining(cfg, mesh_folder, tmp_path / "a", progress=False)
    assert full.step == 30
    assert np.mean(full.last_losses[-5:]) < np.mean(full.last_losses[:3]) / 2
    part = run_pretraining(cfg, mesh_folder, tmp_path / "b", progress=False, stop_after=10)
    rest = run_pretraining(cfg, mesh_folder, tmp_path / "b", progress=False, resume=True)
    assert part.step == 10 and rest.step == 30
    assert rest.last_losses == pytest.approx(full.last_losses[10:], rel=1e-5)
    weights, meta = load_weights(tmp_path / "a" / "o_enc.safetensors")
    assert meta["holds"] == "PointMAE" and any(k.startswith("encoder.") for k in weights)
    # the pretrained O-Enc loads into training (frozen, tokens cached)
    from regiongrasp_cli.train.loop import run_training

    from .conftest import euclidean_region

    tcfg = load_config("cpu", tiny_overrides() + [f"train.o_enc_init={tmp_path / 'a' / 'o_enc.safetensors'}",
                                                  "train.freeze_o_enc=true", "train.max_steps=2"])
    run_training(tcfg, tiny_dataset, tmp_path / "t", hand=hand_spec, region_fn=euclidean_region, progress=False)
    trained, tmeta = load_weights(tmp_path / "t" / "model.safetensors")
    assert torch.equal(trained["o_enc.tokenizer.first.0.weight"], weights["encoder.tokenizer.first.0.weight"])
    assert tmeta["o_enc_init"].startswith("o_enc.safetensors")
