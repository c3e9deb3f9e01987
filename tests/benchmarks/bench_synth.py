"""Benchmark the grasp synthesiser: accepted grasps per second and acceptance per filter.

    PYTHONPATH=src nice python tests/benchmarks/bench_synth.py [--objects 6] [--grasps 8] [--steps 100]
        [--batch 32] [--threads 1] [--repeats 1]

Runs `synth.run.synthesise_object` with the CLI's defaults (pybullet stability included) on
the first K train objects in the synth order (families interleaved), after building each
object's cached geometry (not timed: a one-off per object). Prints per object: accepted,
candidates, seconds (optimiser / filters), accepted per second; then the median and pooled
accepted/s and the acceptance rate of each filter over all candidates, and what the
issue's 20 000-grasp dataset would take at the pooled rate.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=6)
    ap.add_argument("--grasps", type=int, default=8)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=1, help="seeds per object")
    ap.add_argument("--split", default="train")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)

    from regiongrasp_cli.hand import load_hand
    from regiongrasp_cli.synth import library
    from regiongrasp_cli.synth.hand import SynthHand
    from regiongrasp_cli.synth.optimise import OptimConfig
    from regiongrasp_cli.synth.run import SynthConfig, acceptance_rates, synthesise_object
    from regiongrasp_cli.synth.scene import Scene

    hand = SynthHand.from_asset(load_hand("open"))
    ids = library.object_ids(args.split)[: args.objects]
    rates, fails, acc_total, sec_total = [], [], 0, 0.0
    for oid in ids:
        mesh, parts = library.object_geometry(oid)
        t = time.perf_counter()
        scene = Scene.build(oid, mesh)
        scene_s = time.perf_counter() - t
        for rep in range(args.repeats):
            cfg = SynthConfig(grasps_per_object=args.grasps, batch_size=args.batch, seed=rep,
                              optim=OptimConfig(steps=args.steps))
            res = synthesise_object(scene, hand, parts, cfg)
            n = len(res.accepted["object_id"])
            secs = res.seconds + scene_s
            rates.append(n / secs)
            fails.append(res.candidates["failed"])
            acc_total += n
            sec_total += secs
            print(f"{oid:14s} seed {rep}: {n:3d} accepted of {len(res.candidates['failed']):3d} candidates in "
                  f"{secs:6.1f} s (scene {scene_s:.1f}, optimiser {res.optim_seconds:.1f}, filters "
                  f"{res.seconds - res.optim_seconds:.1f}) -> {n / secs:.2f} accepted/s", flush=True)
    pooled = acc_total / sec_total
    print(f"median accepted/s over objects: {statistics.median(rates):.2f}; pooled: {pooled:.2f} "
          f"({acc_total} accepted in {sec_total:.0f} s, {args.threads} torch thread(s))")
    table = acceptance_rates(np.concatenate(fails))
    for name, r in table.items():
        print(f"  {name:8s} {r['passed']:4d}/{r['reached']:4d} reaching it ({100 * r['rate_of_reached']:5.1f}%), "
              f"{100 * r['rate_of_all']:5.1f}% of all candidates")
    hours = 20000 / pooled / 3600 if pooled > 0 else float("inf")
    print(f"20 000 accepted grasps at {pooled:.2f}/s: {hours:.1f} h on one process of this machine")
    print(json.dumps({"pooled_accepted_per_s": pooled, "median_accepted_per_s": statistics.median(rates),
                      "acceptance": table}))


if __name__ == "__main__":
    main()
