"""Benchmark: what `generate --refine` adds for 20 grasps on the mug (issue 10: at most 5 s
on this 2-core machine), medians of several runs with the baseline measured in the same run.

    python tests/benchmarks/bench_refine.py [--repeats 3] [--steps 40]

In-process: the SDF grid build (once per object) and the refinement of 20 grasps (first call
in the process, then the median of the following calls). Whole process: `generate -n 20
--no-metrics` with and without --refine, interleaved.

Measured 2026-12-13 (load average 12-16 from other jobs, 3 repeats): SDF grid 6.1 s; refine
first call 245 s (two other refinements running), then 46 s median; whole process 14.9 s
baseline, 58.7 s with --refine (+43.7 s). Earlier the same day at load ~9: 7.0 s a refine
call (second in the process) and 1.0 s for the SDF grid.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MUG = ROOT / "examples" / "mug.obj"
CENTRE = (0.0, -0.04, 0.045)


def in_process(repeats: int, steps: int) -> None:
    from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
    from regiongrasp_cli.grasps.refine import RefineConfig, object_scene, refine_grasps
    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.synth.hand import SynthHand

    sampler = GraspSampler.load(device="cpu")
    grasps = generate([MUG], [RegionRequest(center=CENTRE)], sampler, GenerateOptions(num_grasps=20))[0][2]
    hand = SynthHand.from_asset(sampler.asset)
    sdf_s = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        scene = object_scene(grasps)
        sdf_s.append(time.perf_counter() - t0)
    times = []
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        _, info = refine_grasps(grasps, hand, RefineConfig(steps=steps), scene=scene)
        times.append(time.perf_counter() - t0)
    print(f"SDF grid of the mug (median of {repeats})          {statistics.median(sdf_s):6.2f} s")
    print(f"refine 20 grasps x {steps} steps, first call          {times[0]:6.2f} s")
    print(f"refine 20 grasps x {steps} steps, median of {repeats}       {statistics.median(times[1:]):6.2f} s")
    print(f"  energy mean {info.energy_before.mean():.1f} -> {info.energy_after.mean():.1f}")


def whole_process(repeats: int, steps: int) -> None:
    out = Path(tempfile.mkdtemp()) / "run"
    gen = [sys.executable, "-m", "regiongrasp_cli", "generate", str(MUG), "--center", ",".join(map(str, CENTRE)),
           "-n", "20", "--no-metrics", "--out", str(out), "--overwrite"]
    base, refine = [], []
    for _ in range(repeats):
        for cmd, sink in ((gen, base), ([*gen, "--refine", "--refine-steps", str(steps)], refine)):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            sink.append(time.perf_counter() - t0)
    b, r = statistics.median(base), statistics.median(refine)
    print(f"generate -n 20 --no-metrics (baseline)        {b:6.2f} s")
    print(f"generate -n 20 --no-metrics --refine          {r:6.2f} s   = baseline + {r - b:.2f} s (target <= +5 s)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=40)
    args = ap.parse_args()
    import os

    print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores, shared)")
    in_process(args.repeats, args.steps)
    whole_process(args.repeats, args.steps)
    print(f"load average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
