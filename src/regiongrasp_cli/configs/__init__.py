"""The bundled TOML files and the one loader that reads TOML into typed, frozen dataclasses.

Two kinds of file live here:

- training run configs (`cpu.toml`, `paper.toml`): `train.config` reads them into its
  `RunConfig` (with `section.key=value` overrides);
- settings files (`SETTINGS_FILES`): the thresholds, weights and optimiser settings of
  generate's screen (`screen.toml`), of `generate --refine` (`refine.toml`) and of the
  hand-fitting energy and optimiser the synthesiser uses as they are (`fitting.toml`). Each
  value is written in its file alone: the dataclasses that hold them take their defaults
  from it (`toml_defaults`), so code and help texts name the file instead of the number.

`to_toml` writes a config dataclass back (it round-trips through `from_dict`). Unknown keys,
missing keys, ill-typed and non-finite values raise InputError. Only the standard library
is imported here (tomllib): the CLI's --help stays light.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import tomllib
import typing
from pathlib import Path
from typing import Any

from regiongrasp_cli.errors import InputError

CONFIG_DIR = Path(__file__).resolve().parent
SETTINGS_FILES = ("fitting", "refine", "screen")


def coerce(value: Any, tp: Any, where: str) -> Any:
    """A TOML value checked against type `tp` (bool, int, float, str, tuples, dataclasses)."""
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
            return tuple(coerce(v, item, where) for v in value)
        if len(value) != len(args):
            raise InputError(f"config {where} needs {len(args)} items, got {len(value)}")
        return tuple(coerce(v, a, where) for v, a in zip(value, args))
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
    """Build dataclass `cls` from a nested dict; keys it leaves out keep `cls`'s defaults,
    unknown keys raise InputError. A key 'global' fills the field 'global_'."""
    hints = typing.get_type_hints(cls)
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        name = "global_" if key == "global" else key
        path = f"{where}.{key}" if where else key
        if name not in names:
            known = ", ".join(sorted("global" if n == "global_" else n for n in names))
            raise InputError(f"unknown config key {path!r} (known here: {known})")
        kwargs[name] = coerce(value, hints[name], path)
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


def read_toml(path: Path) -> dict:
    """The tables of a TOML file; InputError when it is not valid TOML."""
    try:
        return tomllib.loads(Path(path).read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config {path} is not valid TOML: {exc}") from None


@functools.lru_cache(maxsize=None)
def _settings(name: str) -> dict:
    if name not in SETTINGS_FILES:
        raise ValueError(f"{name!r} is not a settings file ({', '.join(SETTINGS_FILES)})")
    return read_toml(CONFIG_DIR / f"{name}.toml")


def settings_table(name: str, table: str | None = None) -> dict:
    """A copy of settings file `name` (configs/NAME.toml), or of its table `table`."""
    data = _settings(name)
    if table is not None:
        if not isinstance(data.get(table), dict):
            raise InputError(f"config configs/{name}.toml has no table [{table}]")
        data = data[table]
    return copy.deepcopy(data)


def toml_defaults(name: str, table: str | None = None):
    """Class decorator, applied beneath `@dataclass`: every field's default is read from
    settings file `name` (its table `table`, or the file's top level). The file must set each
    field, and nothing else. A field typed as a dataclass takes a table whose keys change
    that class's own defaults (those it leaves out keep them)."""

    def apply(cls: type) -> type:
        data = settings_table(name, table)
        where = f"configs/{name}.toml" + (f" [{table}]" if table else "")
        hints = typing.get_type_hints(cls)
        fields = list(cls.__dict__.get("__annotations__", {}))
        unknown = sorted(set(data) - set(fields))
        missing = [f for f in fields if f not in data]
        if unknown or missing:
            raise InputError(f"config {where}: unknown keys {unknown}, missing keys {missing} (for {cls.__name__})")
        for field_name in fields:
            tp, value, path = hints[field_name], data[field_name], f"{where} {field_name}"
            if dataclasses.is_dataclass(tp):
                coerce(value, tp, path)  # checked now, built afresh for each instance
                setattr(cls, field_name, dataclasses.field(default_factory=functools.partial(from_dict, tp, value, path)))
            else:
                setattr(cls, field_name, coerce(value, tp, path))
        return cls

    return apply
