"""Rotation augmentation (`train.rotation`): the turned hand is the rotated hand, "none" leaves
batches as they were, a frozen O-Enc sees the turned objects, and augmented runs are exact."""

from __future__ import annotations

import pytest
import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.train.augment import RotationAugment, draw_rotations, rotate_batch, turn_hands
from regiongrasp_cli.train.config import load_config
from regiongrasp_cli.train.dataset import load_training_data
from regiongrasp_cli.train.handspec import load_hand_spec, pose_rotmats
from regiongrasp_cli.train.loop import Trainer, run_training

from .conftest import euclidean_region, tiny_overrides

TOL_M = 1e-5


def _data(cfg, root):
    m = cfg.model
    return load_training_data(root, num_points=m.num_points, num_patches=m.o_enc.num_patches,
                              patch_size=m.o_enc.patch_size, region_size=m.region_size, region_fn=euclidean_region)


def _hands(b: int, seed: int):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(b, 3, generator=g) * 1.5, torch.randn(b, 45, generator=g) * 0.3,
            torch.randn(b, 10, generator=g), torch.randn(b, 3, generator=g) * 0.1)


@pytest.fixture(scope="module")
def open_hand():
    return load_hand_spec("open", 389)


@pytest.mark.parametrize("mode", ["z", "so3"])
def test_draw_rotations_are_rotations_of_their_mode(mode):
    r = draw_rotations(mode, 256, torch.Generator().manual_seed(3))
    assert r.dtype == torch.float32 and r.shape == (256, 3, 3)
    assert torch.allclose(r @ r.transpose(1, 2), torch.eye(3).expand(256, 3, 3), atol=1e-5)
    assert torch.allclose(torch.linalg.det(r), torch.ones(256), atol=1e-5)
    z = torch.tensor([0.0, 0.0, 1.0])
    up = r @ z  # (256, 3): z keeps the up axis, so3 spreads it over the sphere
    if mode == "z":
        assert torch.allclose(up, z.expand(256, 3), atol=1e-6)
    else:
        assert up[:, 2].abs().mean() == pytest.approx(0.5, abs=0.06)  # uniform on the sphere: E|z| = 1/2
    with pytest.raises(InputError):
        draw_rotations("none", 2, torch.Generator())


@pytest.mark.parametrize("mode", ["z", "so3"])
def test_turned_hand_is_the_rotated_hand(open_hand, mode):
    """The project's open hand (root joint off the origin, moving with the betas)."""
    go, hp, betas, transl = _hands(48, 5)
    rot = draw_rotations(mode, 48, torch.Generator().manual_seed(7))
    before = open_hand.vertices(pose_rotmats(go, hp), betas, transl)
    go2, transl2 = turn_hands(open_hand, rot, go, hp, betas, transl)
    after = open_hand.vertices(pose_rotmats(go2, hp), betas, transl2)
    err = (after - before @ rot.transpose(1, 2)).norm(dim=-1).max()
    assert err < TOL_M, float(err)
    # the naive transform (translation rotated alone) misses the turn about the root joint
    naive = open_hand.vertices(pose_rotmats(go2, hp), betas, torch.einsum("bij,bj->bi", rot, transl))
    assert (naive - before @ rot.transpose(1, 2)).norm(dim=-1).max() > 100 * TOL_M


def test_rotated_batch_turns_object_and_hand_together(tiny_dataset, hand_spec, tmp_path):
    cfg = load_config("cpu", tiny_overrides() + ["train.rotation=so3"])
    trainer = Trainer(cfg, _data(cfg, tiny_dataset), hand_spec, tmp_path / "run", progress=False)
    rows = trainer.epoch_batches(0)[0]
    state = trainer.augment.generator.get_state()
    turned = trainer._batch(rows, augment=True)
    trainer.augment.generator.set_state(state)
    rot, _ = trainer.augment.draw(trainer.data.object_index[rows])
    plain = trainer._batch(rows)
    rt = rot.transpose(1, 2)
    for key in ("obj_points", "obj_normals", "centers", "gt_vertices", "hand_points"):
        assert torch.allclose(turned[key], plain[key] @ rt, atol=TOL_M), key
    assert torch.allclose(turned["neighborhoods"], torch.einsum("bij,bgsj->bgsi", rot, plain["neighborhoods"]), atol=TOL_M)
    # the turned neighbourhoods are still each patch's points around its centre
    t = trainer.data.objects
    o = trainer.data.object_index[rows]
    b = torch.arange(len(rows))[:, None, None]
    regrouped = turned["obj_points"][b, t.patch_idx[o]] - turned["centers"][:, :, None]
    assert torch.allclose(turned["neighborhoods"], regrouped, atol=TOL_M)
    for key in ("region_mask", "region_points", "hand_pose", "betas", "object_index"):
        assert torch.equal(turned[key], plain[key]), key
    assert not torch.allclose(turned["obj_points"], plain["obj_points"], atol=1e-3)


