"""Run configuration: model + loss + optimiser + training + pretraining, read from TOML files
with `section.key=value` overrides. Unknown keys and ill-typed values raise InputError.

The bundled configs live in `regiongrasp_cli/configs/` (`paper.toml`, `cpu.toml`); a path or
one of those names is accepted wherever a config is asked for. The TOML codec (`from_dict`,
`to_toml`) is `regiongrasp_cli.configs`', shared with the settings files there.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from regiongrasp_cli.configs import CONFIG_DIR, SETTINGS_FILES, from_dict, read_toml
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import check_seed
from regiongrasp_cli.model.config import ModelConfig

ROTATION_MODES = ("none", "z", "so3")
"""`train.rotation`: none (samples as stored), z (uniform about the up axis), so3 (uniform)."""


@dataclass(frozen=True)
class LossConfig:
    """lambda_v L1(vertices) + lambda_e L1(edges) + lambda_KL KL. Extra terms are named here and
    off (0) by default."""

    verts: float = 35.0
    edges: float = 30.0
    kl: float = 0.005
    kl_warmup_steps: int = 0  # the KL weight ramps linearly from 0 to `kl` over these first steps (0: full from the start)
    penetration: float = 0.0  # x mean depth (m) of the H-Enc hand points inside the object cloud
    prior_region: float = 0.0  # x mean distance (m) of a prior sample's thumb pulp to the region
    prior_penetration: float = 0.0  # x mean depth (m) of a prior sample's H-Enc points inside the cloud
    prior_pose: float = 0.0  # x a prior sample's joint-limit excess (rad) + squared betas beyond 2 sd
    prior_contact: float = 0.0  # x mean distance (m) of a prior sample's two closest fingertips to the cloud

    def kl_at(self, step: int) -> float:
        """The KL weight at `step`: `kl`, ramped linearly from 0 over the first
        `kl_warmup_steps` (KL annealing, against a posterior that collapses early)."""
        if self.kl_warmup_steps <= 0:
            return self.kl
        return self.kl * min(1.0, step / self.kl_warmup_steps)


@dataclass(frozen=True)
class OptimConfig:
    """AdamW with linear warm-up then cosine decay to lr * min_lr_ratio."""

    lr: float = 5e-4
    lr_o_enc: float = 5e-4
    lr_h_enc: float = 1e-4
    weight_decay: float = 0.05
    betas: tuple[float, float] = (0.9, 0.999)
    warmup_steps: int = 500
    min_lr_ratio: float = 0.01
    grad_clip: float = 1.0


@dataclass(frozen=True)
class TrainConfig:
    seed: int = 0
    batch_size: int = 32
    epochs: int = 100
    max_steps: int = 0  # 0: epochs decide
    val_fraction: float = 0.05  # of the grasps, split by object id
    val_every: int = 1000  # steps
    val_samples: int = 256  # grasps used for the validation CR rate
    checkpoint_every: int = 500  # steps
    log_every: int = 20
    freeze_o_enc: bool = False  # True: O-Enc fixed (pretrained), its tokens cached per object
    o_enc_init: str = ""  # path to a pretrained O-Enc (safetensors from `regiongrasp pretrain`)
    init: str = ""  # path to trained weights (the whole model) to fine-tune from, e.g. the bundled ones
    hand: str = "open"
    object_seed: int = 0  # seed of the 2048-point object resampling
    rotation: str = "none"  # each sample's object and grasp turned together: "none" | "z" | "so3" (train.augment)
    rotation_bank: int = 0  # 0: a fresh rotation per sample; Q > 0: one of Q fixed ones per object (frozen O-Enc: tokens cached for each)


@dataclass(frozen=True)
class PretrainConfig:
    """Point-MAE pretraining of O-Enc."""

    mask_ratio: float = 0.6
    num_patches: int = 64
    decoder_depth: int = 4
    decoder_heads: int = 6
    lr: float = 1e-3
    weight_decay: float = 0.05
    batch_size: int = 32
    epochs: int = 300
    max_steps: int = 0
    warmup_steps: int = 200
    scale_min: float = 2.0 / 3.0
    scale_max: float = 1.5
    rotate: bool = True
    translate: float = 0.0  # metres; patches are re-centred, so this only moves the centres
    checkpoint_every: int = 500
    log_every: int = 20
    seed: int = 0


@dataclass(frozen=True)
class RunConfig:
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    pretrain: PretrainConfig = field(default_factory=PretrainConfig)


def resolve_config_path(name_or_path: str) -> Path:
    """A bundled config name ('cpu', 'paper') or a path to a TOML file."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    bundled = CONFIG_DIR / f"{name_or_path}.toml"
    if bundled.is_file() and name_or_path not in SETTINGS_FILES:
        return bundled
    names = ", ".join(sorted(x.stem for x in CONFIG_DIR.glob("*.toml") if x.stem not in SETTINGS_FILES))
    raise InputError(f"config {name_or_path!r} is neither a file nor a bundled config ({names})")


