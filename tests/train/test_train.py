"""Training: every part learns, a tiny set overfits, resume is exact, checkpoints load safely."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.model.weights import load_weights
from regiongrasp_cli.train.checkpoint import latest_checkpoint
from regiongrasp_cli.train.config import load_config
from regiongrasp_cli.train.dataset import load_training_data
from regiongrasp_cli.train.loop import Trainer, condition_hit_rate, run_training
from regiongrasp_cli.train.run import lr_factor
from regiongrasp_cli.train.handspec import make_hand_spec

from .conftest import euclidean_region, tiny_overrides

GROUPS = ["o_enc.", "cre.", "h_enc.", "hoi.", "vae_encoder.", "vae_decoder."]


def _data(cfg, root):
    m = cfg.model
    return load_training_data(root, num_points=m.num_points, num_patches=m.o_enc.num_patches,
                              patch_size=m.o_enc.patch_size, region_size=m.region_size, region_fn=euclidean_region)


def test_every_parameter_group_gets_gradient_and_changes(tiny_config, tiny_dataset, hand_spec, tmp_path):
    trainer = Trainer(tiny_config, _data(tiny_config, tiny_dataset), hand_spec, tmp_path / "run", progress=False)
    before = {n: p.detach().clone() for n, p in trainer.model.named_parameters()}
    rows = trainer.epoch_batches(0)[0]
    trainer.model.train()
    parts = trainer.losses(trainer._batch(rows))
    parts["loss"].backward()
    for prefix in GROUPS:
        params = [(n, p) for n, p in trainer.model.named_parameters() if n.startswith(prefix)]
        assert params, prefix
        assert any(p.grad is not None and p.grad.abs().sum() > 0 for _, p in params), f"{prefix} gets no gradient"
    # each optimiser group's parameters are exactly the trainable ones
    in_groups = {id(p) for g in trainer.optimizer.param_groups for p in g["params"]}
    assert in_groups == {id(p) for p in trainer.model.parameters() if p.requires_grad}
    trainer.optimizer.zero_grad()
    trainer.train_step(rows)
    for prefix in GROUPS:
        changed = [not torch.equal(before[n], p) for n, p in trainer.model.named_parameters() if n.startswith(prefix)]
        assert sum(changed) / len(changed) > 0.5, f"{prefix}: only {sum(changed)}/{len(changed)} tensors changed"


def test_frozen_o_enc_stays_fixed_and_uses_cached_tokens(tiny_dataset, hand_spec, tmp_path):
    from regiongrasp_cli.model.weights import save_weights

    cfg = load_config("cpu", tiny_overrides() + ["train.freeze_o_enc=true"])
    data = _data(cfg, tiny_dataset)
    # never a frozen random O-Enc: the default (the bundled O-Enc) does not fit the tiny model -> refused
    with pytest.raises(InputError, match=r"freeze_o_enc = true needs a pretrained O-Enc.*train.o_enc_init=PATH"):
        Trainer(cfg, data, hand_spec, tmp_path / "run", progress=False)
    source = Trainer(load_config("cpu", tiny_overrides()), data, hand_spec, tmp_path / "src", progress=False)
    pretrained = {f"o_enc.{k}": v for k, v in source.model.o_enc.state_dict().items()}
    save_weights(tmp_path / "o_enc.safetensors", pretrained, {"step": "7"})
    cfg = load_config("cpu", tiny_overrides() + ["train.freeze_o_enc=true", f"train.o_enc_init={tmp_path / 'o_enc.safetensors'}"])
    trainer = Trainer(cfg, data, hand_spec, tmp_path / "run", progress=False)
    assert trainer.o_enc_source == "o_enc.safetensors:7"
    assert trainer.obj_tokens is not None and trainer.obj_tokens.shape == (2, 16, 32)
    before = {n: p.detach().clone() for n, p in trainer.model.o_enc.named_parameters()}
    trainer.train_step(trainer.epoch_batches(0)[0])
    assert all(torch.equal(before[n], p) for n, p in trainer.model.o_enc.named_parameters())
    assert all(g["name"] != "o_enc" for g in trainer.optimizer.param_groups)


def test_plain_frozen_o_enc_is_the_bundled_pretrained_one(tiny_dataset, hand_spec, tmp_path):
    """cpu.toml freezes O-Enc; with no train.o_enc_init / train.init it is the bundled weights' O-Enc."""
    from regiongrasp_cli.resources import default_weights_path

    sizes = [o for o in tiny_overrides() if not o.startswith("model.o_enc.")]  # the cpu config's O-Enc
    cfg = load_config("cpu", sizes + ["train.freeze_o_enc=true"])
    trainer = Trainer(cfg, _data(cfg, tiny_dataset), hand_spec, tmp_path / "run", progress=False)
    path = default_weights_path()
    bundled, _ = load_weights(path)
    assert trainer.o_enc_source.startswith(path.name + ":")
    for name, p in trainer.model.o_enc.state_dict().items():
        assert torch.equal(p, bundled[f"o_enc.{name}"].float()), name
    assert trainer.obj_tokens is not None and trainer.metadata()["o_enc_init"] == trainer.o_enc_source
    assert all(not p.requires_grad for p in trainer.model.o_enc.parameters())


