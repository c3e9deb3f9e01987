"""Irregular shapes: smooth noise-deformed blobs, faceted stones and toy-like unions."""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh import creation

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@register("blob", (0.045, 0.15), 0.02, "smooth blob: sphere with random low-frequency bumps, stretched")
def blob(rng: np.random.Generator) -> trimesh.Trimesh:
    mesh = creation.icosphere(subdivisions=3, radius=1.0)
    u = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    k = int(rng.integers(4, 12))
    dirs = _unit(rng, k)
    amp = rng.uniform(-0.3, 0.45, size=k)
    width = rng.uniform(0.06, 0.35, size=k)
    r = 1.0 + (amp[None, :] * np.exp(-(1.0 - u @ dirs.T) / width[None, :])).sum(1)
    r = np.clip(r, 0.55, 1.8)  # star-shaped: radial map of a sphere never folds
    R = U(rng, 0.025, 0.05)
    scale = np.array([1.0, U(rng, 0.6, 1.0), U(rng, 0.5, 1.3)])
    v = u * r[:, None] * R * scale
    mesh = trimesh.Trimesh(v, mesh.faces)
    e = mesh.extents.max()
    if e > 0.145:
        mesh.apply_scale(0.145 / e)
    return S._oriented(mesh)


@register("stone", (0.03, 0.13), 0.012, "faceted stone: convex hull of random points in a flattened ellipsoid")
def stone(rng: np.random.Generator) -> trimesh.Trimesh:
    n = int(rng.integers(14, 60))
    pts = _unit(rng, n) * rng.uniform(0.75, 1.0, size=(n, 1))
    axes = np.array([U(rng, 0.02, 0.06), U(rng, 0.015, 0.045), U(rng, 0.01, 0.03)])
    return S.hull(pts * axes)


def _toy_part(rng: np.random.Generator, size: float) -> trimesh.Trimesh:
    kind = rng.choice(["sphere", "box", "capsule", "cylinder"])
    if kind == "sphere":
        return S._oriented(creation.icosphere(subdivisions=2, radius=size / 2))
    if kind == "box":
        ext = size * rng.uniform(0.5, 1.0, size=3)
        return S.rounded_box(ext, U(rng, 0.0, 0.2) * ext.min(), subdivisions=1)
    if kind == "capsule":
        return S._oriented(creation.capsule(height=size * U(rng, 0.5, 1.2), radius=size * U(rng, 0.2, 0.35), count=[16, 16]))
    return S.cylinder_z(size * U(rng, 0.25, 0.45), size * U(rng, 0.6, 1.4), sections=24)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return trimesh.transformations.quaternion_matrix(q / np.linalg.norm(q))


@register("toy", (0.04, 0.16), 0.015, "toy-like union of 2-4 rounded primitives stuck together")
def toy(rng: np.random.Generator) -> trimesh.Trimesh:
    core_size = U(rng, 0.035, 0.07)
    core = _toy_part(rng, core_size)
    core.apply_transform(_random_rotation(rng))
    parts = [core]
    for _ in range(int(rng.integers(1, 4))):
        part = _toy_part(rng, core_size * U(rng, 0.4, 0.9))
        part.apply_transform(_random_rotation(rng))
        d = _unit(rng, 1)[0]
        # push the part out from the centre until it just overlaps the core's surface
        hit = core.ray.intersects_location([[0.0, 0.0, 0.0]], [d])[0] if core.contains([[0.0, 0.0, 0.0]])[0] else None
        reach = np.linalg.norm(hit, axis=1).max() if hit is not None and len(hit) else core_size / 2
        part.apply_translation(d * (reach + 0.15 * part.extents.min()))
        parts.append(part)
    mesh = S.union(*parts)
    pieces = mesh.split(only_watertight=True)
    if len(pieces) > 1:  # keep the core's connected piece (parts are placed to overlap, so rare)
        mesh = max(pieces, key=lambda m: m.volume)
    e = mesh.extents.max()
    mesh.apply_scale(float(np.clip(e, 0.045, 0.155)) / e)  # keep it hand-sized
    return mesh