def parse_override(text: str) -> tuple[list[str], Any]:
    """'model.o_enc.width=192' -> (['model', 'o_enc', 'width'], 192). Values are TOML values;
    a bare word that is not valid TOML is taken as a string."""
    if "=" not in text:
        raise InputError(f"override {text!r} must look like section.key=value")
    key, raw = text.split("=", 1)
    keys = [k.strip() for k in key.strip().split(".") if k.strip()]
    if not keys:
        raise InputError(f"override {text!r} has no key")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return keys, value


def merge_overrides(data: dict, overrides: list[str]) -> dict:
    for text in overrides:
        keys, value = parse_override(text)
        node = data
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise InputError(f"override {text!r}: {k!r} is not a table")
        node[keys[-1]] = value
    return data


def load_config(name_or_path: str | None = "cpu", overrides: list[str] | None = None) -> RunConfig:
    """Read a TOML config (bundled name or path), apply overrides, validate every key."""
    data: dict = {}
    if name_or_path:
        data = read_toml(resolve_config_path(name_or_path))
    data = merge_overrides(data, list(overrides or []))
    config = from_dict(RunConfig, data)
    validate(config)
    return config


def config_from_text(text: str) -> RunConfig:
    return from_dict(RunConfig, tomllib.loads(text))


def with_max_steps(config: RunConfig, section: str, max_steps: int) -> RunConfig:
    """`config` with `<section>.max_steps` (section "train" or "pretrain") replaced, e.g. to
    extend a resumed run; refused unless positive."""
    if max_steps < 1:
        raise InputError(f"--max-steps must be a positive number of steps, got {max_steps}")
    part = dataclasses.replace(getattr(config, section), max_steps=max_steps)
    return dataclasses.replace(config, **{section: part})


def validate(config: RunConfig) -> None:
    m = config.model
    if m.hoi_net and not m.condition_net:
        raise InputError("config model.hoi_net = true needs model.condition_net = true")
    if not 0 < m.region_size < m.o_enc.num_patches:
        raise InputError(f"config model.region_size must be in 1..{m.o_enc.num_patches - 1}")
    if m.o_enc.num_patches * 1 > m.num_points or m.o_enc.patch_size > m.num_points:
        raise InputError("config model.o_enc patches do not fit model.num_points")
    if m.h_enc.num_patches > m.h_enc.num_points or m.h_enc.patch_size > m.h_enc.num_points:
        raise InputError("config model.h_enc patches do not fit model.h_enc.num_points")
    for enc_name in ("o_enc", "h_enc"):
        enc = getattr(m, enc_name)
        if enc.width % enc.heads:
            raise InputError(f"config model.{enc_name}.width must be divisible by its heads")
    if m.hoi_net and m.h_enc.width % m.hoi.heads:
        raise InputError("config model.h_enc.width must be divisible by model.hoi.heads")
    if not 0.0 < config.pretrain.mask_ratio < 1.0:
        raise InputError("config pretrain.mask_ratio must be in (0, 1)")
    if config.pretrain.num_patches > m.num_points:
        raise InputError("config pretrain.num_patches exceeds model.num_points")
    if m.o_enc.width % config.pretrain.decoder_heads:
        raise InputError("config model.o_enc.width must be divisible by pretrain.decoder_heads")
    if config.loss.penetration < 0.0:
        raise InputError("config loss.penetration must be >= 0")
    for name in ("prior_region", "prior_penetration", "prior_pose", "prior_contact"):
        if getattr(config.loss, name) < 0.0:
            raise InputError(f"config loss.{name} must be >= 0")
    for section in ("train", "pretrain"):
        if getattr(config, section).max_steps < 0:
            raise InputError(f"config {section}.max_steps must be >= 0 (0: the epochs decide)")
    if config.train.batch_size < 1 or config.pretrain.batch_size < 1:
        raise InputError("config batch sizes must be positive")
    if not 0.0 <= config.train.val_fraction < 1.0:
        raise InputError("config train.val_fraction must be in [0, 1)")
    if config.train.rotation not in ROTATION_MODES:
        raise InputError(f"config train.rotation must be one of {', '.join(ROTATION_MODES)}, got {config.train.rotation!r}")
    if config.train.rotation_bank < 0:
        raise InputError("config train.rotation_bank must be >= 0 (0: a fresh rotation each time)")
    if config.loss.kl_warmup_steps < 0:
        raise InputError("config loss.kl_warmup_steps must be >= 0 (0: the full KL weight from the start)")
    for name in ("train.seed", "train.object_seed", "pretrain.seed"):
        section, key = name.split(".")
        check_seed(getattr(getattr(config, section), key), f"config {name}")
