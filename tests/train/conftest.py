"""Fixtures for training tests: a tiny stand-in hand layer (same call signature as the
project's HandModel) and a tiny grasp dataset on trimesh primitives."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from regiongrasp_cli.train.config import load_config
from regiongrasp_cli.dataset.format import write_grasp_dataset
from regiongrasp_cli.train.handspec import make_hand_spec

# Tiny models: one thread avoids OpenMP contention on the shared 2-core machine.
torch.set_num_threads(1)

# MANO joint order: 0 wrist, 1-3 index, 4-6 middle, 7-9 little, 10-12 ring, 13-15 thumb.
PARENTS = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14]


class TinyHand(nn.Module):
    """A 16-joint LBS-like hand: each vertex rigidly follows one joint. Rest joints fan out
    from the wrist like fingers; `num_betas` linear shape directions."""

    def __init__(self, num_vertices: int = 96, num_betas: int = 10, seed: int = 0):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        joints = torch.zeros(16, 3)
        for f, base in enumerate([1, 4, 7, 10, 13]):
            direction = torch.tensor([0.02 * (f - 2), 0.03, 0.0])
            for s in range(3):
                joints[base + s] = direction * (s + 1) + torch.tensor([0.0, 0.04, 0.0])
        owner = torch.arange(num_vertices) % 16
        verts = joints[owner] + 0.006 * torch.randn(num_vertices, 3, generator=g)
        self.register_buffer("joints", joints)
        self.register_buffer("owner", owner)
        self.register_buffer("v_template", verts)
        self.register_buffer("shapedirs", 0.002 * torch.randn(num_vertices, 3, num_betas, generator=g))
        faces = torch.stack([torch.arange(num_vertices), (torch.arange(num_vertices) + 1) % num_vertices,
                             (torch.arange(num_vertices) + 16) % num_vertices], dim=1)
        self.register_buffer("faces", faces)
        self.num_betas = num_betas

    def forward(self, rotmats, betas=None, transl=None):
        b = rotmats.shape[0]
        v = self.v_template.expand(b, -1, -1)
        if betas is not None:
            v = v + torch.einsum("vck,bk->bvc", self.shapedirs, betas)
        rot_g, pos_g = [], []
        for j, p in enumerate(PARENTS):
            if p < 0:
                rot_g.append(rotmats[:, 0])
                pos_g.append(self.joints[0].expand(b, 3))
            else:
                rot_g.append(rot_g[p] @ rotmats[:, j])
                pos_g.append(pos_g[p] + (rot_g[p] @ (self.joints[j] - self.joints[p])[:, None])[..., 0])
        rot_g = torch.stack(rot_g, 1)  # (B, 16, 3, 3)
        pos_g = torch.stack(pos_g, 1)  # (B, 16, 3)
        local = v - self.joints[self.owner]
        out = (rot_g[:, self.owner] @ local[..., None])[..., 0] + pos_g[:, self.owner]
        if transl is not None:
            out = out + transl[:, None]

        class Out:
            vertices = out
        return Out()


def euclidean_region(points, normals, center_idx, patch_idx, region_center, region_size):
    """Test-only region rule: the R patch centres nearest to the centre (Euclidean)."""
    d = np.linalg.norm(points[center_idx] - region_center[None], axis=1)
    return np.argsort(d, kind="stable")[:region_size]


def tiny_overrides() -> list[str]:
    return [
        "model.num_points=256", "model.region_size=4",
        "model.o_enc.width=32", "model.o_enc.depth=1", "model.o_enc.heads=2", "model.o_enc.num_patches=16",
        "model.o_enc.patch_size=16", "model.o_enc.pos_hidden=16", "model.o_enc.tokenizer.local=[16, 32]",
        "model.o_enc.tokenizer.global=[32]",
        "model.h_enc.width=32", "model.h_enc.depth=1", "model.h_enc.heads=2", "model.h_enc.num_patches=8",
        "model.h_enc.patch_size=8", "model.h_enc.num_points=48", "model.h_enc.pos_hidden=16",
        "model.h_enc.tokenizer.local=[16, 32]", "model.h_enc.tokenizer.global=[32]",
        "model.cre.hidden=[32]", "model.cre.z_dim=32", "model.hoi.blocks=1", "model.hoi.heads=2", "model.hoi.k=4",
        "model.hoi.out_dim=32", "model.vae.latent=8", "model.vae.encoder_hidden=[32]", "model.vae.decoder_hidden=[64]",
        "optim.warmup_steps=2", "optim.lr=2e-3", "optim.lr_h_enc=2e-3", "optim.lr_o_enc=2e-3",
        "train.batch_size=4", "train.epochs=2", "train.val_fraction=0.0", "train.val_every=0",
        "train.val_samples=8", "train.checkpoint_every=0", "train.log_every=1",
        "train.freeze_o_enc=false", "pretrain.decoder_heads=2", "pretrain.num_patches=16",
        "pretrain.decoder_depth=1", "pretrain.batch_size=4", "pretrain.warmup_steps=2",
    ]


@pytest.fixture
def tiny_config():
    return load_config("cpu", tiny_overrides())


@pytest.fixture
def hand_spec():
    return make_hand_spec(TinyHand(), "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48)


def _cloud(mesh, n, seed):
    import trimesh

    pts, faces = trimesh.sample.sample_surface_even(mesh, n * 2, seed=seed)
    pts, faces = pts[:n], faces[:n]
    if len(pts) < n:  # pad with plain random samples
        extra, ef = trimesh.sample.sample_surface(mesh, n - len(pts), seed=seed)
        pts, faces = np.concatenate([pts, extra]), np.concatenate([faces, ef])
    return pts.astype(np.float32), mesh.face_normals[faces].astype(np.float32)


def make_dataset(root, num_grasps: int = 16, num_points: int = 256, seed: int = 0, hand_id: str = "tiny-hand"):
    """Grasps on a sphere and a box: hand parameters random but fixed, region centres on
    the surface (sampling with trimesh directly, test-only)."""
    import trimesh

    rng = np.random.default_rng(seed)
    meshes = {"sphere": trimesh.creation.icosphere(subdivisions=2, radius=0.04),
              "box": trimesh.creation.box((0.06, 0.04, 0.08))}
    clouds = {k: _cloud(m, num_points, seed) for k, m in meshes.items()}
    oid = np.array(["sphere", "box"] * (num_grasps // 2))
    centres = np.stack([clouds[o][0][rng.integers(num_points)] for o in oid])
    arrays = {
        "object_id": oid,
        "global_orient": rng.normal(0, 0.5, (num_grasps, 3)),
        "hand_pose": rng.normal(0, 0.2, (num_grasps, 45)),
        "betas": rng.normal(0, 0.5, (num_grasps, 10)),
        "transl": centres + rng.normal(0, 0.01, (num_grasps, 3)),
        "region_center": centres,
        "region_size": np.full(num_grasps, 4),
        "q_penetration_mm": rng.uniform(0, 2, num_grasps),
    }
    return write_grasp_dataset(root, arrays, hand_id=hand_id, made={"by": "tests"}, shard_size=6,
                               object_clouds=clouds)


@pytest.fixture
def tiny_dataset(tmp_path):
    return make_dataset(tmp_path / "grasps")


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    """Keep the region-mask cache out of the user's cache folder."""
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "user-cache"))
