"""Shape tests for every network module, plus the pure losses against references."""

import pytest
import torch

from regiongrasp_cli.model import ModelConfig, RegionGraspCVAE
from regiongrasp_cli.model.condition import ConditionRegionEncoder, masked_max
from regiongrasp_cli.model.config import (
    ConditionEncoderConfig, HandEncoderConfig, HOIConfig, PointEncoderConfig, TokenizerConfig, VAEConfig,
)
from regiongrasp_cli.model.encoders import PointEncoder
from regiongrasp_cli.model.hoi import GeometricAttention, HOIBlock, HOIEncoder, edge_features
from regiongrasp_cli.model.layers import Block, MiniPointNet, PointNetEncoder, PositionEmbedding, Transformer
from regiongrasp_cli.model.losses import (
    chamfer_l2, chamfer_l2_naive, edge_l1, kl_standard_normal, unique_edges, vertex_l1,
)
from regiongrasp_cli.model.mae import PointMAE, random_patch_mask
from regiongrasp_cli.points.patches import group_patches


def tiny_config(**kw) -> ModelConfig:
    tok = TokenizerConfig(local=(16, 32), global_=(32,))
    base = dict(
        num_points=256, region_size=4,
        o_enc=PointEncoderConfig(width=32, depth=1, heads=2, drop_path=0.0, num_patches=16, patch_size=16, pos_hidden=16, tokenizer=tok),
        h_enc=HandEncoderConfig(width=32, depth=1, heads=2, drop_path=0.0, num_patches=8, patch_size=8, pos_hidden=16, tokenizer=tok, num_points=64),
        cre=ConditionEncoderConfig(hidden=(32,), z_dim=24),
        hoi=HOIConfig(blocks=1, heads=2, k=4, out_dim=24),
        vae=VAEConfig(latent=8, encoder_hidden=(32,), decoder_hidden=(32,)),
    )
    base.update(kw)
    return ModelConfig(**base)


def test_minipointnet_paper_and_light_shapes():
    x = torch.randn(2, 5, 32, 3)
    assert MiniPointNet(384)(x).shape == (2, 5, 384)
    assert MiniPointNet(192, (64, 128), (256,))(x).shape == (2, 5, 192)


def test_minipointnet_is_permutation_invariant_within_a_patch():
    net = MiniPointNet(16, (8, 8), (8,))
    x = torch.randn(1, 3, 10, 3)
    perm = torch.randperm(10)
    assert torch.allclose(net(x), net(x[:, :, perm]), atol=1e-6)


def test_position_block_transformer_shapes():
    c = torch.randn(2, 7, 3)
    assert PositionEmbedding(24)(c).shape == (2, 7, 24)
    x = torch.randn(2, 7, 24)
    assert Block(24, 4)(x).shape == (2, 7, 24)
    assert Transformer(24, 2, 4, drop_path=0.1)(x, x).shape == (2, 7, 24)


def test_point_encoder_and_pointnet_shapes():
    enc = PointEncoder(width=32, depth=2, heads=4, tokenizer_local=(16, 32), tokenizer_global=(32,))
    assert enc(torch.randn(3, 10, 8, 3), torch.randn(3, 10, 3)).shape == (3, 10, 32)
    assert PointNetEncoder(4, (8, 16), 12)(torch.randn(2, 50, 4)).shape == (2, 12)


def test_condition_region_encoder_uses_each_set():
    cre = ConditionRegionEncoder(8, (16,), 6)
    tokens = torch.randn(2, 10, 8)
    mask = torch.zeros(2, 10, dtype=torch.bool)
    mask[:, :3] = True
    z = cre(tokens, mask)
    assert z.shape == (2, 6)
    moved = mask.roll(4, dims=1)
    assert not torch.allclose(z, cre(tokens, moved))  # the region changes the condition


def test_masked_max():
    t = torch.tensor([[[1.0], [5.0], [3.0]]])
    assert masked_max(t, torch.tensor([[True, False, True]])).item() == 3.0


def test_edge_features_and_geometric_attention_shapes():
    q, r = torch.randn(2, 5, 4), torch.randn(2, 9, 4)
    idx = torch.randint(0, 9, (2, 5, 3))
    e = edge_features(q, r, idx)
    assert e.shape == (2, 5, 3, 8)
    assert torch.allclose(e[0, 1, 2, :4], r[0, idx[0, 1, 2]] - q[0, 1])
    ga = GeometricAttention(8, 2)
    assert ga(torch.randn(2, 5, 8), torch.randint(0, 5, (2, 5, 3))).shape == (2, 5, 8)
    assert ga(torch.randn(2, 5, 8), idx, context=torch.randn(2, 9, 8)).shape == (2, 5, 8)
    blk = HOIBlock(8, 2)
    assert blk(torch.randn(2, 5, 8), torch.randn(2, 9, 8), torch.randint(0, 5, (2, 5, 3)), idx).shape == (2, 5, 8)


def test_fast_edge_max_matches_naive():
    from regiongrasp_cli.model.hoi import edge_max, edge_max_naive

    lin = torch.nn.Linear(16, 8)
    q, r = torch.randn(2, 5, 8), torch.randn(2, 9, 8)
    idx = torch.randint(0, 9, (2, 5, 4))
    assert torch.allclose(edge_max(lin, q, r, idx), edge_max_naive(lin, q, r, idx), atol=1e-5)


def test_hoi_encoder_shape():
    hoi = HOIEncoder(16, blocks=2, heads=2, k=4, out_dim=20)
    f = hoi(torch.randn(2, 6, 16), torch.randn(2, 6, 3), torch.randn(2, 12, 16), torch.randn(2, 12, 3))
    assert f.shape == (2, 20)


