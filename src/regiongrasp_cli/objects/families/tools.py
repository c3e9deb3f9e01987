"""Hand tools with a handle and a head, lying flat with the handle along x: hammer,
screwdriver, wrench, brush."""

from __future__ import annotations

import numpy as np
import trimesh

from regiongrasp_cli.objects import _shapes as S
from regiongrasp_cli.objects.families._base import register, uniform as U


def _flutes(mesh: trimesh.Trimesh, z0: float, z1: float, count: int, depth: float) -> trimesh.Trimesh:
    """Grooves along a z-axis solid of revolution between z0 and z1 (a radial map: stays closed)."""
    v = mesh.vertices.copy()
    theta = np.arctan2(v[:, 1], v[:, 0])
    z = v[:, 2]
    ramp = np.clip(np.minimum(z - z0, z1 - z) / max(1e-9, 0.08 * (z1 - z0)), 0.0, 1.0)
    v[:, :2] *= (1.0 - depth * ramp * (0.5 + 0.5 * np.cos(count * theta)) ** 4)[:, None]
    return S._oriented(trimesh.Trimesh(v, mesh.faces))


def _handle(length: float, width: float, thickness: float, rng: np.random.Generator) -> trimesh.Trimesh:
    """Oval grip along +x from x = 0 to `length`: end knob, waist, swell towards the head."""
    rows = [(0.0, 0.0, 0.0), (0.85, 0.0, 0.3), (1.0, 0.03 * length, 0.2), (U(rng, 0.95, 1.05), 0.3 * length, 0.3),
            (U(rng, 0.78, 0.88), 0.62 * length, 0.3), (U(rng, 0.9, 1.0), 0.93 * length, 0.1), (0.9, length, 0.0), (0.0, length, 0.0)]
    arr = np.asarray(rows)
    mesh = S.revolve(S.fillet(arr[:, :2], arr[:, 2] * 0.02, steps=3), sections=28)  # unit radius, scaled below
    mesh.vertices[:, :2] *= [thickness / 2, width / 2]  # x (becomes -z) is the thin side
    return S.along_x(mesh)


@register("hammer", (0.25, 0.35), 0.018, "hammer lying flat: oval wooden-style handle, claw or ball-peen steel head")
def hammer(rng: np.random.Generator) -> trimesh.Trimesh:
    L = U(rng, 0.25, 0.34)
    head_len = U(rng, 0.10, 0.135)  # along y
    head_d = U(rng, 0.022, 0.03)  # along the handle (x)
    head_t = U(rng, 0.019, 0.027)  # across (z)
    handle = _handle(L, U(rng, 0.026, 0.034), min(U(rng, 0.017, 0.023), head_t * 0.95), rng)
    xc = L - head_d / 2
    eye_w = U(rng, 0.032, 0.042)
    block = S.rounded_box([head_d, eye_w, head_t], U(rng, 0.002, 0.004), subdivisions=1)
    block.apply_translation([xc, 0.0, 0.0])
    # striking face on -y: round boss with a chamfered face
    rf = head_t / 2 * U(rng, 1.0, 1.12)
    face_len = head_len * U(rng, 0.3, 0.4)
    prof = S.profile([(0.0, 0.0, 0.0), (rf * 0.82, 0.0, 0.0), (rf, 0.004, 0.001), (rf * 0.85, face_len * 0.6, 0.004),
                     (rf * 0.8, face_len, 0.0), (0.0, face_len, 0.0)])
    face = S.revolve(prof, sections=32)
    face.apply_transform(S.rotation([1, 0, 0], np.pi / 2))  # +z -> -y
    face.apply_translation([xc, -eye_w / 2 + 0.003, 0.0])
    parts = [handle, block, face]
    back = head_len - face_len - eye_w * 0.55
    if rng.random() < 0.6:  # claw: two prongs curving back towards the handle
        bend = U(rng, 0.5, 1.1)
        s = np.linspace(0.0, 1.0, 18)
        radius = back * 1.3 / bend
        ang = s * bend
        path = np.column_stack([xc - radius * (1 - np.cos(ang)), eye_w * 0.25 + radius * np.sin(ang), np.zeros_like(s)])
        taper = 1.0 - 0.75 * s[1:-1] ** 1.3
        claw = S.sweep(path, S.ellipse_rings(head_d * 0.5 * taper, head_t * 0.5 * (1 - 0.2 * s[1:-1]), 16, power=4.0))
        gap = U(rng, 0.003, 0.005)
        y0 = eye_w / 2 + 0.006
        slot = S.hull(np.array([[x, y, z] for x in (xc - 0.2, xc + 0.2) for y, h in ((y0, 0.0003), (y0 + 0.2, gap * 2.5))
                                for z in (-h, h)]))
        parts.append(S.difference(claw, slot))
    else:  # ball peen on a neck
        rb = head_t / 2 * U(rng, 0.85, 1.0)
        neck = S.hull(np.concatenate([S.sphere_points([xc, eye_w * 0.3, 0.0], head_t * 0.42),
                                      S.sphere_points([xc, eye_w * 0.3 + back - rb, 0.0], rb * 0.6)]))
        ball = trimesh.creation.icosphere(subdivisions=2, radius=rb)
        ball.apply_translation([xc, eye_w * 0.3 + back - rb, 0.0])
        parts += [neck, S._oriented(ball)]
    return S.union(*parts)