def test_tiny_overfit(hand_spec, tmp_path):
    from .conftest import make_dataset

    root = make_dataset(tmp_path / "g", num_grasps=4)
    # The paper's losses only: the prior-sample term cannot be overfitted (fresh noise each step).
    cfg = load_config("cpu", tiny_overrides() + ["train.max_steps=100", "optim.lr=3e-3", "optim.lr_h_enc=3e-3",
                                                 "optim.lr_o_enc=1e-3", "loss.penetration=0", "loss.prior_region=0"])
    result = run_training(cfg, root, tmp_path / "run", hand=hand_spec, region_fn=euclidean_region, progress=False)
    first = np.mean(result.last_losses[:3])
    last = np.mean(result.last_losses[-5:])
    assert last < first / 8, (first, last)


def _log(run: Path) -> dict[int, str]:
    with (run / "log.csv").open() as f:
        return {int(r["step"]): r["loss"] for r in csv.DictReader(f)}


def test_resume_continues_exactly(tiny_config, tiny_dataset, hand_spec, tmp_path):
    full = run_training(tiny_config, tiny_dataset, tmp_path / "a", hand=hand_spec, region_fn=euclidean_region, progress=False)
    part = run_training(tiny_config, tiny_dataset, tmp_path / "b", hand=hand_spec, region_fn=euclidean_region,
                        progress=False, stop_after=3)
    assert part.step == 3 and latest_checkpoint(tmp_path / "b").name == "step-00000003"
    rest = run_training(tiny_config, tiny_dataset, tmp_path / "b", hand=hand_spec, region_fn=euclidean_region,
                        progress=False, resume=True)
    assert rest.step == full.step == 8
    assert rest.last_losses == pytest.approx(full.last_losses[3:], rel=1e-6, abs=1e-7)
    assert _log(tmp_path / "a") == _log(tmp_path / "b")  # the log has no duplicated or missing rows
    wa, meta = load_weights(tmp_path / "a" / "model.safetensors")
    wb, _ = load_weights(tmp_path / "b" / "model.safetensors")
    assert all(torch.allclose(wa[k], wb[k], atol=1e-6) for k in wa)
    assert meta["hand_id"] == "tiny-hand" and meta["dataset_hash"] and "[model.o_enc]" in meta["config"]
    state = torch.load(latest_checkpoint(tmp_path / "b") / "trainer.pt", weights_only=True)
    assert state["step"] == 8


def test_existing_run_needs_resume(tiny_config, tiny_dataset, hand_spec, tmp_path):
    run_training(tiny_config, tiny_dataset, tmp_path / "a", hand=hand_spec, region_fn=euclidean_region,
                 progress=False, stop_after=1)
    with pytest.raises(InputError, match="--resume"):
        run_training(tiny_config, tiny_dataset, tmp_path / "a", hand=hand_spec, region_fn=euclidean_region, progress=False)
    with pytest.raises(InputError, match="nothing to resume"):
        run_training(tiny_config, tiny_dataset, tmp_path / "none", hand=hand_spec, region_fn=euclidean_region,
                     progress=False, resume=True)


WORKER = Path(__file__).with_name("train_worker.py")


