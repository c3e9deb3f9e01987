"""Kitchen things with long handles: spatula (lying flat), frying pan and saucepan / pot
(standing, handle along +x)."""

from __future__ import annotations

import numpy as np
import trimesh

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


def _plate(outline: np.ndarray, thickness: float, z: float = 0.0) -> trimesh.Trimesh:
    """Convex plate: hull of a (P, 2) x-y outline extruded to `thickness` around height z."""
    return S.hull(np.concatenate([np.column_stack([outline, np.full(len(outline), z + dz)])
                                  for dz in (-thickness / 2, thickness / 2)]))


def _rounded_outline(corners: np.ndarray, radius: float, steps: int = 6) -> np.ndarray:
    """Points of a convex polygon (corners counter-clockwise) with every corner rounded."""
    pts = []
    for c in corners:
        a = np.linspace(0, 2 * np.pi, 4 * steps, endpoint=False)
        pts.append(c + radius * np.column_stack([np.cos(a), np.sin(a)]))
    return np.concatenate(pts)


@register("spatula", (0.25, 0.32), 0.01, "spatula / turner lying flat: wide thin blade, optional slots, bent neck, flat handle")
def spatula(rng: np.random.Generator) -> trimesh.Trimesh:
    L = U(rng, 0.255, 0.315)
    Lb = U(rng, 0.075, 0.11)
    Wb = U(rng, 0.055, 0.09)
    tb = U(rng, 0.002, 0.0035)
    back_w = Wb * U(rng, 0.55, 0.85)
    r = U(rng, 0.003, 0.012)
    # blade on the table from x = 0 (back) to Lb (front edge); corners inset by r
    corners = np.array([[r, -back_w / 2 + r], [Lb - r, -Wb / 2 + r], [Lb - r, Wb / 2 - r], [r, back_w / 2 - r]])
    blade = _plate(_rounded_outline(corners, r), tb, tb / 2)
    if rng.random() < 0.5:  # slots
        n = int(rng.integers(3, 6))
        pitch = (Wb * 0.7) / n
        cuts = []
        for k in range(n):
            y = (k - (n - 1) / 2) * pitch
            sw = pitch * U(rng, 0.3, 0.45)
            cuts.append(_plate(_rounded_outline(np.array([[Lb * 0.22, y], [Lb * 0.78, y]]), sw / 2), 4 * tb, tb / 2))
        blade = S.difference(blade, *cuts)
    drop = U(rng, 0.01, 0.025)  # the handle rides this much higher than the blade
    Wh, Th = U(rng, 0.018, 0.028), U(rng, 0.008, 0.014)
    neck_len = U(rng, 0.03, 0.06)
    Lh = L - Lb - neck_len
    x_neck = -neck_len
    neck_w = Wh * U(rng, 0.45, 0.7)
    neck = S.hull(np.array([[x, y, z] for x, zc, w, t in ((0.006, tb / 2, back_w * 0.5, tb), (x_neck, drop + Th / 2, neck_w, Th * 0.6))
                            for y in (-w / 2, w / 2) for z in (zc - t / 2, zc + t / 2)]))
    handle = S.rounded_slab(Wh, Lh, Th, Wh * U(rng, 0.2, 0.49), Th * U(rng, 0.2, 0.45), sections=6)
    handle.apply_transform(S.rotation([0, 0, 1], np.pi / 2))  # length along x
    handle.apply_translation([x_neck - Lh / 2 + 0.004, 0.0, drop + Th / 2])
    parts = [blade, neck, handle]
    if rng.random() < 0.5:  # hanging hole near the end of the handle
        hole = S.cylinder_z(min(0.004, Wh * 0.25), 4 * Th, center=(x_neck - Lh + 0.004 + Wh * 0.6, 0.0, drop + Th / 2), sections=20)
        return S.difference(S.union(*parts), hole)
    return S.union(*parts)


def _vessel(R_top: float, R_bot: float, H: float, t: float, tb: float, lip: float) -> tuple[trimesh.Trimesh, trimesh.Trimesh]:
    """(open vessel, its inside cavity extended upwards) as solids of revolution."""
    rows = [(0.0, 0.0, 0.0), (R_bot, 0.0, min(0.012, 0.3 * H)), (R_top, H - lip, 0.002 if lip else t * 0.5)]
    if lip:
        rows += [(R_top + lip, H, lip * 0.5)]
    rows += [(R_top - t, H, t * 0.45), (R_bot - t, tb, min(0.01, 0.3 * H)), (0.0, tb, 0.0)]
    body = S.revolve(S.profile(rows, steps=4), sections=64)
    cavity = S.revolve(np.array([[0.0, tb], [R_bot - t, tb], [R_top - t, H], [R_top - t, H + 0.3], [0.0, H + 0.3]]), sections=64)
    return body, cavity


