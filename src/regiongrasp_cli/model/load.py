"""Load a trained RegionGrasp-CVAE from its safetensors file (config and hand id inside)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.model.config import ModelConfig, model_config_from_text
from regiongrasp_cli.model.cvae import RegionGraspCVAE
from regiongrasp_cli.model.weights import load_state_into, load_weights


@dataclass(frozen=True)
class TrainedModel:
    model: RegionGraspCVAE  # in eval mode
    config: ModelConfig  # the [model] table of the run config embedded in metadata["config"]
    hand_id: str
    hand_point_idx: torch.Tensor  # (Vh,) the hand vertices the H-Enc was trained on
    metadata: dict[str, str]


def load_trained(path: str | os.PathLike, device: str | torch.device = "cpu") -> TrainedModel:
    """Rebuild the network from the config stored in the weights' metadata and load it."""
    state, meta = load_weights(path)
    if meta.get("holds") != "RegionGraspCVAE" or "config" not in meta:
        raise InputError(f"{path} does not hold RegionGrasp-CVAE weights (holds {meta.get('holds', 'unknown')!r})")
    config = model_config_from_text(meta["config"])
    model = RegionGraspCVAE(config, num_betas=int(meta.get("num_betas", "0")))
    load_state_into(model, state, path, "weights do not match their config")
    idx = torch.tensor([int(i) for i in meta.get("hand_point_idx", "").split(",") if i], dtype=torch.long)
    return TrainedModel(model.to(device).eval(), config, meta.get("hand_id", ""), idx, meta)
