"""Typed configuration of every network component; each `build()` makes its module.

Field defaults are the paper's sizes (see configs/paper.toml); configs/cpu.toml is smaller.
The TOML codec of these dataclasses (`from_dict`, `to_dict`, `to_toml`; unknown keys,
ill-typed values and non-finite numbers raise InputError) is here too: the run config (`regiongrasp_cli.train.config`)
nests ModelConfig as its `[model]` table, and trained weights embed that TOML, of which the
model reads back only its own table (`model_config_from_text`).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field
from typing import Any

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


def _coerce(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise InputError(f"config {where} must be a table, got {value!r}")
        return from_dict(tp, value, where)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise InputError(f"config {where} must be a list, got {value!r}")
        args = typing.get_args(tp)
        item = args[0]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, item, where) for v in value)
        if len(value) != len(args):
            raise InputError(f"config {where} needs {len(args)} items, got {len(value)}")
        return tuple(_coerce(v, a, where) for v, a in zip(value, args))
    if tp is bool:
        if not isinstance(value, bool):
            raise InputError(f"config {where} must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"config {where} must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"config {where} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise InputError(f"config {where} must be a finite number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise InputError(f"config {where} must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp} at {where}")


def from_dict(cls: type, data: dict, where: str = "") -> Any:
    """Build dataclass `cls` from a nested dict; unknown keys raise InputError."""
    hints = typing.get_type_hints(cls)
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        name = "global_" if key == "global" else key
        path = f"{where}.{key}" if where else key
        if name not in names:
            known = ", ".join(sorted("global" if n == "global_" else n for n in names))
            raise InputError(f"unknown config key {path!r} (known here: {known})")
        kwargs[name] = _coerce(value, hints[name], path)
    return cls(**kwargs)


def to_dict(obj: Any) -> dict:
    """Dataclass -> nested dict of TOML-able values (tuples as lists, 'global_' as 'global')."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        key = "global" if f.name == "global_" else f.name
        if dataclasses.is_dataclass(v):
            out[key] = to_dict(v)
        elif isinstance(v, tuple):
            out[key] = list(v)
        else:
            out[key] = v
    return out


def to_toml(obj: Any) -> str:
    """Write a config as TOML text (round-trips through `load_config`)."""
    lines: list[str] = []

    def emit(table: dict, prefix: str) -> None:
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
        if prefix and scalars:
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {_toml_value(v)}")
        if scalars:
            lines.append("")
        for k, v in table.items():
            if isinstance(v, dict):
                emit(v, f"{prefix}.{k}" if prefix else k)

    emit(to_dict(obj), "")
    return "\n".join(lines)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def model_config_from_text(text: str) -> ModelConfig:
    """The `[model]` table of a run config's TOML text (as embedded in trained weights)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"embedded config is not valid TOML: {exc}") from None
    return from_dict(ModelConfig, data.get("model", {}), "model")
