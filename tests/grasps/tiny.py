"""A small, randomly initialised RegionGrasp-CVAE saved like trained weights: enough to test
the generate pipeline's mechanics (files, seeds, frames, errors), not grasp quality."""

from __future__ import annotations

from pathlib import Path


def tiny_weights(path: Path, asset=None) -> Path:
    """Write the tiny CVAE (seed 0) for `asset` (default: the open hand) to `path` as
    safetensors with trained-weights metadata."""
    import torch

    from regiongrasp_cli.hand import load_hand
    from regiongrasp_cli.model.cvae import RegionGraspCVAE
    from regiongrasp_cli.configs import to_toml
    from regiongrasp_cli.model.weights import save_weights
    from regiongrasp_cli.train.config import load_config

    asset = load_hand("open") if asset is None else asset
    config = load_config("cpu", [
        "model.o_enc.width=48", "model.o_enc.depth=1", "model.o_enc.heads=2",
        "model.h_enc.width=48", "model.h_enc.heads=2", "model.hoi.heads=2", "model.hoi.blocks=1",
        "model.cre.hidden=[64]", "model.cre.z_dim=32", "model.vae.decoder_hidden=[64]",
        "model.vae.encoder_hidden=[64]", "model.hoi.out_dim=32",
    ])
    torch.manual_seed(0)
    model = RegionGraspCVAE(config.model, num_betas=asset.num_betas)
    save_weights(path, model.state_dict(), {"config": to_toml(config), "hand_id": asset.hand_id,
                                            "holds": "RegionGraspCVAE", "num_betas": str(asset.num_betas)})
    return path
