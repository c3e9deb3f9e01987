"""Hand-held devices: cellphone, camera, remote control."""

from __future__ import annotations

import numpy as np
import trimesh

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


@register("cellphone", (0.095, 0.175), 0.006, "cellphone lying flat: smartphone slab or thicker feature phone, optional camera bump")
def cellphone(rng: np.random.Generator) -> trimesh.Trimesh:
    if rng.random() < 0.75:  # smartphone
        W, L, T = U(rng, 0.062, 0.080), U(rng, 0.125, 0.168), U(rng, 0.007, 0.011)
    else:  # feature phone
        W, L, T = U(rng, 0.044, 0.054), U(rng, 0.100, 0.125), U(rng, 0.012, 0.018)
    body = S.rounded_slab(W, L, T, U(rng, 0.004, 0.012), U(rng, 0.001, 0.45 * T), sections=6)
    if rng.random() < 0.6:  # camera bump on the back (z-)
        bw, bl, bt = U(rng, 0.012, 0.04), U(rng, 0.012, 0.035), U(rng, 0.0008, 0.0025)
        bump = S.rounded_slab(bw, bl, bt + 0.002, U(rng, 0.002, 0.006), 0.0005, sections=4)
        side = rng.choice([-1.0, 1.0])
        bump.apply_translation([side * (W / 2 - bw / 2 - 0.006), L / 2 - bl / 2 - 0.006, -T / 2 - bt / 2 + 0.001])
        body = S.union(body, bump)
    return body


@register("camera", (0.085, 0.16), 0.025, "camera: compact or DSLR-like body with lens barrel, grip and top controls")
def camera(rng: np.random.Generator) -> trimesh.Trimesh:
    dslr = rng.random() < 0.5
    W = U(rng, 0.11, 0.14) if dslr else U(rng, 0.09, 0.115)
    Hh = U(rng, 0.07, 0.09) if dslr else U(rng, 0.055, 0.07)
    D = U(rng, 0.035, 0.05) if dslr else U(rng, 0.022, 0.035)
    parts = [S.rounded_box([W, D, Hh], U(rng, 0.003, 0.01), subdivisions=1)]
    # lens along -y
    lr = U(rng, 0.022, 0.034) if dslr else U(rng, 0.013, 0.02)
    lr = min(lr, 0.45 * Hh)
    ll = U(rng, 0.03, 0.07) if dslr else U(rng, 0.006, 0.02)
    lx = U(rng, -0.1, 0.15) * W
    lz = U(rng, -0.08, 0.0) * Hh
    prof = S.fillet(np.array([[0, 0], [lr, 0], [lr, ll * 0.6], [lr * 0.9, ll * 0.65], [lr * 0.9, ll], [0, ll]]),
                    [0, 0, 0.001, 0.0005, 0.002, 0])
    lens = S.revolve(prof, sections=40)
    lens.apply_transform(S.rotation([1, 0, 0], np.pi / 2))  # +z -> -y
    lens.apply_translation([lx, -D / 2 + 0.002, lz])
    parts.append(lens)
    if dslr or rng.random() < 0.5:  # hand grip on the right of the front
        gw = U(rng, 0.018, 0.03)
        gd = U(rng, 0.008, 0.02)
        grip = S.rounded_box([gw, D + gd, Hh * U(rng, 0.85, 1.0)], 0.3 * gw, subdivisions=1)
        grip.apply_translation([-W / 2 + gw / 2, -gd / 2, 0.0])
        parts.append(grip)
    if dslr:  # viewfinder hump
        hw, hh = U(rng, 0.03, 0.05), U(rng, 0.01, 0.02)
        hump = S.chamfered_box([hw, D * 0.8, hh * 2], hh * 0.7)
        hump.apply_translation([lx, 0.0, Hh / 2])
        parts.append(hump)
    shutter = S.cylinder_z(U(rng, 0.004, 0.007), 0.006, center=(-W / 2 + 0.015, 0.0, Hh / 2 + 0.002), sections=20)
    parts.append(shutter)
    return S.union(*parts)


@register("remote", (0.13, 0.25), 0.013, "remote control: long tapered slab with buttons")
def remote(rng: np.random.Generator) -> trimesh.Trimesh:
    W, L, T = U(rng, 0.035, 0.06), U(rng, 0.14, 0.24), U(rng, 0.015, 0.028)
    body = S.rounded_slab(W, L, T, U(rng, 0.004, 0.45 * W), U(rng, 0.002, 0.45 * T), sections=6)
    taper = U(rng, 0.0, 0.3)
    v = body.vertices.copy()
    v[:, 0] *= 1.0 - taper * (0.5 - v[:, 1] / L)  # narrower at -y
    if rng.random() < 0.5:  # thicker at the battery end
        v[:, 2] *= 1.0 + U(rng, 0.0, 0.35) * (v[:, 1] / L + 0.5) * (v[:, 2] < 0)
    body = S._oriented(trimesh.Trimesh(v, body.faces))
    buttons = []
    rows, cols = int(rng.integers(3, 6)), int(rng.integers(2, 4))
    pitch_y = min(0.014, 0.5 * L / rows)
    pitch_x = min(0.45 * W / cols * 1.6, 0.012)
    br = min(0.35 * pitch_x, 0.0045)
    for i in range(rows):
        for j in range(cols):
            x = (j - (cols - 1) / 2) * pitch_x
            y = L * 0.05 - i * pitch_y
            buttons.append(S.cylinder_z(br, 0.004, center=(x, y, T / 2 + 0.0003), sections=12))
    buttons.append(S.cylinder_z(min(0.006, 0.3 * W), 0.004, center=(0.0, L / 2 - 0.02, T / 2 + 0.0003), sections=20))
    return S.union(body, *buttons)
