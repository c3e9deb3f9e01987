"""Benchmark: resampling 2048 points (area-weighted oversampling + FPS) from a ~100k-face mesh.

Prints medians of several runs, and the ratio to plain area-weighted random sampling of the
same 2048 points measured in the same run (the machines are shared and noisy).
Target (issue 2): under 0.5 s.

    python tests/benchmarks/bench_resample.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import trimesh

from regiongrasp_cli.points.prepare import group_points
from regiongrasp_cli.points.sample import sample_surface


def _median_time(fn, repeats: int = 7) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    mesh = trimesh.creation.icosphere(subdivisions=6, radius=0.05)  # 81 920 faces
    # Add 20 000 more faces by merging a second, smaller body: ~100k faces, two parts.
    extra = trimesh.creation.uv_sphere(radius=0.02, count=[100, 100]).apply_translation((0.08, 0, 0))
    mesh = trimesh.util.concatenate([mesh, extra])
    mesh = trimesh.Trimesh(mesh.vertices * (1 + 0.05 * np.sin(mesh.vertices * 60)), mesh.faces)
    print(f"mesh: {len(mesh.faces)} faces")
    _ = mesh.area_faces  # trimesh caches areas; time them inside the first run anyway

    def fresh():
        return trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)

    baseline = _median_time(lambda: trimesh.sample.sample_surface(fresh(), 2048, seed=0))
    ours = _median_time(lambda: sample_surface(fresh(), 2048, seed=0))
    sample = sample_surface(fresh(), 2048, seed=0)
    patches = _median_time(lambda: group_points(sample.points, 128, 32))
    print(f"random area-weighted 2048 points (baseline): {baseline * 1000:.1f} ms")
    print(f"resample 2048 (8x oversample + FPS):         {ours * 1000:.1f} ms  ({ours / baseline:.1f}x baseline)")
    print(f"FPS + kNN patches 128 x 32 on 2048 points:  {patches * 1000:.1f} ms")
    print(f"target < 500 ms: {'met' if ours < 0.5 else 'MISSED'}")


if __name__ == "__main__":
    main()
