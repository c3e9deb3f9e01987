"""Benchmark: time per grasp of the full metric set (issue 7 target: <= 0.25 s a grasp,
simulation included, with the object's convex parts and occupancy grid cached).

Grasps: the bundled open hand in its rest, pinch and fist poses, its thumb-pulp centre put on
a random surface point of each example object, 3 mm out, on the surface or 3 mm in. Two
sets: "touching" (of 16 seeded random rotations, the one with the fewest hand vertices
inside the object: grasp-like, little penetration) and "random" (one random rotation: often
the palm deep inside the object, the slow worst case).
Per-object set-up (convex parts, the IV occupancy grid) is timed separately: it is paid once
per object. Convex parts come from `regiongrasp_cli.objects.convex` (V-HACD, at most 64
vertices a part; the metrics command reads them from the objects package's disk cache).

Prints, per object and over all grasps: the median seconds of the whole set (CR, contact,
IV, ObMan simulation), of each part, and of the strict six-direction simulation.

    PYTHONPATH=src python tests/benchmarks/bench_metrics.py [--grasps 12]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import trimesh
from scipy.spatial.transform import Rotation

from regiongrasp_cli.hand import HandModel, load_hand
from regiongrasp_cli.metrics import ObjectGeometry
from regiongrasp_cli.metrics.grasp import evaluate_grasp
from regiongrasp_cli.physics import get_simulator
from regiongrasp_cli.physics.simulate import import_pybullet

ROOT = Path(__file__).resolve().parents[2]
OBJECTS = ("mug", "bottle", "box")


def convex_parts(mesh: trimesh.Trimesh) -> tuple[list, str]:
    try:
        from regiongrasp_cli.objects.convex import convex_parts as parts_of

        return parts_of(mesh, max_hull_vertices=64), "objects.convex"
    except ImportError:  # an install without the objects package: pybullet's own V-HACD
        pass
    p = import_pybullet()
    with tempfile.TemporaryDirectory() as tmp:
        src, dst, log = (os.path.join(tmp, n) for n in ("in.obj", "out.obj", "log.txt"))
        mesh.export(src)
        p.vhacd(src, dst, log, maxNumVerticesPerCH=64)
        text = Path(dst).read_text()
    # One `o` block per part; vertex indices are global to the file (trimesh would merge them).
    parts, verts = [], []
    for block in text.split("\no ")[0:]:
        pv = [list(map(float, ln.split()[1:4])) for ln in block.splitlines() if ln.startswith("v ")]
        verts.extend(pv)
        if len(pv) >= 4:
            parts.append(trimesh.Trimesh(np.array(pv)).convex_hull)
    return parts, "pybullet vhacd"


def posed(model: HandModel, asset) -> list[np.ndarray]:
    out = []
    for name in ("rest", "pinch", "fist"):
        pose = torch.as_tensor(asset.poses[name], dtype=torch.float32)[None]
        with torch.no_grad():
            out.append(model(global_orient=torch.zeros(1, 3), hand_pose=pose[:, 3:]).vertices[0].double().numpy())
    return out


def place(template: np.ndarray, pulp: np.ndarray, point, normal, offset: float, mesh, rng, tries: int) -> np.ndarray:
    """The template rotated (best of `tries` random rotations by vertices inside) with its pulp at point."""
    from regiongrasp_cli.geometry.distance import signed_distance

    best = None
    for rot in Rotation.random(tries, random_state=int(rng.integers(1 << 31))):
        v = rot.apply(template - template[pulp].mean(0)) + point + normal * offset
        inside = int((signed_distance(v[::8], mesh.vertices, mesh.faces) < 0).sum()) if tries > 1 else 0
        if best is None or inside < best[0]:
            best = (inside, v)
    return best[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grasps", type=int, default=12, help="grasps per object")
    ap.add_argument("--strict", type=int, default=3, help="grasps per object also given the strict test")
    ap.add_argument("--set", choices=("touching", "random"), default="touching")
    args = ap.parse_args()
    asset = load_hand("open")
    model = HandModel(asset)
    faces, sealed = model.faces.numpy(), model.sealed_faces.numpy()
    sets = {k: np.asarray(v, dtype=np.int64) for k, v in asset.vertex_sets.items()}
    pulp = sets["thumb_pulp"]
    sim = get_simulator()
    totals, parts_all, strict_all, cpu = [], {}, [], []
    print(f"grasp set: {args.set}")
    templates = posed(model, asset)
    print(f"{'object':8} {'faces':>6} {'setup s':>8} {'parts':>5}  median s/grasp: {'total':>6} "
          f"{'cr':>6} {'contact':>7} {'iv':>6} {'sim':>6} | {'strict':>6}  median IV cm3, GD cm")
    for name in OBJECTS:
        mesh = trimesh.load(ROOT / "examples" / f"{name}.obj", force="mesh")
        rng = np.random.default_rng(1)
        pts, fid = trimesh.sample.sample_surface(mesh, 2048, seed=0)
        normals = mesh.face_normals[fid]
        t0 = time.perf_counter()
        parts, source = convex_parts(mesh)
        t_parts = time.perf_counter() - t0
        t0 = time.perf_counter()
        anchor = int(rng.integers(len(pts)))
        region = np.argsort(np.linalg.norm(pts - pts[anchor], axis=1))[:256]
        obj = ObjectGeometry.build(mesh.vertices, mesh.faces, pts, region)
        obj.occupancy()
        t_occ = time.perf_counter() - t0
        sim.object_shape(name, parts)
        rows = []
        for i in range(args.grasps):
            k = int(rng.integers(len(pts)))
            offset = (0.003, 0.0, -0.003)[i % 3]
            v = place(templates[(i // 3) % 3], pulp, pts[k], normals[k], offset, mesh, rng,
                      16 if args.set == "touching" else 1)
            c0 = time.process_time()
            g = evaluate_grasp(v, faces, sealed, sets, obj, simulator=sim, parts=parts, object_key=name,
                               strict=False)
            cpu.append(time.process_time() - c0)
            if i < args.strict:  # the strict test on its own, timed apart
                g_strict = evaluate_grasp(v, faces, sealed, sets, obj, simulator=sim, parts=parts,
                                          object_key=name, strict=True)
                g.timings["strict_sim"] = g_strict.timings["strict_sim"]
            rows.append(g)
        full = [sum(t for key, t in g.timings.items() if key != "strict_sim") for g in rows]
        totals += full
        med = {key: statistics.median(g.timings[key] for g in rows) for key in ("cr", "contact", "iv", "sim")}
        for key, value in med.items():
            parts_all.setdefault(key, []).extend(g.timings[key] for g in rows)
        strict = [g.timings["strict_sim"] for g in rows if "strict_sim" in g.timings]
        strict_all += strict
        print(f"{name:8} {len(mesh.faces):6d} {t_parts + t_occ:8.2f} {len(parts):5d}  {'':15} "
              f"{statistics.median(full):6.3f} {med['cr']:6.4f} {med['contact']:7.4f} {med['iv']:6.3f} "
              f"{med['sim']:6.3f} | {statistics.median(strict) if strict else float('nan'):6.3f}  "
              f"{statistics.median(g.iv_cm3 for g in rows):.2f}, {statistics.median(g.gd_cm for g in rows):.2f}"
              f"   (parts {t_parts:.2f} s by {source}, occupancy {t_occ:.2f} s)")
    print(f"all      median s/grasp: full set {statistics.median(totals):.3f} "
          + " ".join(f"{k} {statistics.median(v):.4f}" for k, v in parts_all.items())
          + f" | strict {statistics.median(strict_all):.3f}  ({len(totals)} grasps, target <= 0.25 s)")
    print(f"all      median CPU seconds of the full set (process time, less sensitive to a shared "
          f"machine's load): {statistics.median(cpu):.3f}; load average now {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
