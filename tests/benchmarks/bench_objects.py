"""Benchmark the object library: geometry cache build per object, SDF queries per second.

    PYTHONPATH=src python tests/benchmarks/bench_objects.py [--repeats 5]

Prints medians. Builds go into a fresh temporary cache folder (nothing in the user cache).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--threads", type=int, default=1, help="torch threads for the SDF queries (a shared machine is noisy with more)")
    args = parser.parse_args()
    os.environ["REGIONGRASP_CACHE"] = tempfile.mkdtemp(prefix="regiongrasp-bench-")

    import torch

    from regiongrasp_cli.objects import cache
    from regiongrasp_cli.objects.convex import convex_parts
    from regiongrasp_cli.objects.families import FAMILIES
    from regiongrasp_cli.objects.library import load_mesh
    from regiongrasp_cli.objects.sdf import build_sdf_values, query_sdf, query_sdf_reference
    from regiongrasp_cli.points.sample import sample_surface

    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads")
    ids = [f"{name}-0001" for name in FAMILIES] + ["pb-random-0001", "pb-random-0002", "pb-domino-0000"]
    builds, parts_t, sdf_t, sample_t = [], [], [], []
    for oid in ids:
        mesh = load_mesh(oid)
        t = time.perf_counter()
        cache.ensure_geometry(mesh, oid)
        builds.append(time.perf_counter() - t)
        if oid.startswith("pb-"):
            continue
        t = time.perf_counter()
        sample_surface(mesh, 2048, seed=0)
        sample_t.append(time.perf_counter() - t)
        t = time.perf_counter()
        build_sdf_values(mesh, spacing=cache.SDF_SPACING)
        sdf_t.append(time.perf_counter() - t)
        t = time.perf_counter()
        convex_parts(mesh)
        parts_t.append(time.perf_counter() - t)
    slowest = ids[max(range(len(builds)), key=builds.__getitem__)]
    print(f"cache build per object: median {statistics.median(builds):.2f} s, max {max(builds):.2f} s ({slowest}) over "
          f"{len(builds)} objects (one per procedural family + 3 pybullet_data)")
    print(f"  of which (procedural, recomputed alone): sample {statistics.median(sample_t):.3f} s, "
          f"sdf grid {statistics.median(sdf_t):.3f} s, convex parts {statistics.median(parts_t):.3f} s")
    t = time.perf_counter()
    cache.ensure_geometry(load_mesh("pb-mug-0000"), "pb-mug-0000")
    print(f"pb-mug-0000 (repaired by remeshing): {time.perf_counter() - t:.2f} s")

    geo = cache.object_geometry("mug-0001")
    gen = torch.Generator().manual_seed(0)
    lo, hi = geo.sdf.origin, geo.sdf.upper
    query_sdf(geo.sdf, torch.zeros(10, 3))  # warm-up
    torch.set_num_threads(args.threads)
    print(f"sdf queries on {args.threads} thread(s), grid {tuple(geo.sdf.values.shape)}")
    for fn in (query_sdf, query_sdf_reference):
        for dtype, grad in ((torch.float32, False), (torch.float32, True), (torch.float64, False)):
            rates = []
            for _ in range(args.repeats):
                pts = (lo + (hi - lo) * torch.rand(args.points, 3, generator=gen)).to(dtype)
                pts.requires_grad_(grad)
                t = time.perf_counter()
                d = fn(geo.sdf, pts)
                if grad:
                    d.sum().backward()
                rates.append(args.points / (time.perf_counter() - t))
            label = f"{str(dtype).replace('torch.', '')}{' + backward' if grad else ''}"
            print(f"{fn.__name__} {args.points} points, {label}: median {statistics.median(rates) / 1e6:.1f} M points/s")


if __name__ == "__main__":
    main()