def test_none_leaves_batches_and_random_state_as_they_were(tiny_config, tiny_dataset, hand_spec, tmp_path):
    assert tiny_config.train.rotation == "none" and load_config("cpu").train.rotation == "none"
    trainer = Trainer(tiny_config, _data(tiny_config, tiny_dataset), hand_spec, tmp_path / "run", progress=False)
    rows = trainer.epoch_batches(0)[0]
    rng, aug = torch.get_rng_state(), trainer.augment.generator.get_state()
    with_aug, without = trainer._batch(rows, augment=True), trainer._batch(rows)
    assert torch.equal(rng, torch.get_rng_state()) and torch.equal(aug, trainer.augment.generator.get_state())
    assert with_aug.keys() == without.keys()
    for key, value in without.items():
        assert value is None and with_aug[key] is None or torch.equal(with_aug[key], value), key
    raw = trainer.data.batch(rows)  # as stored
    for key in ("obj_points", "neighborhoods", "centers", "global_orient", "transl"):
        assert torch.equal(with_aug[key], raw[key]), key


def _frozen(tmp_path, tiny_dataset, hand_spec, extra):
    from regiongrasp_cli.model.weights import save_weights

    source = Trainer(load_config("cpu", tiny_overrides()), _data(load_config("cpu", tiny_overrides()), tiny_dataset),
                     hand_spec, tmp_path / "src", progress=False)
    save_weights(tmp_path / "o_enc.safetensors", {f"o_enc.{k}": v for k, v in source.model.o_enc.state_dict().items()},
                 {"step": "1"})
    cfg = load_config("cpu", tiny_overrides() + ["train.freeze_o_enc=true", f"train.o_enc_init={tmp_path / 'o_enc.safetensors'}",
                                                 "train.rotation=so3"] + extra)
    return Trainer(cfg, _data(cfg, tiny_dataset), hand_spec, tmp_path / "run", progress=False)


@pytest.mark.parametrize("bank", [0, 3])
def test_frozen_o_enc_encodes_the_turned_objects(tiny_dataset, hand_spec, tmp_path, bank):
    """Cached tokens are of the objects as stored: an augmented batch gets the turned copy's
    tokens, from the bank's cache (bank > 0) or encoded on the fly (bank 0)."""
    trainer = _frozen(tmp_path, tiny_dataset, hand_spec, [f"train.rotation_bank={bank}"])
    if bank:
        assert trainer.bank_tokens.shape == (2, bank, 16, 32)
        assert trainer.augment.bank_rotations.shape == (2, bank, 3, 3)
    rows = trainer.epoch_batches(0)[0]
    b = trainer._batch(rows, augment=True)
    with torch.no_grad():
        expect = trainer.model.object_tokens(b["neighborhoods"], b["centers"])
    assert torch.allclose(b["obj_tokens"], expect, atol=1e-5)
    plain = trainer._batch(rows)
    assert not torch.allclose(b["obj_tokens"], plain["obj_tokens"], atol=1e-3)  # the stored pose's differ
    assert torch.equal(plain["obj_tokens"], trainer.obj_tokens[trainer.data.object_index[rows]])
    before = {n: p.detach().clone() for n, p in trainer.model.o_enc.named_parameters()}
    trainer.train_step(rows)
    assert all(torch.equal(before[n], p) for n, p in trainer.model.o_enc.named_parameters())


