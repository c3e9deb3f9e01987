"""Desk and shelf things: pens and markers, books, flat boxes and large cartons, lying flat."""

from __future__ import annotations

import numpy as np
import trimesh

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


def _clip(x_root: float, x_tip: float, r: float, rng: np.random.Generator) -> trimesh.Trimesh:
    """Pocket clip along x on top (+z) of a barrel of radius r: a thin bar with a root block."""
    w, t, gap = U(rng, 0.0025, 0.004), U(rng, 0.0008, 0.0015), U(rng, 0.0006, 0.0012)
    length = abs(x_tip - x_root)
    bar = S.rounded_box([length, w, t], t * 0.45, subdivisions=1)
    bar.apply_translation([(x_root + x_tip) / 2, 0.0, r + gap + t / 2])
    root = S.rounded_box([0.006, w, gap + t + 0.0015], 0.0008, subdivisions=1)
    root.apply_translation([x_root - np.sign(x_tip - x_root) * 0.001, 0.0, r + (gap + t) / 2 - 0.0005])
    return S.union(bar, root)


@register("pen", (0.12, 0.155), 0.0075, "pen, marker or pencil lying flat: capped or click ballpoint with clip, thick capped marker, hexagonal pencil")
def pen(rng: np.random.Generator) -> trimesh.Trimesh:
    kind = rng.choice(["ballpoint", "marker", "pencil"], p=[0.4, 0.35, 0.25])
    L = U(rng, 0.125, 0.148)
    if kind == "pencil":  # hexagonal body (lies on a flat), sharpened cone, ferrule and eraser
        rc = U(rng, 0.0047, 0.0055)
        cone = U(rng, 0.016, 0.024)
        back = U(rng, 0.012, 0.018)
        ang = np.pi / 6 + np.arange(6) * np.pi / 3
        ring = np.column_stack([rc * np.cos(ang), rc * np.sin(ang)])
        body = S.hull(np.concatenate([np.column_stack([ring, np.full(6, z)]) for z in (back - 0.002, L - cone)] + [[[0, 0, L]]]))
        rows = [(0.0, 0.0, 0.0), (rc * 0.8, 0.0, rc * 0.35), (rc * 0.8, back * 0.4, 0.0), (rc * 0.9, back * 0.4, 0.0),
                (rc * 0.9, back, 0.0), (0.0, back, 0.0)]
        end = S.revolve(S.profile(rows), sections=24)
        return S.along_x(S.union(body, end))
    if kind == "ballpoint":
        r = U(rng, 0.004, 0.0055)
        capped = rng.random() < 0.5
        tip = U(rng, 0.012, 0.02)
        rows = [(0.0, 0.0, 0.0), (r * 0.8, 0.0, r * 0.4), (r, 0.004, 0.002)] if capped else \
            [(0.0, 0.0, 0.0), (r * 0.75, 0.0, r * 0.4), (r * 0.75, 0.006, 0.0), (r * 0.5, 0.007, 0.0), (r * 0.5, 0.009, 0.0)]
        rows += [(r, 0.012, 0.002), (r * U(rng, 0.97, 1.05), L * 0.6, 0.004), (r * U(rng, 0.85, 0.95), L - tip, 0.003),
                 (r * 0.35, L - 0.0015, 0.0008), (0.0003 + r * 0.08, L, 0.0), (0.0, L, 0.0)]
        body = S.revolve(S.profile(rows), sections=32)
        if capped:  # cap over the writing end, clip running back along it
            lc = U(rng, 0.045, 0.06)
            rc = r * U(rng, 1.08, 1.18)
            cap = S.revolve(S.profile([(0.0, L - lc, 0.0), (rc, L - lc, 0.0005), (rc, L - 0.004, 0.002),
                                       (rc * 0.6, L + 0.002, 0.002), (0.0, L + 0.002, 0.0)]), sections=32)
            body = S.union(S.along_x(body), S.along_x(cap))
            return S.union(body, _clip(L - 0.006, L - lc * 0.9, rc, rng))
        return S.union(S.along_x(body), _clip(0.012, 0.012 + U(rng, 0.035, 0.05), r, rng))
    # marker: thick barrel, cap with a ring, flat or rounded ends
    r = U(rng, 0.006, 0.0082)
    lc = U(rng, 0.04, 0.055)
    rc = r * U(rng, 1.04, 1.1)
    body = S.revolve(S.profile([(0.0, 0.0, 0.0), (r * 0.9, 0.0, 0.001), (r, 0.003, 0.001), (r, L - lc + 0.004, 0.0),
                                (r * 0.7, L - lc + 0.008, 0.0), (0.0, L - lc + 0.008, 0.0)]), sections=32)
    end_r = U(rng, 0.001, rc * 0.9)
    cap = S.revolve(S.profile([(0.0, L - lc, 0.0), (rc, L - lc, 0.0006), (rc, L - lc + 0.003, 0.0), (rc * 1.05, L - lc + 0.005, 0.0005),
                               (rc * 1.05, L - lc + 0.008, 0.0005), (rc, L - lc + 0.01, 0.0), (rc, L, end_r), (0.0, L, 0.0)]), sections=32)
    mesh = S.union(S.along_x(body), S.along_x(cap))
    if rng.random() < 0.4:
        mesh = S.union(mesh, _clip(L - 0.008, L - lc * 0.85, rc, rng))
    return mesh


