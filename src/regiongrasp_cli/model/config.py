"""Typed configuration of every network component; each `build()` makes its module.

Field defaults are the paper's sizes (see configs/paper.toml); configs/cpu.toml is smaller.
They are read and written by the project's one TOML codec (`regiongrasp_cli.configs`): the
run config (`regiongrasp_cli.train.config`) nests ModelConfig as its `[model]` table, and
trained weights embed that TOML, of which the model reads back only its own table
(`model_config_from_text`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field

from regiongrasp_cli.configs import from_dict
from regiongrasp_cli.errors import InputError


@dataclass(frozen=True)
class TokenizerConfig:
    """Mini-PointNet patch embedding. Paper: local (128, 256), global (512,), out = width."""

    local: tuple[int, ...] = (128, 256)
    global_: tuple[int, ...] = (512,)


@dataclass(frozen=True)
class PointEncoderConfig:
    """A patch tokenizer + positional embedding + pre-norm transformer (O-Enc or H-Enc)."""

    width: int = 384
    depth: int = 6
    heads: int = 6
    mlp_ratio: float = 4.0
    drop_path: float = 0.1
    num_patches: int = 128
    patch_size: int = 32
    pos_hidden: int = 128
    input_scale: float = 10.0  # metres -> network units (also used by HOI, PointNet baseline, translation)
    tokenizer: TokenizerConfig = field(default_factory=TokenizerConfig)

    def build(self):
        from regiongrasp_cli.model.encoders import PointEncoder

        return PointEncoder(
            width=self.width, depth=self.depth, heads=self.heads, mlp_ratio=self.mlp_ratio,
            drop_path=self.drop_path, pos_hidden=self.pos_hidden,
            tokenizer_local=self.tokenizer.local, tokenizer_global=self.tokenizer.global_,
            input_scale=self.input_scale,
        )


@dataclass(frozen=True)
class HandEncoderConfig(PointEncoderConfig):
    """H-Enc: like O-Enc with fewer blocks, over `num_points` hand vertices (FPS-subsampled)."""

    depth: int = 3
    num_patches: int = 96
    patch_size: int = 16
    num_points: int = 778


@dataclass(frozen=True)
class ConditionEncoderConfig:
    """Condition Region Encoder: per-token MLPs (region / non-region), max-pool, concat, project."""

    hidden: tuple[int, ...] = (1024, 1024)
    z_dim: int = 1024

    def build(self, in_width: int):
        from regiongrasp_cli.model.condition import ConditionRegionEncoder

        return ConditionRegionEncoder(in_width, self.hidden, self.z_dim)


@dataclass(frozen=True)
class HOIConfig:
    """HOI encoder: `blocks` geometric-aware blocks (GA-MHSA + GA-MHCA), then max-pool -> out_dim."""

    blocks: int = 3
    heads: int = 6
    k: int = 8
    mlp_ratio: float = 4.0
    out_dim: int = 1024


@dataclass(frozen=True)
class VAEConfig:
    latent: int = 64
    encoder_hidden: tuple[int, ...] = (512, 256)
    decoder_hidden: tuple[int, ...] = (1024, 256)


@dataclass(frozen=True)
class BaselineConfig:
    """PointNet encoders used when ConditionNet / HOINet are switched off (Table 3 row 1)."""

    widths: tuple[int, ...] = (64, 128, 256)


@dataclass(frozen=True)
class ModelConfig:
    """The whole RegionGrasp-CVAE. `condition_net` / `hoi_net` are the Table 3 switches."""

    num_points: int = 2048
    region_size: int = 16
    condition_net: bool = True
    hoi_net: bool = True
    predict_betas: bool = True  # only takes effect when the hand has a shape space
    o_enc: PointEncoderConfig = field(default_factory=PointEncoderConfig)
    h_enc: HandEncoderConfig = field(default_factory=HandEncoderConfig)
    cre: ConditionEncoderConfig = field(default_factory=ConditionEncoderConfig)
    hoi: HOIConfig = field(default_factory=HOIConfig)
    vae: VAEConfig = field(default_factory=VAEConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)


def model_config_from_text(text: str) -> ModelConfig:
    """The `[model]` table of a run config's TOML text (as embedded in trained weights)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"embedded config is not valid TOML: {exc}") from None
    return from_dict(ModelConfig, data.get("model", {}), "model")
