"""Solids of revolution people hold: bottle, jar, can, cup, mug (with handle), bowl."""

from __future__ import annotations

import numpy as np
import trimesh

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


def _profile(points_and_radii: list[tuple[float, float, float]], steps: int = 4) -> np.ndarray:
    """(r, z, fillet radius) triples -> filleted (P, 2) profile."""
    arr = np.asarray(points_and_radii, dtype=np.float64)
    return S.fillet(arr[:, :2], arr[:, 2], steps=steps)


@register("bottle", (0.14, 0.32), 0.045, "drink bottle: body, shoulder, neck and screw cap; optional waist and neck ring")
def bottle(rng: np.random.Generator) -> trimesh.Trimesh:
    R = U(rng, 0.024, 0.045)
    H = U(rng, 0.15, 0.30)
    bevel = U(rng, 0.002, 0.008)
    body = H * U(rng, 0.48, 0.68)
    shoulder = H * U(rng, 0.10, 0.22)
    rn = float(np.clip(R * U(rng, 0.3, 0.5), 0.009, 0.019))
    cap_h = U(rng, 0.012, 0.024)
    rc = rn * U(rng, 1.06, 1.22)
    z_neck = H - cap_h
    round_shoulder = rng.random() < 0.6
    pts = [(0.0, 0.0, 0.0), (R * U(rng, 0.96, 1.0), 0.0, bevel)]
    if rng.random() < 0.4:  # grip waist
        w = R * U(rng, 0.86, 0.95)
        pts += [(R, body * 0.25, body * 0.1), (w, body * 0.5, body * 0.2), (R, body * 0.75, body * 0.1)]
    pts += [(R, body, shoulder * (0.9 if round_shoulder else 0.25))]
    pts += [(rn, body + shoulder, shoulder * (0.5 if round_shoulder else 0.1))]
    if rng.random() < 0.5 and z_neck - (body + shoulder) > 0.012:  # support ring under the cap
        zr = z_neck - U(rng, 0.004, 0.008)
        pts += [(rn, zr - 0.002, 0.0), (rn * 1.18, zr - 0.001, 0.0005), (rn * 1.18, zr, 0.0005), (rn, zr + 0.0005, 0.0)]
    pts += [(rn, z_neck, 0.0), (rc, z_neck, 0.0005), (rc, H, U(rng, 0.001, 0.004)), (0.0, H, 0.0)]
    return S.revolve(_profile(pts), sections=48)


@register("jar", (0.07, 0.19), 0.05, "jar: wide body with a short shoulder and a screw lid")
def jar(rng: np.random.Generator) -> trimesh.Trimesh:
    R = U(rng, 0.03, 0.055)
    H = U(rng, 0.07, 0.17)
    lid_h = U(rng, 0.012, 0.028)
    rn = R * U(rng, 0.72, 0.92)
    rl = rn + U(rng, 0.001, 0.004)
    shoulder = U(rng, 0.005, 0.02)
    z_body = H - lid_h - shoulder - U(rng, 0.003, 0.008)
    bevel = U(rng, 0.003, 0.012)
    pts = [(0.0, 0.0, 0.0), (R, 0.0, bevel)]
    if rng.random() < 0.5:  # label recess
        d = U(rng, 0.0008, 0.002)
        pts += [(R, z_body * 0.2, 0.001), (R - d, z_body * 0.22, 0.001), (R - d, z_body * 0.8, 0.001), (R, z_body * 0.82, 0.001)]
    pts += [(R, z_body, shoulder * 0.8), (rn, z_body + shoulder, 0.002), (rn, H - lid_h, 0.0),
            (rl, H - lid_h, 0.0005), (rl, H, U(rng, 0.001, 0.005)), (0.0, H, 0.0)]
    return S.revolve(_profile(pts), sections=56)