def _long_handle(x0: float, z0: float, reach: float, rise: float, W: float, Th: float, rng: np.random.Generator) -> trimesh.Trimesh:
    """Handle from (x0, z0) outwards along +x, tilted up by `rise` radians, with a hanging hole half the time."""
    Lh = reach / np.cos(rise)
    bar = S.rounded_box([Lh, W, Th], Th * U(rng, 0.25, 0.45), subdivisions=1)
    v = bar.vertices.copy()
    v[:, 1] *= 1.0 + U(rng, 0.0, 0.3) * (v[:, 0] / Lh + 0.5)  # widens (or not) towards the end
    bar = S._oriented(trimesh.Trimesh(v, bar.faces))
    if rng.random() < 0.5:
        bar = S.difference(bar, S.cylinder_z(min(0.006, W * 0.25), 3 * Th, center=(Lh / 2 - W * 0.8, 0.0, 0.0), sections=20))
    bar.apply_translation([Lh / 2, 0.0, 0.0])
    bar.apply_transform(S.rotation([0, 1, 0], -rise))
    bar.apply_translation([x0, 0.0, z0])
    return bar


@register("pan", (0.30, 0.45), 0.03, "frying pan: shallow flared pan with a long rising handle")
def pan(rng: np.random.Generator) -> trimesh.Trimesh:
    total = U(rng, 0.31, 0.44)
    R_top = U(rng, max(0.085, total / 4.2), min(0.135, (total - 0.13) / 2))  # handle at most ~1.1 diameters
    H = U(rng, 0.03, 0.055)
    R_bot = R_top - H * U(rng, 0.25, 0.6)
    t = U(rng, 0.0025, 0.005)
    body, cavity = _vessel(R_top, R_bot, H, t, U(rng, 0.005, 0.009), 0.0)  # heavy base: it sits flat
    Th = U(rng, 0.01, 0.015)
    W = U(rng, 0.018, 0.026)
    rise = np.radians(U(rng, 5.0, 20.0))
    x0 = R_top - t - 0.01
    handle = _long_handle(x0, H - Th * 0.6, total - R_top - x0, rise, W, Th, rng)
    handle = S.difference(handle, cavity)
    return S.union(body, handle)


@register("pot", (0.19, 0.43), 0.06, "saucepan with one long handle or stock pot with two side handles (ear tabs or loops)")
def pot(rng: np.random.Generator) -> trimesh.Trimesh:
    long_handle = rng.random() < 0.5
    R = U(rng, 0.065, 0.1)
    H = U(rng, 0.07, 0.14)
    t = U(rng, 0.0025, 0.004)
    lip = U(rng, 0.0, 0.004) if rng.random() < 0.6 else 0.0
    body, cavity = _vessel(R, R * U(rng, 0.94, 1.0), H, t, U(rng, 0.004, 0.008), lip)
    if long_handle:
        total = U(rng, 0.3, 0.42)
        Th = U(rng, 0.012, 0.02)
        x0 = R - t - 0.01
        handle = _long_handle(x0, H * U(rng, 0.75, 0.9) - Th, total - R - x0, np.radians(U(rng, 5.0, 20.0)), U(rng, 0.02, 0.03), Th, rng)
        return S.union(body, S.difference(handle, cavity))
    reach = U(rng, 0.025, 0.045)
    w = U(rng, 0.045, 0.08)
    th = U(rng, 0.006, 0.012)
    z = H - lip - th / 2 - U(rng, 0.004, 0.015)
    ears = []
    loops = rng.random() < 0.5
    for side in (-1.0, 1.0):
        tab = S.rounded_slab(w, reach + 0.012, th, min(w, reach) * 0.45, th * 0.4, sections=6)
        hole = S.rounded_slab(w * 0.6 if loops else w * 0.45, reach * 0.55, 4 * th, reach * 0.25, 0.0, sections=4)
        hole.apply_translation([0.0, (reach + 0.012) / 2 - reach * 0.55 / 2 - max(0.005, reach * 0.15), 0.0])
        ear = S.difference(tab, hole)
        ear.apply_transform(S.rotation([0, 0, 1], -side * np.pi / 2))  # y (reach) -> side * x
        ear.apply_translation([side * (R + reach / 2 - 0.006), 0.0, z])
        ears.append(S.difference(ear, cavity))
    return S.union(body, *ears)
