"""Benchmark the grasp synthesiser: accepted grasps per second and acceptance per filter.

    PYTHONPATH=src nice python tests/benchmarks/bench_synth.py [--objects 6] [--grasps 8] [--steps 100]
        [--batch 32] [--threads 1] [--repeats 1] [--first-seed 0] [--save accepted.npz]

Runs `synth.synthesise.synthesise_object` with the CLI's defaults (pybullet stability included) on
the first K train objects in the synth order (families interleaved), after building each
object's cached geometry (not timed: a one-off per object). Prints per object: accepted,
candidates, seconds (optimiser / filters), accepted per second; then the median and pooled
accepted/s and the acceptance rate of each filter over all candidates, the accepted grasps'
mean quality (IV, depth, GD), and what the issue's 20 000-grasp dataset would take at the
pooled rate. Rates are given per wall second and per CPU second of this process (on a
machine shared with other jobs the CPU figure is what one free core would do; with
--threads 1 the two agree on an idle machine). --save writes the accepted grasps'
columns (all objects) to an npz, e.g. for rendering them.

Measured 2026-12-13 (`nice -n 5`, 1 thread; 1-min load average on the 2 cores in brackets),
branch s3-synthspeed against a copy of main's src, run alternately, same objects and seeds,
accepted columns identical (`--save` files compared array by array):
  --objects 4 --grasps 8 [5.9-7.2], two runs each: main 1.26 and 1.22 accepted per CPU second,
      s3-synthspeed 1.47 and 1.41 (65 candidates, 32 accepted, either way);
  --objects 2 --grasps 40 [3.7-3.9], one run each: main 1.33, s3-synthspeed 1.39 (235 candidates,
      77 accepted; jar-0000 stops at 160 candidates with 37).
The gain comes from not optimising the hands of an object's last batch that are never
checked (`synth.synthesise.optimise_chunks`), so it is largest at few grasps per object; the
vertex normals over the faces the energies use add a few per cent.

The machine's rate (issue 5's target: 2 accepted/s on the 2 cores), measured 2026-12-13 on the
otherwise idle machine (background synthesis paused), two processes side by side with seeds
(0, 1), (2, 3), (4, 5), `--objects 4 --grasps 8`, three runs: the two processes' pooled rates
summed 3.22, 3.08, 2.87 accepted/s (median 3.08); by whole-process wall time, imports included,
64/23.5, 64/23.1, 63/24.4 s = 2.72, 2.77, 2.58 accepted/s (median 2.72).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch


def status(folder: str) -> None:
    """Accepted grasps, candidates, synthesis time and per-family counts of a run folder."""
    import collections
    import glob

    files = sorted(glob.glob(f"{folder}/objects/*.npz"))
    acc = cand = zero = 0
    secs = 0.0
    fam: collections.Counter = collections.Counter()
    regions = []
    for f in files:
        a = np.load(f)
        n = len(a["object_id"])
        acc, cand, secs, zero = acc + n, cand + len(a["cand_failed"]), secs + float(a["seconds"]), zero + (n == 0)
        fam[f.split("/")[-1].split("@")[0].rsplit("-", 1)[0]] += n
        regions.append(len(np.unique(a["region_anchor"])))
    print(f"{len(files)} objects ({zero} with no grasp), {acc} accepted grasps of {cand} candidates "
          f"({100 * acc / max(cand, 1):.1f} %), {secs:.0f} s of synthesis summed over objects "
          f"({acc / max(secs, 1e-9):.3f} accepted/s per process); families with grasps: "
          f"{sum(1 for v in fam.values() if v)}; objects with >= 20 regions: {sum(r >= 20 for r in regions)}")
    print(dict(sorted(fam.items())))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=6)
    ap.add_argument("--grasps", type=int, default=8)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=1, help="seeds per object")
    ap.add_argument("--first-seed", type=int, default=0, help="seeds run are first-seed .. first-seed + repeats - 1")
    ap.add_argument("--split", default="train")
    ap.add_argument("--save", default=None, help="npz path for the accepted grasps' columns")
    ap.add_argument("--status", default=None, help="only print how far a synth run folder is (its objects/*.npz)")
    args = ap.parse_args()
    if args.status:
        return status(args.status)
    torch.set_num_threads(args.threads)

    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.fitting.optimise import OptimConfig
    from regiongrasp_cli.fitting.scene import Scene
    from regiongrasp_cli.hand import load_hand
    from regiongrasp_cli.synth import library
    from regiongrasp_cli.synth.run import acceptance_rates
    from regiongrasp_cli.synth.synthesise import SynthConfig, synthesise_object

    hand = FitHand.from_asset(load_hand("open"))
    ids = library.object_ids(args.split)[: args.objects]
    rates, fails, acc_total, sec_total, cpu_total, accepted = [], [], 0, 0.0, 0.0, []
    for oid in ids:
        mesh, parts, *grid = library.object_geometry(oid)  # (older trees: no grid)
        t, c = time.perf_counter(), time.process_time()
        scene = Scene.build(oid, mesh, sdf=grid[0]) if grid else Scene.build(oid, mesh)
        scene_s, scene_c = time.perf_counter() - t, time.process_time() - c
        for rep in range(args.first_seed, args.first_seed + args.repeats):
            cfg = SynthConfig(grasps_per_object=args.grasps, batch_size=args.batch, seed=rep,
                              optim=OptimConfig(steps=args.steps))
            c = time.process_time()
            res = synthesise_object(scene, hand, parts, cfg)
            cpu = time.process_time() - c + scene_c
            n = len(res.accepted["object_id"])
            secs = res.seconds + scene_s
            rates.append(n / secs)
            fails.append(res.candidates["failed"])
            accepted.append(res.accepted)
            acc_total += n
            sec_total += secs
            cpu_total += cpu
            print(f"{oid:14s} seed {rep}: {n:3d} accepted of {len(res.candidates['failed']):3d} candidates in "
                  f"{secs:6.1f} s (scene {scene_s:.1f}, optimiser {res.optim_seconds:.1f}, filters "
                  f"{res.seconds - res.optim_seconds:.1f}; CPU {cpu:.1f} s) -> {n / secs:.2f} accepted/s", flush=True)
    pooled = acc_total / sec_total
    per_cpu = acc_total / cpu_total
    print(f"median accepted/s over objects: {statistics.median(rates):.2f}; pooled: {pooled:.2f} "
          f"({acc_total} accepted in {sec_total:.0f} s, {args.threads} torch thread(s)); "
          f"per CPU second: {per_cpu:.2f} ({cpu_total:.0f} CPU s)")
    failed = np.concatenate(fails)
    table = acceptance_rates(failed)
    for name, r in table.items():
        print(f"  {name:8s} {r['passed']:4d}/{r['reached']:4d} reaching it ({100 * r['rate_of_reached']:5.1f}%), "
              f"{100 * r['rate_of_all']:5.1f}% of all candidates")
    cols = {k: np.concatenate([a[k] for a in accepted]) for k in accepted[0]}
    quality = {name: float(np.mean(cols[f"q_{name}"])) if len(cols["object_id"]) else float("nan")
               for name in ("volume_cm3", "depth_cm", "epsilon", "grip_held", "fingers", "cr")}
    print("accepted means: " + ", ".join(f"{k} {v:.3f}" for k, v in quality.items()))
    hours = 40000 / pooled / 3600 if pooled > 0 else float("inf")
    print(f"40 000 accepted grasps at {pooled:.2f}/s: {hours:.1f} h on one process of this machine")
    if args.save:
        np.savez(args.save, **cols)
    print(json.dumps({"pooled_accepted_per_s": pooled, "median_accepted_per_s": statistics.median(rates),
                      "accepted_per_cpu_s": per_cpu, "candidates": int(len(failed)),
                      "accepted": acc_total, "cpu_s": cpu_total, "wall_s": sec_total,
                      "accepted_quality_means": quality, "acceptance": table}))

if __name__ == "__main__":
    main()