def test_kill_then_resume_matches_uninterrupted_run(tiny_dataset, tmp_path):
    """SIGTERM a training process mid-run; it checkpoints; the resumed run's losses match."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src"), "OMP_NUM_THREADS": "1"}
    steps = "16"
    proc = subprocess.Popen([sys.executable, str(WORKER), str(tiny_dataset), str(tmp_path / "killed"), steps, "slow"],
                            env=env, stderr=subprocess.PIPE, text=True)
    log = tmp_path / "killed" / "log.csv"
    deadline = time.time() + 60
    while time.time() < deadline and (not log.is_file() or len(log.read_text().splitlines()) < 4):
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    ckpt = latest_checkpoint(tmp_path / "killed")
    killed_at = int(ckpt.name.split("-")[1])
    assert 3 <= killed_at < int(steps)
    subprocess.run([sys.executable, str(WORKER), str(tiny_dataset), str(tmp_path / "killed"), steps, "resume"],
                   env=env, check=True, timeout=120)
    subprocess.run([sys.executable, str(WORKER), str(tiny_dataset), str(tmp_path / "straight"), steps, "run"],
                   env=env, check=True, timeout=120)
    assert _log(tmp_path / "killed") == _log(tmp_path / "straight")


def test_lr_schedule():
    assert lr_factor(0, 10, 100, 0.01) == pytest.approx(0.1)
    assert lr_factor(9, 10, 100, 0.01) == pytest.approx(1.0)
    assert lr_factor(10, 10, 100, 0.01) == pytest.approx(1.0)
    assert lr_factor(100, 10, 100, 0.01) == pytest.approx(0.01)
    assert 0.01 < lr_factor(55, 10, 100, 0.01) < 1.0


def test_condition_hit_rate_known_case():
    obj = torch.tensor([[[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]])
    region = torch.tensor([[True, True, False, False]])
    verts = torch.tensor([[[0.1, 0, 0], [0.9, 0, 0], [2.1, 0, 0], [5, 5, 5]]])
    # thumb pulp = vertices 0, 1, 2 -> nearest points {0, 1, 2}, two in the region
    assert condition_hit_rate(verts, torch.tensor([0, 1, 2]), obj, region).item() == pytest.approx(2 / 3)
    # repeated nearest points count once (a set)
    assert condition_hit_rate(verts, torch.tensor([0, 0, 2]), obj, region).item() == pytest.approx(1 / 2)


def test_load_trained_rebuilds_the_model(tiny_config, tiny_dataset, hand_spec, tmp_path):
    from regiongrasp_cli.model.load import load_trained

    run_training(tiny_config, tiny_dataset, tmp_path / "a", hand=hand_spec, region_fn=euclidean_region,
                 progress=False, stop_after=8)
    trained = load_trained(tmp_path / "a" / "model.safetensors")
    assert trained.hand_id == "tiny-hand" and torch.equal(trained.hand_point_idx, hand_spec.point_idx)
    assert trained.config == tiny_config.model and not trained.model.training
    from regiongrasp_cli.train.config import config_from_text

    assert config_from_text(trained.metadata["config"]) == tiny_config  # the whole run config round-trips
    with pytest.raises(InputError, match="not a readable safetensors"):
        load_trained(tmp_path / "a" / "checkpoints" / "latest")
    from regiongrasp_cli.model.weights import save_weights

    save_weights(tmp_path / "mae.safetensors", {"x": torch.zeros(1)}, {"holds": "PointMAE"})
    with pytest.raises(InputError, match="does not hold RegionGrasp-CVAE"):
        load_trained(tmp_path / "mae.safetensors")


def test_penetration_term_is_logged_and_trains(hand_spec, tmp_path):
    from .conftest import make_dataset

    root = make_dataset(tmp_path / "g", num_grasps=4)
    cfg = load_config("cpu", tiny_overrides() + ["train.max_steps=3", "loss.penetration=100", "train.log_every=1"])
    trainer = Trainer(cfg, _data(cfg, root), hand_spec, tmp_path / "run", progress=False)
    parts = trainer.losses(trainer._batch(trainer.epoch_batches(0)[0]))
    assert "penetration" in parts and parts["penetration"] >= 0
    result = run_training(cfg, root, tmp_path / "run2", hand=hand_spec, region_fn=euclidean_region, progress=False)
    rows = list(csv.DictReader((result.run_dir / "log.csv").open()))
    assert rows and all(r["penetration"] != "" for r in rows)


def _assert_trains_decoder_not_encoder(trainer, term) -> None:
    """A prior-sample term: gradient into the decoder, none into the posterior encoder (which
    a prior sample never passes through)."""
    trainer.model.zero_grad()
    term.backward()
    grads = {n: p.grad for n, p in trainer.model.named_parameters()}
    assert any(g is not None and g.abs().sum() > 0 for n, g in grads.items() if n.startswith("vae_decoder"))
    assert all(g is None or g.abs().sum() == 0 for n, g in grads.items() if n.startswith("vae_encoder"))


def test_prior_region_term_pulls_prior_samples_and_is_logged(hand_spec, tmp_path):
    """loss.prior_region: a prior sample's thumb-pulp distance to the region, with gradient
    into the decoder and the condition (not the posterior encoder, which it never sees)."""
    from .conftest import make_dataset

    root = make_dataset(tmp_path / "g", num_grasps=4)
    cfg = load_config("cpu", tiny_overrides() + ["train.max_steps=3", "loss.prior_region=20", "train.log_every=1"])
    trainer = Trainer(cfg, _data(cfg, root), hand_spec, tmp_path / "run", progress=False)
    parts = trainer.losses(trainer._batch(trainer.epoch_batches(0)[0]))
    assert 0 < float(parts["prior_region"].detach()) < 1.0  # metres
    _assert_trains_decoder_not_encoder(trainer, parts["prior_region"])
    result = run_training(cfg, root, tmp_path / "run2", hand=hand_spec, region_fn=euclidean_region, progress=False)
    rows = list(csv.DictReader((result.run_dir / "log.csv").open()))
    assert rows and all(r["prior_region"] != "" for r in rows)
    with pytest.raises(InputError, match="prior_region"):
        load_config("cpu", ["loss.prior_region=-1"])


def test_prior_penetration_pose_and_contact_terms_train_the_decoder_and_are_logged(tmp_path):
    """loss.prior_penetration / prior_pose / prior_contact act on a prior sample only: gradient
    into the decoder, none into the posterior encoder; all are logged; a hand layer without
    joint limits or fingertips is refused by name."""
    import torch

    from .conftest import TinyHand, make_dataset

    tiny = TinyHand()
    tiny.register_buffer("joint_axes", torch.eye(3).expand(15, 3, 3).contiguous())
    tiny.register_buffer("joint_limits", torch.tensor([0.1, 0.5]).expand(15, 3, 2).contiguous())
    tips = (np.array([0, 1]), np.array([20]), np.array([40, 41]), np.array([60]))
    spec = make_hand_spec(tiny, "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48, tips)
    root = make_dataset(tmp_path / "g", num_grasps=4)
    cfg = load_config("cpu", tiny_overrides() + ["train.max_steps=2", "loss.prior_penetration=30",
                                                 "loss.prior_pose=1", "loss.prior_contact=5", "train.log_every=1"])
    trainer = Trainer(cfg, _data(cfg, root), spec, tmp_path / "run", progress=False)
    parts = trainer.losses(trainer._batch(trainer.epoch_batches(0)[0]))
    assert float(parts["prior_pose"].detach()) > 0  # poses near the rest pose leave [0.1, 0.5] rad
    assert float(parts["prior_penetration"].detach()) >= 0
    assert 0 < float(parts["prior_contact"].detach()) < 1.0  # metres
    _assert_trains_decoder_not_encoder(trainer, parts["prior_pose"])
    result = run_training(cfg, root, tmp_path / "run2", hand=spec, region_fn=euclidean_region, progress=False)
    rows = list(csv.DictReader((result.run_dir / "log.csv").open()))
    assert rows and all(r["prior_pose"] != "" and r["prior_penetration"] != "" and r["prior_contact"] != "" for r in rows)
    with pytest.raises(InputError, match="prior_pose"):  # refused before any step
        Trainer(cfg, _data(cfg, root), hand_spec_without_limits(), tmp_path / "run3", progress=False)
    with pytest.raises(InputError, match="prior_contact"):
        Trainer(load_config("cpu", tiny_overrides() + ["loss.prior_contact=5"]), _data(cfg, root),
                make_hand_spec(tiny, "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48), tmp_path / "run4", progress=False)
    for name in ("prior_penetration", "prior_pose", "prior_contact"):
        with pytest.raises(InputError, match=name):
            load_config("cpu", [f"loss.{name}=-1"])


def hand_spec_without_limits():
    from .conftest import TinyHand

    return make_hand_spec(TinyHand(), "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48)


def test_train_init_starts_from_trained_weights_and_refuses_a_mismatch(hand_spec, tmp_path):
    """train.init loads the whole model (float16 cast up); weights of another config are refused."""
    import torch

    from regiongrasp_cli.model.weights import save_weights

    from .conftest import make_dataset

    root = make_dataset(tmp_path / "g", num_grasps=4)
    cfg = load_config("cpu", tiny_overrides() + ["train.max_steps=1"])
    first = Trainer(cfg, _data(cfg, root), hand_spec, tmp_path / "a", progress=False)
    state = {k: v.half() if v.is_floating_point() else v for k, v in first.model.state_dict().items()}
    save_weights(tmp_path / "w.safetensors", state, first.metadata())
    cfg_b = load_config("cpu", tiny_overrides() + ["train.max_steps=1", "train.seed=5", f"train.init={tmp_path / 'w.safetensors'}"])
    second = Trainer(cfg_b, _data(cfg_b, root), hand_spec, tmp_path / "b", progress=False)
    for k, v in state.items():
        assert torch.equal(second.model.state_dict()[k], v.float()), k
    cfg_c = load_config("cpu", tiny_overrides() + ["model.vae.latent=4", f"train.init={tmp_path / 'w.safetensors'}"])
    with pytest.raises(InputError, match="do not match"):
        Trainer(cfg_c, _data(cfg_c, root), hand_spec, tmp_path / "c", progress=False)


def test_negative_penetration_weight_is_refused():
    with pytest.raises(InputError, match="penetration"):
        load_config("cpu", ["loss.penetration=-1"])