def test_bank_draws_each_objects_own_fixed_rotations():
    aug = RotationAugment("z", num_objects=3, bank=4, seed=1, bank_seed=2)
    again = RotationAugment("z", num_objects=3, bank=4, seed=9, bank_seed=2)
    assert torch.equal(aug.bank_rotations, again.bank_rotations)  # the bank follows bank_seed alone
    obj = torch.tensor([0, 2, 2, 1, 0])
    rot, slot = aug.draw(obj)
    assert torch.equal(rot, aug.bank_rotations[obj, slot]) and int(slot.max()) < 4
    with pytest.raises(InputError, match="train.rotation must be one of"):
        RotationAugment("x", 3)


def test_so3_training_runs_and_is_deterministic(tiny_dataset, hand_spec, tmp_path):
    def run(name, extra, **kw):
        cfg = load_config("cpu", tiny_overrides() + extra)
        return run_training(cfg, tiny_dataset, tmp_path / name, hand=hand_spec, region_fn=euclidean_region,
                            progress=False, **kw)

    so3 = ["train.rotation=so3"]
    a, b, plain = run("a", so3), run("b", so3), run("plain", [])
    assert a.step == 8 and all(map(torch.isfinite, torch.tensor(a.last_losses)))
    assert a.last_losses == b.last_losses  # same seed: bit for bit
    assert a.last_losses[0] != plain.last_losses[0]  # the rotation is applied from the first step
    other = run("other", so3 + ["train.seed=1"])
    assert other.last_losses != a.last_losses
    # resumed mid-run, the augmentation continues exactly (its generator is checkpointed)
    run("c", so3, stop_after=3)
    rest = run("c", so3, resume=True)
    assert rest.last_losses == pytest.approx(a.last_losses[3:], rel=1e-6, abs=1e-7)


@pytest.mark.parametrize("override, needle", [("train.rotation=xyz", "train.rotation must be one of none, z, so3"),
                                              ("train.rotation_bank=-1", "train.rotation_bank must be >= 0")])
def test_bad_rotation_settings_are_refused(override, needle):
    with pytest.raises(InputError, match=needle):
        load_config("cpu", [override])


def test_bank_tokens_come_back_from_the_cache_exactly(tiny_dataset, hand_spec, tmp_path):
    """The rotated copies' tokens are kept in the user cache: a second trainer with the same
    frozen O-Enc, objects and bank reads them back unchanged; a broken file is rebuilt."""
    from regiongrasp_cli.resources import cache_dir

    import numpy as np

    for name in "abcde":
        (tmp_path / name).mkdir()
    first = _frozen(tmp_path / "a", tiny_dataset, hand_spec, ["train.rotation_bank=3"])
    files = list((cache_dir() / "tokens").glob("*.npy"))
    assert len(files) == 1
    np.save(files[0], first.bank_tokens.numpy() + 1)  # what the cache holds is what is used
    marked = _frozen(tmp_path / "d", tiny_dataset, hand_spec, ["train.rotation_bank=3"])
    assert torch.equal(marked.bank_tokens, first.bank_tokens + 1)
    np.save(files[0], first.bank_tokens.numpy()[:, :1])  # a bank of another shape is rebuilt
    reshaped = _frozen(tmp_path / "e", tiny_dataset, hand_spec, ["train.rotation_bank=3"])
    assert torch.equal(reshaped.bank_tokens, first.bank_tokens)
    files[0].write_bytes(b"not an npy file")
    rebuilt = _frozen(tmp_path / "b", tiny_dataset, hand_spec, ["train.rotation_bank=3"])
    assert torch.equal(rebuilt.bank_tokens, first.bank_tokens)
    again = _frozen(tmp_path / "c", tiny_dataset, hand_spec, ["train.rotation_bank=3"])
    assert torch.equal(again.bank_tokens, first.bank_tokens)
    assert len(list((cache_dir() / "tokens").glob("*"))) == 1  # rebuilt in place, no temp file left


def test_kl_warmup_ramps_the_weight_and_rejects_negative_steps():
    from regiongrasp_cli.train.config import LossConfig

    lc = LossConfig(kl=0.02, kl_warmup_steps=100)
    assert [lc.kl_at(s) for s in (0, 50, 100, 500)] == [0.0, 0.01, 0.02, 0.02]
    assert LossConfig(kl=0.02).kl_at(0) == 0.02
    assert load_config("cpu", ["loss.kl_warmup_steps=10"]).loss.kl_warmup_steps == 10
    with pytest.raises(InputError, match="loss.kl_warmup_steps must be >= 0"):
        load_config("cpu", ["loss.kl_warmup_steps=-1"])
