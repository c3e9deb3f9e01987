"""Benchmark: what `generate --refine` costs for 20 grasps (issue 10: at most 5 s on this 2-core
machine), medians of several runs, each figure next to a baseline measured in the same run.

    python tests/benchmarks/bench_refine.py [--repeats 5] [--steps 40] [--mesh examples/mug.obj
        --center 0,-0.04,0.045] [--threads 1] [--no-whole-process]

In-process, interleaved in every repeat (so load changes hit all alike):
- baseline: sampling the 20 grasps (`grasps.generate.generate` without refinement);
- refine: `refine_grasps` with the defaults (push-out + energy phase, 1024 penetration points);
- previous: the refinement as it was before the push-out and segments term (no push-out,
  lr_transl 4 mm, 256 penetration points, the old weights), for comparison;
- the object's scene (SDF grid + penetration points), built once per object by `generate`.
Whole process (unless --no-whole-process): `generate -n 20 --no-metrics` with and without
--refine, interleaved.

Measured 2026-12-13 21:15 UTC, load average 8.6-8.9 from other jobs, 1 torch thread, mug,
5 repeats: sampling 0.08 s; refine 1.70 s (42 ms a step; the previous refinement 1.42 s);
scene 0.22 s; whole process 4.25 s without --refine, 7.25 s with (+2.99 s). Before the
written-out Adam (torch.optim imports torch._dynamo on first use) the whole-process cost was
+4.9 s at load 6-7.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MUG = ROOT / "examples" / "mug.obj"
CENTRE = "0,-0.04,0.045"


def previous_config(steps: int):
    """The refinement before the push-out and the segments term (session 2 defaults)."""
    from regiongrasp_cli.fitting.energies import EnergyWeights
    from regiongrasp_cli.grasps.refine import RefineConfig

    old = EnergyWeights(prior=1.0, pen_hand=1000.0, pen_object=1000.0, contact=500.0, thumb=1000.0)
    return RefineConfig(steps=steps, weights=old, lr_transl=0.004, push_iterations=0, penetration_points=256)


def in_process(mesh: Path, centre: tuple[float, ...], repeats: int, steps: int) -> None:
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
    from regiongrasp_cli.grasps.refine import RefineConfig, object_scene, refine_grasps
    from regiongrasp_cli.grasps.sampler import GraspSampler

    sampler = GraspSampler.load(device="cpu")
    request, options = [RegionRequest(center=centre)], GenerateOptions(num_grasps=20)
    grasps = generate([mesh], request, sampler, options)[0][2]
    hand = FitHand.from_asset(sampler.asset)
    new_cfg, old_cfg = RefineConfig(steps=steps), previous_config(steps)
    scene = object_scene(grasps, new_cfg.penetration_points)
    old_scene = replace(scene, points=object_scene(grasps, old_cfg.penetration_points).points)
    refine_grasps(grasps, hand, replace(new_cfg, steps=2), scene=scene)  # warm-up (first-call costs)
    t = {"baseline": [], "refine": [], "previous": [], "scene": []}
    info = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        generate([mesh], request, sampler, options)
        t1 = time.perf_counter()
        _, info = refine_grasps(grasps, hand, new_cfg, scene=scene)
        t2 = time.perf_counter()
        refine_grasps(grasps, hand, old_cfg, scene=old_scene)
        t3 = time.perf_counter()
        object_scene(grasps, new_cfg.penetration_points)
        t4 = time.perf_counter()
        for key, dt in zip(t, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            t[key].append(dt)
    med = {k: statistics.median(v) for k, v in t.items()}
    print(f"{mesh.name}, 20 grasps, {steps} steps, medians of {repeats} (interleaved):")
    print(f"  baseline: sample 20 grasps                  {med['baseline']:6.2f} s")
    print(f"  refine (push-out + energy, defaults)        {med['refine']:6.2f} s   (target <= 5 s)"
          f"   {1000 * med['refine'] / max(steps, 1):.0f} ms/step")
    print(f"  previous refine (no push-out, 256 points)   {med['previous']:6.2f} s")
    print(f"  object scene (SDF grid), once per object    {med['scene']:6.2f} s")
    print(f"  pushed out {int((info.push_m > 0).sum())}/20 hands; energy mean "
          f"{info.energy_before.mean():.1f} -> {info.energy_after.mean():.1f}")


def whole_process(mesh: Path, centre: str, repeats: int, steps: int) -> None:
    out = Path(tempfile.mkdtemp()) / "run"
    gen = [sys.executable, "-m", "regiongrasp_cli", "generate", str(mesh), "--center", centre,
           "-n", "20", "--no-metrics", "--out", str(out), "--overwrite"]
    base, refine = [], []
    for _ in range(repeats):
        for cmd, sink in ((gen, base), ([*gen, "--refine", "--refine-steps", str(steps)], refine)):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            sink.append(time.perf_counter() - t0)
    b, r = statistics.median(base), statistics.median(refine)
    print(f"whole process, medians of {repeats} (interleaved):")
    print(f"  generate -n 20 --no-metrics (baseline)      {b:6.2f} s")
    print(f"  generate -n 20 --no-metrics --refine        {r:6.2f} s   = baseline + {r - b:.2f} s "
          "(scene build included)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--mesh", type=Path, default=MUG)
    ap.add_argument("--center", default=CENTRE)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--no-whole-process", action="store_true")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    os.environ["OMP_NUM_THREADS"] = str(args.threads)  # for the subprocesses
    centre = tuple(float(x) for x in args.center.split(","))
    print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores, shared); torch threads {args.threads}")
    in_process(args.mesh, centre, args.repeats, args.steps)
    if not args.no_whole_process:
        whole_process(args.mesh, args.center, args.repeats, args.steps)
    print(f"load average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