@register("can", (0.05, 0.17), 0.045, "can: soda can (domed base, necked top) or food can (ribbed, rimmed)")
def can(rng: np.random.Generator) -> trimesh.Trimesh:
    R = U(rng, 0.026, 0.042)
    H = U(rng, 0.05, 0.16)
    if rng.random() < 0.5:  # soda style
        neck = U(rng, 0.008, 0.016)
        pts = [(0.0, U(rng, 0.004, 0.008), 0.0), (R * 0.72, 0.0, 0.002), (R * 0.88, 0.0, 0.002),
               (R, U(rng, 0.006, 0.012), 0.004), (R, H - neck, 0.006), (R * U(rng, 0.8, 0.88), H - 0.002, 0.001),
               (R * 0.8, H, 0.0005), (R * 0.76, H, 0.0), (R * 0.75, H - 0.003, 0.0005), (0.0, H - 0.003, 0.0)]
    else:  # food can with end rims and ribs
        rim = U(rng, 0.0008, 0.0016)
        pts = [(0.0, 0.002, 0.0), (R - 0.002, 0.002, 0.0), (R - 0.002, 0.0, 0.0), (R + rim, 0.0, 0.0004),
               (R + rim, 0.004, 0.0004), (R, 0.005, 0.0)]
        ribs = int(rng.integers(0, 6))
        if ribs:
            zs = np.linspace(0.012, H - 0.012, ribs + 2)[1:-1]  # clear of the end rims
            for z in zs:
                pts += [(R, z - 0.003, 0.001), (R - 0.0015, z, 0.001), (R, z + 0.003, 0.001)]
        pts += [(R, H - 0.005, 0.0), (R + rim, H - 0.004, 0.0004), (R + rim, H, 0.0004), (R - 0.002, H, 0.0),
                (R - 0.002, H - 0.002, 0.0), (0.0, H - 0.002, 0.0)]
    return S.revolve(_profile(pts), sections=56)


@register("cup", (0.06, 0.14), 0.04, "cup without handle: tapered thin wall (paper cup, tumbler), optional rolled rim")
def cup(rng: np.random.Generator) -> trimesh.Trimesh:
    Rb = U(rng, 0.022, 0.034)
    Rt = Rb * U(rng, 1.05, 1.45)
    H = U(rng, 0.065, 0.13)
    t = U(rng, 0.0018, 0.004)
    tb = U(rng, 0.003, 0.012)
    pts = [(0.0, 0.0, 0.0), (Rb, 0.0, U(rng, 0.001, 0.005))]
    if rng.random() < 0.5:  # rolled / thickened rim
        lip = U(rng, 0.0015, 0.003)
        pts += [(Rt, H - 2 * lip, 0.0005), (Rt + lip, H - lip, lip * 0.8), (Rt, H, lip * 0.6)]
    else:
        pts += [(Rt, H, t * 0.5)]
    rin_top = Rt - t
    rin_bot = Rb - t * 1.2
    pts += [(rin_top, H, t * 0.4), (rin_bot, tb, U(rng, 0.002, 0.008)), (0.0, tb, 0.0)]
    return S.revolve(_profile(pts), sections=56)


