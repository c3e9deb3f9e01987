"""Fruit and vegetables: round smooth ones (apple, orange, lemon, potato) and long curved
ones (banana, cucumber, carrot), lying as they would on a table."""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh import creation

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


def _bumps(rng: np.random.Generator, u: np.ndarray, count: int, amp: tuple[float, float], width: tuple[float, float]) -> np.ndarray:
    """(V,) sum of `count` smooth random bumps over unit directions u (V, 3)."""
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    a = rng.uniform(*amp, size=count)
    w = rng.uniform(*width, size=count)
    return (a[None, :] * np.exp(-(1.0 - u @ d.T) / w[None, :])).sum(1)


def _dimple(cos_angle: np.ndarray, depth: float, width: float) -> np.ndarray:
    return 1.0 - depth * np.exp(-(1.0 - cos_angle) / width)


@register("produce-round", (0.06, 0.10), 0.03, "round fruit and vegetables: apple (dimples, stem), orange, lemon, potato (lumps, eyes)")
def produce_round(rng: np.random.Generator) -> trimesh.Trimesh:
    sphere = creation.icosphere(subdivisions=3, radius=1.0)
    u = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    kind = rng.choice(["apple", "orange", "lemon", "potato"])
    scale = np.ones(3)
    stem = None
    if kind == "apple":
        R = U(rng, 0.032, 0.045)
        r = 1.0 + U(rng, 0.04, 0.1) * u[:, 2] - U(rng, 0.0, 0.08) * u[:, 2] ** 2
        r *= _dimple(u[:, 2], U(rng, 0.2, 0.32), U(rng, 0.03, 0.07)) * _dimple(-u[:, 2], U(rng, 0.12, 0.25), U(rng, 0.02, 0.05))
        phi = np.arctan2(u[:, 1], u[:, 0])
        r *= 1.0 + U(rng, 0.0, 0.04) * np.cos(5 * phi) * np.clip(-u[:, 2], 0, 1)  # lobes at the bottom
        r += _bumps(rng, u, 4, (-0.03, 0.03), (0.2, 0.5))
        scale[2] = U(rng, 0.82, 1.0)
        top = R * scale[2] * r[np.argmax(u[:, 2])]
        sl, tilt = U(rng, 0.008, 0.018), U(rng, -0.4, 0.4)
        stem = S.cylinder_z(U(rng, 0.0012, 0.002), top + sl, center=(0.0, 0.0, (top + sl) / 2), sections=10)
        stem.apply_transform(S.rotation([1, 0, 0], tilt))
    elif kind == "orange":
        R = U(rng, 0.032, 0.047)
        r = 1.0 + _bumps(rng, u, 6, (-0.03, 0.03), (0.1, 0.4))
        r *= _dimple(u[:, 2], U(rng, 0.02, 0.06), 0.02) * _dimple(-u[:, 2], U(rng, 0.02, 0.05), 0.02)
        scale[2] = U(rng, 0.86, 0.98)
    elif kind == "lemon":
        R = U(rng, 0.026, 0.034)
        ax = np.abs(u[:, 0])
        r = 1.0 + U(rng, 0.08, 0.16) * np.exp(-(1.0 - ax) / 0.012) + _bumps(rng, u, 5, (-0.03, 0.03), (0.1, 0.4))
        scale[:] = [U(rng, 1.2, 1.38), 1.0, U(rng, 0.92, 1.0)]
    else:  # potato
        R = U(rng, 0.036, 0.05)
        r = 1.0 + _bumps(rng, u, int(rng.integers(4, 9)), (-0.15, 0.2), (0.15, 0.5))
        r += _bumps(rng, u, int(rng.integers(3, 7)), (-0.05, -0.025), (0.004, 0.01))  # eyes
        scale[:] = [1.0, U(rng, 0.62, 0.85), U(rng, 0.5, 0.7)]
    r = np.clip(r, 0.5, 1.8)  # radial map of a sphere: never folds
    mesh = S._oriented(trimesh.Trimesh(u * r[:, None] * R * scale, sphere.faces))
    if stem is not None:
        mesh = S.union(mesh, stem)
    e = mesh.extents.max()
    return S.transformed(mesh, np.diag([*([float(np.clip(e, 0.061, 0.099)) / e] * 3), 1.0]))


