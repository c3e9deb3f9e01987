"""Resource bounds (issues 9, 22): peak memory and time of `region` and `generate` on meshes
of 1 and 2 million faces, and of `generate -n 100` vs `-n 1000`; with --formats, generate on
the 2,000,000-face closed sphere in every mesh format read (PLY, OBJ, binary STL, GLB), then
`metrics` (the full report) and `render` on that run folder (bounds asked: 30 s / 2 GB for
generate, 60 s / 2 GB for metrics and render).

Each figure is one fresh subprocess measured by /usr/bin/time -v (maximum resident set size,
elapsed wall clock); the script prints the median of --runs runs. The bound asked for is
2 GB and 30 s for the 2M-face mesh (resample + generate).

    PYTHONPATH=src python tests/benchmarks/bench_bounds.py [--runs 3] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MUG = ROOT / "examples" / "mug.obj"


def big_sphere(path: Path, faces: int) -> Path:
    """A closed UV sphere of radius 5 cm with 2 n (m - 1) triangles (n = m - 1 = sqrt(faces / 2)),
    binary PLY: `faces` exactly when it is twice a square (2 M: n = 1000, m = 1001).

    m latitude steps, n points a ring on the m - 1 inner rings, a fan of n triangles at each
    pole; the poles are single vertices, so the surface is watertight (Euler number 2)."""
    import trimesh

    n = max(3, int(round(np.sqrt(faces / 2))))
    m = n + 1
    theta = np.pi * np.arange(1, m) / m  # (m - 1,) inner rings
    phi = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.outer(np.sin(theta), np.cos(phi)), np.outer(np.sin(theta), np.sin(phi)),
                     np.repeat(np.cos(theta)[:, None], n, axis=1)], axis=-1).reshape(-1, 3)
    vertices = 0.05 * np.concatenate([[[0, 0, 1]], ring, [[0, 0, -1]]])
    north, south = 0, len(vertices) - 1
    idx = 1 + np.arange((m - 1) * n).reshape(m - 1, n)  # (rings, n)
    nxt = np.roll(idx, -1, axis=1)
    top = np.stack([np.full(n, north), idx[0], nxt[0]], axis=1)
    a, b, c, d = idx[:-1], nxt[:-1], idx[1:], nxt[1:]
    band = np.concatenate([np.stack([a, c, b], -1), np.stack([b, c, d], -1)], axis=1).reshape(-1, 3)
    bottom = np.stack([np.full(n, south), nxt[-1], idx[-1]], axis=1)
    mesh = trimesh.Trimesh(vertices, np.concatenate([top, band, bottom]), process=False)
    mesh.export(path)
    return path


def measure(argv: list[str], cwd: Path) -> tuple[float, float, int, float]:
    """(wall seconds, peak RSS MiB, exit code, CPU seconds) of `regiongrasp argv` in a fresh
    process. The user cache is the work folder's own (cwd/cache), so the first `metrics` run
    builds the object's caches (convex parts, occupancy grid) as a user's first run does."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "REGIONGRASP_CACHE": str(cwd / "cache")}
    cmd = ["/usr/bin/time", "-v", sys.executable, "-m", "regiongrasp_cli", *argv]
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr).group(1))
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (?:(\d+):)?(\d+):([\d.]+)", done.stderr)
    seconds = int(wall.group(1) or 0) * 3600 + int(wall.group(2)) * 60 + float(wall.group(3))
    cpu = sum(float(re.search(rf"{k} time \(seconds\): ([\d.]+)", done.stderr).group(1)) for k in ("User", "System"))
    if done.returncode:
        print("   failed:", [l for l in done.stderr.splitlines() if l.startswith("error")][:1])
    return seconds, rss_kb / 1024, done.returncode, cpu


def row(name: str, argv_for, runs: int, cwd: Path) -> None:
    got = [measure(argv_for(i), cwd) for i in range(runs)]
    wall = statistics.median(g[0] for g in got)
    rss = statistics.median(g[1] for g in got)
    codes = sorted({g[2] for g in got})
    cpu = statistics.median(g[3] for g in got)
    print(f"{name:<44} {wall:8.1f} s {rss:9.0f} MiB {cpu:8.1f} s CPU   exit {codes}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None, help="work folder to keep (default: a temporary one)")
    ap.add_argument("--skip-big", action="store_true", help="only the -n 100 / 1000 rows")
    ap.add_argument("--formats", action="store_true", help="only the 2M-face rows per format, metrics and render")
    args = ap.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="bench-bounds-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"{'case':<44} {'wall':>10} {'peak RSS':>13} {'user+sys':>14}   (median of {args.runs}; /usr/bin/time -v)")
    base = ["--center", "0.05,0,0"]
    if args.formats:
        return formats(work, base, args.runs)
    if not args.skip_big:
        for faces in (1_000_000, 2_000_000):
            mesh = work / f"sphere-{faces // 1000}k.ply"
            if not mesh.exists():
                big_sphere(mesh, faces)
            tag = f"{faces / 1e6:.0f}M faces"
            row(f"region, {tag}", lambda i: ["region", str(mesh), *base, "--out", f"r{i}.ply", "--overwrite"],
                args.runs, work)
            row(f"generate -n 20 --no-metrics, {tag}",
                lambda i: ["generate", str(mesh), *base, "-n", "20", "--no-metrics", "--out", f"g{faces}-{i}",
                           "--overwrite"], args.runs, work)
    mug = ["generate", str(MUG), "--center", "0,-0.04,0.045", "--no-metrics", "--overwrite"]
    row("generate -n 1 --no-metrics, mug", lambda i: [*mug, "-n", "1", "--out", f"n1-{i}"], args.runs, work)
    row("generate -n 100 --no-metrics, mug", lambda i: [*mug, "-n", "100", "--out", f"n100-{i}"], args.runs, work)
    row("generate -n 1000 --no-metrics, mug", lambda i: [*mug, "-n", "1000", "--out", f"n1000-{i}"], args.runs, work)


def formats(work: Path, base: list[str], runs: int) -> None:
    import trimesh

    ply = work / "sphere-2000k.ply"
    if not ply.exists():
        big_sphere(ply, 2_000_000)
    mesh = trimesh.load(ply, force="mesh", process=False)
    print(f"mesh: closed UV sphere, {len(mesh.faces)} faces, {len(mesh.vertices)} vertices", flush=True)
    for ext in ("ply", "obj", "stl", "glb"):
        path = work / f"sphere-2000k.{ext}"
        if not path.exists():
            mesh.export(path)
        out = f"fmt-{ext}"
        row(f"generate -n 20 --no-metrics, 2M faces {ext.upper()}",
            lambda i: ["generate", str(path), *base, "-n", "20", "--no-metrics", "--out", out, "--overwrite"], runs, work)
    # Every format gives the same object.obj (an STL's corners welded), so one folder stands
    # for all: the first metrics run builds the object caches, the second finds them.
    row("metrics (full report), 2M-face run folder", lambda i: ["metrics", "fmt-ply"], runs, work)
    row("metrics again (object caches built)", lambda i: ["metrics", "fmt-ply"], 1, work)
    row("render, 2M-face run folder", lambda i: ["render", "fmt-ply"], runs, work)


if __name__ == "__main__":
    main()