def test_random_patch_mask_counts_and_seed():
    g = torch.Generator().manual_seed(0)
    m = random_patch_mask(4, 128, 0.6, g)
    assert m.shape == (4, 128) and (m.sum(1) == 77).all()
    again = random_patch_mask(4, 128, 0.6, torch.Generator().manual_seed(0))
    assert torch.equal(m, again)
    with pytest.raises(ValueError):
        random_patch_mask(1, 8, 1.0)


def test_point_mae_shapes_and_loss():
    enc = PointEncoder(width=16, depth=1, heads=2, tokenizer_local=(8, 16), tokenizer_global=(16,))
    mae = PointMAE(enc, patch_size=8, decoder_depth=1, decoder_heads=2)
    p = group_patches(torch.randn(2, 200, 3), 10, 8)
    mask = random_patch_mask(2, 10, 0.6, torch.Generator().manual_seed(1))
    out = mae(p.neighborhoods, p.centers, mask)
    assert out.pred.shape == (2, 6, 8, 3) and out.target.shape == (2, 6, 8, 3)
    assert out.loss.ndim == 0 and out.loss.item() > 0


def test_chamfer_matches_naive_and_is_zero_on_itself():
    a, b = torch.randn(3, 20, 3), torch.randn(3, 15, 3)
    assert torch.allclose(chamfer_l2(a, b), chamfer_l2_naive(a, b), atol=1e-5)
    assert torch.allclose(chamfer_l2(a, a), torch.zeros(3), atol=1e-5)
    # known value: one point each, distance 2 -> 4 + 4
    assert chamfer_l2(torch.zeros(1, 1, 3), torch.tensor([[[2.0, 0, 0]]])).item() == pytest.approx(8.0)


def test_kl_and_l1_losses():
    assert kl_standard_normal(torch.zeros(4, 3), torch.zeros(4, 3)).item() == pytest.approx(0.0)
    assert kl_standard_normal(torch.ones(2, 3), torch.zeros(2, 3)).item() == pytest.approx(1.5)
    faces = torch.tensor([[0, 1, 2], [2, 1, 3]])
    edges = unique_edges(faces)
    assert edges.tolist() == [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]
    v = torch.randn(2, 4, 3)
    assert vertex_l1(v + 0.5, v).item() == pytest.approx(0.5)
    assert edge_l1(v + 0.5, v, edges).item() == pytest.approx(0.0, abs=1e-6)  # translation has no edge error


def _inputs(cfg: ModelConfig, b: int = 2):
    pts = torch.randn(b, cfg.num_points, 3) * 0.05
    p = group_patches(pts, cfg.o_enc.num_patches, cfg.o_enc.patch_size)
    region = torch.zeros(b, cfg.o_enc.num_patches, dtype=torch.bool)
    region[:, : cfg.region_size] = True
    region_points = torch.zeros(b, cfg.num_points, dtype=torch.bool)
    region_points[:, :10] = True
    hand = torch.randn(b, cfg.h_enc.num_points, 3) * 0.05
    return pts, p.neighborhoods, p.centers, region, region_points, hand


@pytest.mark.parametrize("condition_net,hoi_net", [(True, True), (True, False), (False, False)])
@pytest.mark.parametrize("num_betas", [0, 10])
def test_cvae_shapes_for_every_ablation(condition_net, hoi_net, num_betas):
    cfg = tiny_config(condition_net=condition_net, hoi_net=hoi_net)
    model = RegionGraspCVAE(cfg, num_betas=num_betas)
    pts, nb, ce, rm, rp, hand = _inputs(cfg)
    out = model(pts, nb, ce, rm, rp, hand, torch.randn(2, 8))
    assert out.hand.rotmats.shape == (2, 16, 3, 3)
    assert out.hand.transl.shape == (2, 3)
    assert (out.hand.betas is None) == (num_betas == 0)
    if num_betas:
        assert out.hand.betas.shape == (2, num_betas)
    assert out.mean.shape == (2, 8) and out.logvar.shape == (2, 8)
    eye = torch.eye(3).expand(2, 16, 3, 3)
    assert torch.allclose(out.hand.rotmats.transpose(-1, -2) @ out.hand.rotmats, eye, atol=1e-5)
    sampled = model.sample(pts, nb, ce, rm, rp, torch.randn(2, 8))
    assert sampled.rotmats.shape == (2, 16, 3, 3)


def test_hoi_without_condition_net_is_rejected():
    with pytest.raises(ValueError):
        RegionGraspCVAE(tiny_config(condition_net=False, hoi_net=True))


def test_paper_model_builds_and_runs_one_sample():
    model = RegionGraspCVAE(ModelConfig(), num_betas=10)
    n = sum(p.numel() for p in model.parameters())
    assert 20e6 < n < 60e6
    cfg = model.config
    pts, nb, ce, rm, rp, hand = _inputs(cfg, b=1)
    out = model(pts, nb, ce, rm, rp, hand, torch.randn(1, 64))
    assert out.hand.rotmats.shape == (1, 16, 3, 3)


def test_region_distance_is_the_masked_nearest_point():
    from regiongrasp_cli.model.losses import region_distance

    points = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]])
    mask = torch.tensor([[False, True, True]])
    v = torch.tensor([[[0.1, 0.0, 0.0], [0.0, 1.5, 0.0]]], requires_grad=True)
    d = region_distance(v, points, mask)
    torch.testing.assert_close(d, torch.tensor([[0.9, 0.5]]))  # point 0 is not in the region
    d.sum().backward()
    torch.testing.assert_close(v.grad, torch.tensor([[[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]]))