@register("screwdriver", (0.15, 0.25), 0.022, "screwdriver lying flat: fluted handle, steel shaft, flat or Phillips tip")
def screwdriver(rng: np.random.Generator) -> trimesh.Trimesh:
    L = U(rng, 0.155, 0.245)
    Lh = L * U(rng, 0.4, 0.55)
    Rh = U(rng, 0.012, 0.019)
    rs = U(rng, 0.0022, 0.004)
    tip = U(rng, 0.008, 0.014)
    phillips = rng.random() < 0.45
    rows = [(0.0, 0.0, 0.0), (Rh * U(rng, 0.8, 0.9), 0.0, Rh * 0.2), (Rh, Lh * 0.12, Rh * 0.3), (Rh * U(rng, 0.9, 1.0), Lh * 0.75, Rh * 0.3),
            (Rh * U(rng, 0.55, 0.7), Lh, Rh * 0.2), (Rh * 0.45, Lh, 0.0), (rs * 1.6, Lh + 0.01, 0.002), (rs, Lh + 0.016, 0.001),
            (rs, L - tip, 0.0)]
    rows += [(rs * 0.35, L - 0.0015, 0.0), (0.0, L, 0.0)] if phillips else [(rs * 1.05, L - tip * 0.4, 0.0), (rs * 0.95, L, 0.0), (0.0, L, 0.0)]
    mesh = S.revolve(S.profile(rows), sections=48)
    mesh = _flutes(mesh, Lh * 0.08, Lh * 0.8, int(rng.choice([6, 8])), U(rng, 0.05, 0.12))
    if not phillips:  # flatten the blade: thin in x, wider in y towards the tip
        v = mesh.vertices.copy()
        w = np.clip((v[:, 2] - (L - tip)) / tip, 0.0, 1.0)
        v[:, 0] *= 1.0 - 0.7 * w
        v[:, 1] *= 1.0 + 0.25 * w
        mesh = S._oriented(trimesh.Trimesh(v, mesh.faces))
    return S.along_x(mesh)


def _disc(x: float, radius: float, thickness: float, chamfer: float, sections: int = 40) -> trimesh.Trimesh:
    c = min(chamfer, 0.3 * thickness)
    prof = np.array([[0.0, 0.0], [radius - c, 0.0], [radius, c], [radius, thickness - c], [radius - c, thickness], [0.0, thickness]])
    mesh = S.revolve(prof, sections=sections)
    mesh.apply_translation([x, 0.0, -thickness / 2])
    return mesh


def _prism(x: float, radius: float, height: float, sides: int, turn: float = 0.0) -> trimesh.Trimesh:
    ang = turn + np.arange(sides) * 2 * np.pi / sides
    ring = np.column_stack([x + radius * np.cos(ang), radius * np.sin(ang)])
    return S.hull(np.concatenate([np.column_stack([ring, np.full(sides, z)]) for z in (-height / 2, height / 2)]))


def _open_end(x: float, size: float, T: float, c: float, facing: float, rng: np.random.Generator) -> trimesh.Trimesh:
    """Open jaw head centred at x; the jaw opens towards `facing` (radians in the x-y plane)."""
    R = size * U(rng, 1.0, 1.15)
    head = _disc(x, R, T, c)
    d = np.array([np.cos(facing), np.sin(facing)])
    o = np.array([-d[1], d[0]])
    pts = [np.array([x, 0.0]) + sgn * o * size / 2 + d * t for sgn in (-1, 1) for t in (0.0, 2 * R)]
    slot = S.hull(np.concatenate([np.column_stack([np.array(pts), np.full(4, z)]) for z in (-T, T)]))
    bottom = S.cylinder_z(size / 2, 2 * T, center=(x, 0.0, 0.0), sections=24)
    return S.difference(head, slot, bottom)


