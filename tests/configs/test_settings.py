"""The settings files in configs/ and the decorator that makes them dataclass defaults."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from regiongrasp_cli import configs
from regiongrasp_cli.errors import InputError


@dataclass(frozen=True)
class Inner:
    a: float = 1.0
    b: int = 2


def _decorate(monkeypatch, data: dict):
    monkeypatch.setattr(configs, "_settings", lambda name: data)

    @dataclass(frozen=True)
    @configs.toml_defaults("screen")
    class Settings:
        x: float
        n: int
        inner: Inner

    return Settings


def test_defaults_come_from_the_file_and_a_nested_table_changes_only_what_it_names(monkeypatch):
    settings = _decorate(monkeypatch, {"x": 3, "n": 4, "inner": {"b": 5}})()
    assert settings == settings.__class__(x=3.0, n=4, inner=Inner(a=1.0, b=5))
    assert isinstance(settings.x, float)


@pytest.mark.parametrize("data", [{"x": 1.0, "inner": {}}, {"x": 1.0, "n": 1, "inner": {}, "extra": 1},
                                  {"x": "a", "n": 1, "inner": {}}, {"x": 1.0, "n": 1, "inner": {"c": 1}}])
def test_missing_unknown_or_ill_typed_keys_are_refused(monkeypatch, data):
    with pytest.raises(InputError):
        _decorate(monkeypatch, data)


def test_every_settings_file_is_read_and_none_is_a_training_config():
    from regiongrasp_cli.fitting.energies import EnergyWeights
    from regiongrasp_cli.fitting.optimise import OptimConfig
    from regiongrasp_cli.grasps.refine import RefineConfig
    from regiongrasp_cli.grasps.screen import ScreenConfig
    from regiongrasp_cli.train.config import resolve_config_path

    assert RefineConfig().weights.segments > EnergyWeights().segments > 0
    assert OptimConfig().steps > 0 and ScreenConfig().oversample >= 1
    for name in configs.SETTINGS_FILES:
        with pytest.raises(InputError):
            resolve_config_path(name)
