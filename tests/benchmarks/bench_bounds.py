"""Resource bounds (issue 9): peak memory and time of `region` and `generate` on meshes of
1 and 2 million faces, and of `generate -n 100` vs `-n 1000`; with --formats, generate on the
2M-face sphere in every mesh format read (PLY, OBJ, binary STL, GLB), then `metrics` (the
full report) and `render` on that run folder (bounds asked: 30 s / 2 GB for generate,
60 s / 2 GB for metrics and render).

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
    """A UV sphere of radius 5 cm with about `faces` triangles, binary PLY."""
    import trimesh

    n = int(np.sqrt(faces / 2)) + 1
    mesh = trimesh.creation.uv_sphere(radius=0.05, count=[n, n])
    mesh.export(path)
    return path


def measure(argv: list[str], cwd: Path) -> tuple[float, float, int]:
    """(wall seconds, peak RSS MiB, exit code) of `regiongrasp argv` in a fresh process."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    cmd = ["/usr/bin/time", "-v", sys.executable, "-m", "regiongrasp_cli", *argv]
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr).group(1))
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (?:(\d+):)?(\d+):([\d.]+)", done.stderr)
    seconds = int(wall.group(1) or 0) * 3600 + int(wall.group(2)) * 60 + float(wall.group(3))
    if done.returncode:
        print("   failed:", [l for l in done.stderr.splitlines() if l.startswith("error")][:1])
    return seconds, rss_kb / 1024, done.returncode


def row(name: str, argv_for, runs: int, cwd: Path) -> None:
    got = [measure(argv_for(i), cwd) for i in range(runs)]
    wall = statistics.median(g[0] for g in got)
    rss = statistics.median(g[1] for g in got)
    codes = sorted({g[2] for g in got})
    print(f"{name:<44} {wall:8.1f} s {rss:9.0f} MiB   exit {codes}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None, help="work folder to keep (default: a temporary one)")
    ap.add_argument("--skip-big", action="store_true", help="only the -n 100 / 1000 rows")
    ap.add_argument("--formats", action="store_true", help="only the 2M-face rows per format, metrics and render")
    args = ap.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="bench-bounds-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"{'case':<44} {'wall':>10} {'peak RSS':>13}   (median of {args.runs}; /usr/bin/time -v)")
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
    for ext in ("ply", "obj", "stl", "glb"):
        path = work / f"sphere-2000k.{ext}"
        if not path.exists():
            mesh.export(path)
        out = f"fmt-{ext}"
        row(f"generate -n 20 --no-metrics, 2M faces {ext.upper()}",
            lambda i: ["generate", str(path), *base, "-n", "20", "--no-metrics", "--out", out, "--overwrite"], runs, work)
    row("metrics (full report), 2M-face run folder", lambda i: ["metrics", "fmt-ply"], runs, work)
    row("render, 2M-face run folder", lambda i: ["render", "fmt-ply"], runs, work)


if __name__ == "__main__":
    main()