def _centreline(length: float, bend: float, count: int) -> np.ndarray:
    """(count, 3) points of an arc of `length` turning by `bend` radians, in the x-y plane."""
    s = np.linspace(0.0, 1.0, count)
    if abs(bend) < 1e-3:
        return np.column_stack([s * length, np.zeros(count), np.zeros(count)])
    rho = length / bend
    return np.column_stack([rho * np.sin(s * bend), rho * (1 - np.cos(s * bend)), np.zeros(count)])


def _ends(s: np.ndarray, a: float, b: float) -> np.ndarray:
    """Round end caps: 0 at s = 0 and s = 1, 1 once a (start) / b (end) fraction inside."""
    return np.sqrt(np.clip(s / a, 0, 1) * (2 - np.clip(s / a, 0, 1))) * np.sqrt(np.clip((1 - s) / b, 0, 1) * (2 - np.clip((1 - s) / b, 0, 1)))


@register("produce-long", (0.15, 0.25), 0.02, "long fruit and vegetables lying down: banana (ridged, stalk), cucumber, carrot (tapered, ringed)")
def produce_long(rng: np.random.Generator) -> trimesh.Trimesh:
    kind = rng.choice(["banana", "cucumber", "carrot"])
    P = 48
    s = np.linspace(0.0, 1.0, P)
    si = s[1:-1]
    if kind == "banana":
        L, bend = U(rng, 0.17, 0.26), U(rng, 0.6, 1.2)
        Rm = U(rng, 0.016, 0.021)
        stalk = U(rng, 0.08, 0.12)
        q = np.clip((si - stalk) / (1 - stalk), 0, 1)
        n = U(rng, 2.0, 3.0)
        body = (1 - np.abs(2 * q - 1) ** n) ** (1 / n) * (1 - 0.15 * q)  # full along most of its length
        r = Rm * np.maximum(body, 0.28) * _ends(si, 0.02, 0.03)
        r = np.where(si < stalk, np.minimum(r, Rm * 0.3 * _ends(si, 0.02, 1.0)), r)
        sides, ridge = 20, U(rng, 0.05, 0.09)
        rings = S.ellipse_rings(r, r * U(rng, 0.85, 1.0), sides)
        t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
        rings *= (1.0 + ridge * np.cos(5 * t))[None, :, None]
    elif kind == "cucumber":
        L, bend = U(rng, 0.16, 0.25), U(rng, 0.0, 0.35)
        Rm = U(rng, 0.018, 0.028)
        n = U(rng, 2.5, 4.5)
        r = Rm * (1 - np.abs(2 * si - 1) ** n) ** (1 / n) * (1 + 0.03 * np.sin(si * U(rng, 12, 30)))
        r *= 1.0 - U(rng, 0.0, 0.25) * si  # one end a bit thinner
        rings = S.ellipse_rings(r, r, 18)
    else:  # carrot: wide shoulder with a leaf stub, tapering to a thin tip
        L, bend = U(rng, 0.16, 0.24), U(rng, 0.0, 0.3)
        Rm = U(rng, 0.012, 0.02)
        stub = 0.04
        r = Rm * np.clip(1 - si, 0.0, 1.0) ** U(rng, 0.7, 1.1) * _ends(si - stub, 0.04, 0.02) + 0.0008
        r = np.where(si < stub, Rm * 0.35 * _ends(si, 0.01, 1.0), r)
        grooves = int(rng.integers(3, 9))
        for g in rng.uniform(0.15, 0.85, size=grooves):
            r *= 1.0 - 0.08 * np.exp(-((si - g) / 0.006) ** 2)
        rings = S.ellipse_rings(r, r, 16)
    mesh = S.sweep(_centreline(L, bend, P), rings)
    e = mesh.extents.max()
    return S.transformed(mesh, np.diag([*([float(np.clip(e, 0.152, 0.248)) / e] * 3), 1.0]))
