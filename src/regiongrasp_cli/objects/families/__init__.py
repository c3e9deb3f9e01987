"""Procedural object families: `FAMILIES[name].make(seed)` gives one watertight object in metres.

Every family is deterministic from (family, seed) and has its own size range for objects a
hand holds. Families register themselves when their module is imported below.
"""

from __future__ import annotations

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.objects.families._base import FAMILIES, Family, family_rng, finish, register
from regiongrasp_cli.objects.families import containers as _containers  # noqa: F401  (registers)
from regiongrasp_cli.objects.families import solids as _solids  # noqa: F401
from regiongrasp_cli.objects.families import devices as _devices  # noqa: F401
from regiongrasp_cli.objects.families import irregular as _irregular  # noqa: F401
from regiongrasp_cli.objects.families import tools as _tools  # noqa: F401
from regiongrasp_cli.objects.families import kitchen as _kitchen  # noqa: F401
from regiongrasp_cli.objects.families import produce as _produce  # noqa: F401
from regiongrasp_cli.objects.families import stationery as _stationery  # noqa: F401


def family_names() -> list[str]:
    """Names of all procedural families, in registration order."""
    return list(FAMILIES)


def get_family(name: str) -> Family:
    """The family called `name`; InputError naming the known ones otherwise."""
    try:
        return FAMILIES[name]
    except KeyError:
        raise InputError(f"unknown object family {name!r}; known: {', '.join(FAMILIES)}") from None


def make_object(name: str, seed: int):
    """The watertight trimesh for (family `name`, `seed`)."""
    return get_family(name).make(seed)


__all__ = ["FAMILIES", "Family", "family_names", "family_rng", "finish", "get_family", "make_object", "register"]
