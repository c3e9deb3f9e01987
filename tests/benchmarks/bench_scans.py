"""Meshes as scanners give them: what default `generate` gives on scan-like copies of
objects, against the same objects clean.

A scan-like copy of a mesh (`scan_like`): subdivided until its median edge is at most
`--edge-mm` (default 1 mm; scanned and reconstructed meshes have sub-millimetre to few-
millimetre faces), every vertex moved by Gaussian noise of `--noise-mm` (default 0.15 mm per
axis), 1 % of its faces dropped (holes), turned by a seeded random rotation, moved 0.3 m off
the origin and written in millimetres; the clean copy gets the same rotation, offset and units.
Objects: the three example meshes and the first test and ood benchmark objects (`--objects
K` of each split, `metrics --benchmark`'s). Two regions an object (the benchmark's farthest-point anchors of the clean
copy's resampled cloud; the scan's centre is the same point), `-n N` grasps each, measured
with the full metrics on the mesh given (grip test and force closure, no GD simulation).
Prints per object the grasps that passed the screen, clean and scan-like, then over all: grip
success, force closure, CR, strict region contact (%), IV (cm^3).

    python tests/benchmarks/bench_scans.py [-n 20] [--objects 3] [--edge-mm 1] [--noise-mm 0.15]
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def turn(seed: int) -> np.ndarray:
    """A seeded rigid motion (4, 4): a uniform rotation, then 0.3 m along a random direction."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    t = np.eye(4)
    t[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    d = rng.normal(size=3)
    t[:3, 3] = 0.3 * d / np.linalg.norm(d)
    return t


def scan_like(vertices: np.ndarray, faces: np.ndarray, seed: int, edge_m: float, noise_m: float):
    """(V, 3) metres, (F, 3) -> the scan-like copy's vertices and faces (before the motion)."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    while np.median(mesh.edges_unique_length) > edge_m and len(mesh.faces) < 1_000_000:
        mesh = mesh.subdivide()
    rng = np.random.default_rng(seed)
    v = mesh.vertices + rng.normal(0.0, noise_m, mesh.vertices.shape)
    f = mesh.faces[rng.random(len(mesh.faces)) >= 0.01]
    return v, f


def objects(count: int) -> dict:
    """name -> (vertices (V, 3) metres, faces): the example meshes, then `count` test and
    `count` ood library objects (their closed solids)."""
    import trimesh

    from regiongrasp_cli.experiments.benchmark_generate import split_objects
    from regiongrasp_cli.objects.library import load_mesh

    out = {}
    for name in ("mug", "bottle", "box"):
        m = trimesh.load(EXAMPLES / f"{name}.obj", force="mesh")
        out[name] = (np.asarray(m.vertices), np.asarray(m.faces))
    for split in ("test", "ood"):
        for oid in split_objects(split, count):
            m = load_mesh(oid)
            out[oid] = (np.asarray(m.vertices), np.asarray(m.faces))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=20)
    ap.add_argument("--objects", type=int, default=3, help="test and ood library objects, each")
    ap.add_argument("--edge-mm", type=float, default=1.0)
    ap.add_argument("--noise-mm", type=float, default=0.15)
    ap.add_argument("--weights", default=None)
    args = ap.parse_args()

    import regiongrasp_cli as rg
    from regiongrasp_cli.experiments.benchmark_generate import region_anchors
    from regiongrasp_cli.mesh.load import mesh_from_arrays
    from regiongrasp_cli.points.prepare import prepare_object

    from bench_hold import add_measured, holding_values, print_holding_table

    model = rg.load_model(args.weights, threads=1)
    kinds = ("clean", "scan-like")
    values = {n: holding_values() for n in kinds}
    print("| object | faces clean / scan-like | passed the screen, clean | scan-like |")
    print("|---|---|---|---|")
    for i, (name, (v, f)) in enumerate(objects(args.objects).items()):
        motion = turn(i)
        meshes = {"clean": (v, f), "scan-like": scan_like(v, f, i, args.edge_mm / 1000, args.noise_mm / 1000)}
        points = prepare_object(mesh_from_arrays(v, f)).sample.points
        passed = {n: 0 for n in kinds}
        for j, anchor in enumerate(region_anchors(points, 2)):
            centre_mm = 1000 * (motion[:3, :3] @ points[anchor] + motion[:3, 3])
            for kind, (mv, mf) in meshes.items():
                mm = 1000 * (mv @ motion[:3, :3].T + motion[:3, 3])
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = model.generate((mm, mf), center=tuple(centre_mm), n=args.n, seed=j, units="mm", metrics="none")
                passed[kind] += r.grasp_set.meta["screen"]["kept_passing"]
                add_measured(values[kind], r)
        print(f"| {name} | {len(f)} / {len(meshes['scan-like'][1])} | {passed['clean']} of {2 * args.n} | "
              f"{passed['scan-like']} of {2 * args.n} |", flush=True)
    print_holding_table(values)


if __name__ == "__main__":
    main()
