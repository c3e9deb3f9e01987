"""The procedural family record and its registry (filled by the family modules on import)."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Callable

import numpy as np
import trimesh

from regiongrasp_cli.errors import InputError, RegionGraspError


@dataclass(frozen=True)
class Family:
    """One procedural object family.

    name : short id ("mug"); build : rng -> raw mesh (metres, z up); size_range : (lo, hi)
    bounds on the largest bounding-box side in metres; min_thickness : lower bound on the
    smallest side; description : one line for people.
    """

    name: str
    build: Callable[[np.random.Generator], trimesh.Trimesh]
    size_range: tuple[float, float]
    min_thickness: float
    description: str

    def make(self, seed: int) -> trimesh.Trimesh:
        """The object for `seed`: watertight, positive volume, resting on z = 0, centred in x/y."""
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed must be a non-negative integer, got {seed!r}")
        rng = family_rng(self.name, int(seed))
        mesh = self.build(rng)
        return finish(mesh, f"{self.name} seed {seed}")


FAMILIES: dict[str, Family] = {}


def register(name: str, size_range: tuple[float, float], min_thickness: float, description: str):
    """Decorator adding a build function to FAMILIES under `name`."""

    def wrap(build: Callable[[np.random.Generator], trimesh.Trimesh]):
        if name in FAMILIES:
            raise ValueError(f"family {name!r} registered twice")
        FAMILIES[name] = Family(name, build, size_range, min_thickness, description)
        return build

    return wrap


def family_rng(name: str, seed: int) -> np.random.Generator:
    """A generator that depends only on (family name, seed), stable across runs and machines."""
    return np.random.default_rng([zlib.crc32(name.encode("utf-8")), seed])


def finish(mesh: trimesh.Trimesh, what: str) -> trimesh.Trimesh:
    """Clean, check and place a built mesh: watertight, volume > 0, base on z = 0, centred in x/y."""
    mesh = trimesh.Trimesh(vertices=np.asarray(mesh.vertices, dtype=np.float64), faces=mesh.faces, process=True)
    mesh.remove_unreferenced_vertices()
    if mesh.volume < 0:
        mesh.invert()
    if not mesh.is_watertight or not mesh.is_winding_consistent or mesh.volume <= 0:
        raise RegionGraspError(f"internal error: {what} is not a closed solid")
    lo, hi = mesh.bounds
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    # round to 0.1 micrometre so the exported files do not depend on float noise
    mesh.vertices = np.round(mesh.vertices, 7)
    return mesh


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))