def _flat_sizes(rng: np.random.Generator) -> tuple[float, float, float]:
    # (just inside 15-25 x 10-18 x 1.5-5 cm: rounded edges may lose a few micrometres)
    long_side = U(rng, 0.151, 0.249)
    return long_side, float(np.clip(long_side * U(rng, 0.55, 0.85), 0.101, 0.179)), U(rng, 0.0155, 0.0495)


@register("book", (0.15, 0.25), 0.015, "book lying flat: hardcover (boards, rounded spine, recessed page block) or paperback")
def book(rng: np.random.Generator) -> trimesh.Trimesh:
    H, W, T = _flat_sizes(rng)  # height along x, width along y, thickness z; spine on -y
    if rng.random() < 0.35:  # paperback: one block with slightly rounded edges
        return S.rounded_box([H, W, T], U(rng, 0.0008, 0.003), subdivisions=1)
    c = U(rng, 0.0018, 0.003)  # board thickness
    ov = U(rng, 0.002, 0.004)  # boards overhang the pages
    sp = U(rng, 0.003, 0.007)  # spine bulge
    pages = S.rounded_box([H - 2 * ov, W - ov - sp, T - 2 * c + 0.001], 0.0005, subdivisions=1)
    pages.apply_translation([0.0, -W / 2 + sp + (W - ov - sp) / 2 - 0.0005, 0.0])
    boards = []
    for z in (-T / 2 + c / 2, T / 2 - c / 2):
        b = S.rounded_box([H, W - sp, c], min(0.0009, c * 0.45), subdivisions=1)
        b.apply_translation([0.0, -W / 2 + sp + (W - sp) / 2, z])
        boards.append(b)
    a = np.linspace(np.pi / 2, 3 * np.pi / 2, 12)
    arc = np.column_stack([-W / 2 + sp + sp * np.cos(a) * 1.0, T / 2 * np.sin(a)])
    arc = np.concatenate([arc, [[-W / 2 + sp + c, T / 2], [-W / 2 + sp + c, -T / 2]]])
    spine = S.hull(np.concatenate([np.column_stack([np.full(len(arc), x), arc]) for x in (-H / 2, H / 2)]))
    return S.union(pages, *boards, spine)


@register("flatbox", (0.15, 0.25), 0.015, "flat box: lidded gift/board-game box with a lid step, round-cornered tin, or carton")
def flatbox(rng: np.random.Generator) -> trimesh.Trimesh:
    L, W, T = _flat_sizes(rng)
    style = rng.choice(["lidded", "tin", "carton"])
    if style == "carton":
        return S.rounded_box([L, W, T], U(rng, 0.0005, 0.0015), subdivisions=1)
    lid_h = T * U(rng, 0.3, 0.6)
    step = U(rng, 0.0015, 0.004)
    if style == "tin":
        corner = U(rng, 0.008, 0.03)
        base = S.rounded_slab(W - 2 * step, L - 2 * step, T - lid_h + 0.002, corner - step, 0.001, sections=8)
        lid = S.rounded_slab(W, L, lid_h, corner, U(rng, 0.001, 0.45 * lid_h), sections=8)
        base.apply_transform(S.rotation([0, 0, 1], np.pi / 2))
        lid.apply_transform(S.rotation([0, 0, 1], np.pi / 2))
    else:
        base = S.rounded_box([L - 2 * step, W - 2 * step, T - lid_h + 0.002], 0.0008, subdivisions=1)
        lid = S.rounded_box([L, W, lid_h], U(rng, 0.0005, 0.002), subdivisions=1)
    base.apply_translation([0.0, 0.0, (T - lid_h + 0.002) / 2])
    lid.apply_translation([0.0, 0.0, T - lid_h / 2])
    return S.union(base, lid)


@register("bigbox", (0.2, 0.35), 0.1, "large box for a one-hand edge or corner grip: taped shipping carton or shoe box with lid")
def bigbox(rng: np.random.Generator) -> trimesh.Trimesh:
    a = U(rng, 0.2, 0.35)
    b = U(rng, 0.15, a)
    c = U(rng, 0.1, b)
    if rng.random() < 0.6:  # shipping carton: seam between the top flaps, tape over it
        ext = np.array([a, b, c])
        box = S.rounded_box(ext, U(rng, 0.002, 0.006), subdivisions=1)
        seam = S.hull(np.array([[x, y, z] for x in (-a, a) for y in (-0.0015, 0.0015) for z in (c / 2 - 0.002, c)]))
        box = S.difference(box, seam)
        tw = U(rng, 0.04, 0.06)
        tape = S.hull(np.array([[x, y, z] for x in (-a / 2 + 0.02, a / 2 - 0.02) for y in (-tw / 2, tw / 2)
                                for z in (c / 2 - 0.0025, c / 2 + 0.0006)]))
        return S.union(box, tape)
    lid_h = U(rng, 0.02, 0.045)
    step = U(rng, 0.002, 0.004)
    base = S.rounded_box([a - 2 * step, b - 2 * step, c - lid_h + 0.003], 0.0015, subdivisions=1)
    base.apply_translation([0.0, 0.0, -lid_h / 2 + 0.0015])
    lid = S.rounded_box([a, b, lid_h], U(rng, 0.001, 0.004), subdivisions=1)
    lid.apply_translation([0.0, 0.0, c / 2 - lid_h / 2])
    return S.union(base, lid)