@register("wrench", (0.15, 0.25), 0.0038, "combination or double open-end spanner lying flat: jaws, 12-point ring, tapered shaft")
def wrench(rng: np.random.Generator) -> trimesh.Trimesh:
    L = U(rng, 0.155, 0.245)
    T = U(rng, 0.004, 0.008)
    c = T * 0.2
    size = L * U(rng, 0.055, 0.08)  # jaw opening (spanner size)
    Rj = size * 1.08
    parts = [_open_end(0.0, size, T, c, np.pi + np.radians(U(rng, 12, 18)), rng)]
    if rng.random() < 0.7:  # combination: ring at the far end
        Rr = size * U(rng, 0.85, 1.0)
        x1 = L - Rj - Rr
        ring = _disc(x1, Rr, T * U(rng, 1.0, 1.3), c)
        hole = S.union(_prism(x1, size * 0.5 / np.cos(np.pi / 6), 3 * T, 6), _prism(x1, size * 0.5 / np.cos(np.pi / 6), 3 * T, 6, np.pi / 6))
        parts.append(S.difference(ring, hole))
        w1, w0 = Rr * 0.9, Rj * 0.75
    else:  # a second, smaller jaw
        size2 = size * U(rng, 0.8, 0.92)
        Rr = size2 * 1.08
        x1 = L - Rj - Rr
        parts.append(_open_end(x1, size2, T, c, np.radians(U(rng, 12, 18)), rng))
        w1, w0 = Rr * 0.75, Rj * 0.75
    xa, xb = Rj * 0.6, x1 - Rr * 0.6
    ts = T * 0.85
    pts = []
    for x, w in ((xa, w0), (xa + 0.25 * (xb - xa), w0 * 0.62), (xb - 0.25 * (xb - xa), w1 * 0.62), (xb, w1)):
        for y in (-w / 2, w / 2):
            for z in (-ts / 2, ts / 2):
                pts.append((x, y, z))
    shaft = S.hull(np.array(pts[:8] + pts[4:12]))
    shaft2 = S.hull(np.array(pts[8:16] + pts[4:12]))
    return S.union(*parts, shaft, shaft2)


@register("brush", (0.15, 0.25), 0.009, "brush lying flat: flat paint brush (handle, ferrule, bristles) or round-headed dish brush")
def brush(rng: np.random.Generator) -> trimesh.Trimesh:
    L = U(rng, 0.155, 0.245)
    if rng.random() < 0.55:  # paint brush along +x: handle, ferrule, bristles
        Lb = L * U(rng, 0.2, 0.28)
        Lf = L * U(rng, 0.1, 0.14)
        Lh = L - Lb - Lf
        rh = U(rng, 0.0055, 0.0085)
        W = U(rng, 0.025, 0.06)
        tb = U(rng, 0.008, 0.013)
        rows = [(0.0, 0.0, 0.0), (rh * 0.7, 0.0, rh * 0.3), (rh * 0.85, Lh * 0.1, 0.02), (rh, Lh * 0.55, 0.03),
                (rh * 0.8, Lh, 0.0), (0.0, Lh, 0.0)]
        handle = S.along_x(S.revolve(S.profile(rows), sections=24))
        handle.vertices[:, 1] *= U(rng, 1.0, 1.4)
        x0 = Lh - 0.004

        def stadium(x: float, w: float, t: float, n: int = 8) -> np.ndarray:
            a = np.linspace(-np.pi / 2, np.pi / 2, n)
            half = np.column_stack([w / 2 - t / 2 + t / 2 * np.cos(a), t / 2 * np.sin(a)])
            ring = np.concatenate([half, half[::-1] * [-1, 1]])
            return np.column_stack([np.full(len(ring), x), ring])

        wide_f = W + 0.002
        ferrule = S.hull(np.concatenate([stadium(x0, 2 * rh * 0.9, 2 * rh * 0.9), stadium(x0 + Lf * 0.45, wide_f, tb + 0.002),
                                         stadium(x0 + Lf, wide_f, tb + 0.002)]))
        bristles = S.hull(np.concatenate([stadium(x0 + Lf - 0.002, W, tb), stadium(x0 + Lf + Lb * 0.7, W * 0.98, tb * 0.75),
                                          stadium(x0 + Lf + Lb, W * U(rng, 0.9, 0.98), tb * 0.3)]))
        return S.union(S._oriented(handle), ferrule, bristles)
    # dish brush: a solid of revolution; ridged bristle head at the far end
    Rc = U(rng, 0.02, 0.03)
    rh = U(rng, 0.006, 0.01)
    Lbr = U(rng, 0.015, 0.025)
    Lc = U(rng, 0.015, 0.025)
    Lh = L - Lbr - Lc
    rows = [(0.0, 0.0, 0.0), (rh, 0.0, rh * 0.8), (rh * U(rng, 0.9, 1.1), Lh * 0.6, 0.02), (rh * 0.9, Lh * 0.85, 0.01),
            (Rc, Lh + Lc * 0.5, 0.004), (Rc, Lh + Lc, 0.0), (Rc * 0.96, Lh + Lc, 0.0), (Rc * 0.96, L - 0.003, 0.003),
            (Rc * 0.7, L, 0.0), (0.0, L, 0.0)]
    mesh = S.revolve(S.profile(rows), sections=48)
    v = mesh.vertices.copy()
    z = v[:, 2]
    on = (z > Lh + Lc + 0.001) & (np.hypot(v[:, 0], v[:, 1]) > Rc * 0.8)
    theta = np.arctan2(v[:, 1], v[:, 0])
    v[on, :2] *= (1.0 - 0.04 * (0.5 + 0.5 * np.cos(24 * theta[on])))[:, None]
    return S.along_x(S._oriented(trimesh.Trimesh(v, mesh.faces)))
