"""Simple solids with variety: box, ball, cylinder/tube, knife."""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh import creation

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


@register("box", (0.04, 0.21), 0.015, "box: sharp, rounded or chamfered edges, any proportions a hand can hold")
def box(rng: np.random.Generator) -> trimesh.Trimesh:
    long_side = U(rng, 0.05, 0.20)
    mid = long_side * U(rng, 0.3, 1.0)
    short = max(0.02, min(mid * U(rng, 0.25, 1.0), 0.09))
    mid = max(mid, short)
    extents = np.array([mid, short, long_side])[rng.permutation(3)]
    style = rng.choice(["sharp", "rounded", "chamfered"], p=[0.3, 0.45, 0.25])
    if style == "rounded":
        return S.rounded_box(extents, U(rng, 0.002, 0.3 * short))
    if style == "chamfered":
        return S.chamfered_box(extents, U(rng, 0.002, 0.2 * short))
    return S.rounded_box(extents, 0.0)


@register("ball", (0.035, 0.135), 0.03, "ball: sphere or slightly squashed/stretched ball")
def ball(rng: np.random.Generator) -> trimesh.Trimesh:
    r = U(rng, 0.02, 0.06)
    mesh = creation.icosphere(subdivisions=3, radius=r)
    if rng.random() < 0.4:
        mesh.apply_scale(np.array([1.0, U(rng, 0.9, 1.1), U(rng, 0.85, 1.15)]))
    return S._oriented(mesh)


@register("cylinder", (0.05, 0.26), 0.012, "cylinder or tube: bevelled rod, hollow tube, capsule or hexagonal bar")
def cylinder(rng: np.random.Generator) -> trimesh.Trimesh:
    L = U(rng, 0.06, 0.25)
    r = U(rng, 0.008, 0.035)
    style = rng.choice(["rod", "tube", "capsule", "hex"])
    if style == "rod":
        bevel = U(rng, 0.0005, 0.6 * r)
        prof = S.fillet(np.array([[0, 0], [r, 0], [r, L], [0, L]]), [0, bevel, bevel, 0])
        return S.revolve(prof, sections=40)
    if style == "tube":
        ri = r * U(rng, 0.5, 0.85)
        e = min((r - ri) * 0.45, 0.002)
        loop = S.fillet(np.array([[ri, 0], [r, 0], [r, L], [ri, L], [ri, 0], [r, 0]]), [0, e, e, e, e, 0])
        loop = np.vstack([loop[1:-1], loop[1:2]])  # closed loop starting at the first rounded corner
        return S.revolve(loop, sections=40)
    if style == "capsule":
        return S._oriented(creation.capsule(height=max(L - 2 * r, 0.001), radius=r, count=[24, 24]))
    # hexagonal bar with chamfered ends
    c = U(rng, 0.0005, 0.3 * r)
    ang = np.arange(6) * np.pi / 3
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    pts = [np.column_stack([ring * r, np.full(6, z)]) for z in (c, L - c)]
    pts += [np.column_stack([ring * (r - c), np.full(6, z)]) for z in (0.0, L)]
    return S.hull(np.concatenate(pts))


@register("knife", (0.16, 0.34), 0.0015, "knife lying flat: chef, paring or butter blade, wedge section, handle and optional bolster")
def knife(rng: np.random.Generator) -> trimesh.Trimesh:
    Lb = U(rng, 0.08, 0.19)
    Wb = U(rng, 0.015, 0.045)
    tb = U(rng, 0.0015, 0.003)
    style = rng.choice(["chef", "paring", "butter"])
    s = np.linspace(0, 1, 16)
    if style == "butter":  # parallel edges with a round tip
        edge_y = np.full_like(s, -Wb)
        tip = np.linspace(-np.pi / 2, np.pi / 2, 9)
        tip_pts = np.column_stack([Lb - Wb / 2 + Wb / 2 * np.cos(tip), -Wb / 2 + Wb / 2 * np.sin(tip)])
        edge = np.column_stack([s * (Lb - Wb / 2), edge_y])
        outline = np.concatenate([edge, tip_pts, [[0.0, 0.0]]])
        spine = np.column_stack([np.linspace(0, Lb - Wb / 2, 8), np.zeros(8)])
    else:  # convex curved edge rising to a point on the spine
        power = U(rng, 1.5, 3.0) if style == "chef" else U(rng, 1.1, 1.6)
        edge = np.column_stack([s * Lb, -Wb * (1 - s**power)])
        outline = edge
        spine = np.column_stack([np.linspace(0, Lb, 8), np.zeros(8)])
    thin = 0.0003
    blade_pts = [np.column_stack([outline, np.full(len(outline), z)]) for z in (-thin, thin)]
    blade_pts += [np.column_stack([spine, np.full(len(spine), z)]) for z in (-tb / 2, tb / 2)]
    blade = S.hull(np.concatenate(blade_pts))
    blade.apply_translation([0.0, Wb / 2, 0.0])
    Lh = U(rng, 0.08, 0.13)
    Wh = U(rng, 0.016, 0.026)
    Th = U(rng, 0.010, 0.019)
    handle = S.rounded_box([Lh, Wh, Th], U(rng, 0.002, 0.45 * Th), subdivisions=1)
    handle.apply_translation([-Lh / 2 + 0.004, Wb / 2 - Wb * 0.5 + (Wh * 0.1), 0.0])
    parts = [blade, handle]
    if rng.random() < 0.5:
        bolster = S.rounded_box([U(rng, 0.006, 0.014), max(Wh, Wb) * 1.02, Th * U(rng, 0.8, 1.0)], 0.002, subdivisions=1)
        bolster.apply_translation([0.001, Wb / 2 - Wb * 0.5 + (Wh * 0.1), 0.0])
        parts.append(bolster)
    return S.union(*parts)
