"""Load a trained RegionGrasp-CVAE from its safetensors file (config and hand id inside)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.model.cvae import RegionGraspCVAE


@dataclass(frozen=True)
class TrainedModel:
    model: RegionGraspCVAE  # in eval mode
    config: "RunConfig"  # noqa: F821 - regiongrasp_cli.train.config.RunConfig
    hand_id: str
    hand_point_idx: torch.Tensor  # (Vh,) the hand vertices the H-Enc was trained on
    metadata: dict[str, str]


def load_trained(path: str | os.PathLike, device: str | torch.device = "cpu") -> TrainedModel:
    """Rebuild the network from the config stored in the weights' metadata and load it."""
    from regiongrasp_cli.train.checkpoint import load_weights
    from regiongrasp_cli.train.config import config_from_text

    state, meta = load_weights(path)
    if meta.get("holds") != "RegionGraspCVAE" or "config" not in meta:
        raise InputError(f"{path} does not hold RegionGrasp-CVAE weights (holds {meta.get('holds', 'unknown')!r})")
    config = config_from_text(meta["config"])
    model = RegionGraspCVAE(config.model, num_betas=int(meta.get("num_betas", "0")))
    try:
        model.load_state_dict(state)
    except RuntimeError as exc:
        raise InputError(f"{path}: weights do not match their config ({str(exc).splitlines()[0]})") from None
    idx = torch.tensor([int(i) for i in meta.get("hand_point_idx", "").split(",") if i], dtype=torch.long)
    return TrainedModel(model.to(device).eval(), config, meta.get("hand_id", ""), idx, meta)