def _superellipse_path(center_x: float, center_z: float, a: float, b: float, n: float, count: int = 40) -> np.ndarray:
    """(count, 3) closed loop in the x-z plane: |x/a|^n + |z/b|^n = 1 around (center_x, center_z)."""
    t = np.linspace(0, 2 * np.pi, count, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    x = center_x + a * np.sign(c) * np.abs(c) ** (2.0 / n)
    z = center_z + b * np.sign(s) * np.abs(s) ** (2.0 / n)
    return np.column_stack([x, np.zeros_like(x), z])


def _tube_loop(path: np.ndarray, thickness: float, width: float, sides: int = 12) -> trimesh.Trimesh:
    """Closed tube along a closed planar x-z `path` (P, 3); elliptical section: in-plane
    `thickness`, along y `width`. Torus topology, watertight."""
    P = len(path)
    tangent = np.roll(path, -1, axis=0) - np.roll(path, 1, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    y = np.array([0.0, 1.0, 0.0])
    normal = np.cross(tangent, y)
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    verts = (path[:, None, :] + np.cos(ang)[None, :, None] * normal[:, None, :] * thickness / 2
             + np.sin(ang)[None, :, None] * y[None, None, :] * width / 2).reshape(-1, 3)
    faces = []
    for i in range(P):
        j = (i + 1) % P
        for k in range(sides):
            m = (k + 1) % sides
            a, b, c, d = i * sides + k, i * sides + m, j * sides + m, j * sides + k
            faces += [(a, b, c), (a, c, d)]
    return S._oriented(trimesh.Trimesh(verts, np.asarray(faces), process=True))


@register("mug", (0.08, 0.16), 0.06, "mug with a handle: straight or tapered wall, ring or D-shaped handle")
def mug(rng: np.random.Generator) -> trimesh.Trimesh:
    Rb = U(rng, 0.033, 0.046)
    Rt = Rb * U(rng, 0.94, 1.12)
    H = U(rng, 0.075, 0.115)
    t = U(rng, 0.003, 0.006)
    tb = U(rng, 0.006, 0.012)
    body_pts = [(0.0, 0.0, 0.0), (Rb, 0.0, U(rng, 0.002, 0.008)), (Rt, H, t * 0.5), (Rt - t, H, t * 0.5),
                (Rb - t, tb, U(rng, 0.003, 0.01)), (0.0, tb, 0.0)]
    body = S.revolve(_profile(body_pts), sections=56)
    # handle loop on the +x side; its inner half is cut away at mid-wall so the ends sit in the wall
    ht = U(rng, 0.007, 0.012)
    hw = U(rng, 0.008, 0.016)
    opening = U(rng, 0.016, 0.028)
    h_height = H * U(rng, 0.5, 0.8)
    cz = float(np.clip(H * U(rng, 0.45, 0.55), h_height / 2 + ht, H - h_height / 2 - ht))
    r_out = Rb + (Rt - Rb) * cz / H
    r_mid = r_out - t / 2
    a = (r_out + opening + ht / 2 - (r_mid - 0.004)) / 2
    cx = r_mid - 0.004 + a
    b = h_height / 2 - ht / 2
    path = _superellipse_path(cx, cz, a, b, U(rng, 2.0, 4.5))
    loop = _tube_loop(path, ht, hw)
    cut = S.revolve(np.array([[0.0, -0.01], [Rb - t / 2, -0.01], [Rt - t / 2, H + 0.01], [0.0, H + 0.01]]), sections=56)
    handle = S.difference(loop, cut)
    return S.union(body, handle)


@register("bowl", (0.09, 0.2), 0.02, "bowl: elliptic wall on a foot ring, optional flared rim")
def bowl(rng: np.random.Generator) -> trimesh.Trimesh:
    R = U(rng, 0.045, 0.09)
    H = R * U(rng, 0.45, 0.8)
    t = U(rng, 0.0025, 0.006)
    hf = U(rng, 0.002, 0.008)
    tb = hf + U(rng, 0.003, 0.007)
    phi0 = np.arccos(1 - hf / H)
    phis = np.linspace(phi0, np.pi / 2, 18)
    outer = np.column_stack([R * np.sin(phis), H * (1 - np.cos(phis))])
    rf = min(outer[0, 0] * U(rng, 0.6, 0.9), outer[0, 0] - 0.002)
    rows = [(0.0, 0.0, 0.0), (rf, 0.0, 0.0008), (rf, hf, 0.0005)]
    rows += [(r, z, 0.0) for r, z in outer]
    if rng.random() < 0.4:  # flared rim
        f = U(rng, 0.003, 0.008)
        rows += [(R + f, H + f * 0.4, t * 0.5)]
        top_r = R + f
    else:
        top_r = R
    phis_in = np.linspace(np.pi / 2, 0, 18)
    inner = np.column_stack([(R - t) * np.sin(phis_in), H - (H - tb) * np.cos(phis_in)])
    rows[-1] = (rows[-1][0], rows[-1][1], t * 0.5)
    rows += [(top_r - t, rows[-1][1], t * 0.45)] if top_r != R else []
    rows += [(r, z, 0.0) for r, z in inner]
    rows[-1] = (0.0, tb, 0.0)
    return S.revolve(_profile(rows, steps=3), sections=56)
