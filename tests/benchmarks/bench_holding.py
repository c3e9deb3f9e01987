"""Benchmark: does the grasp hold? Ferrari-Canny epsilon and the six-direction grip test
(`physics.closure`, `physics.grip`) on grasps of data/synth-val-v0.

Per grasp: the contact search, the epsilon from those contacts (targets: <= 5 ms) and the
grip test (<= 0.3 s for all six directions, one core), each the median of --repeats runs;
then over the grasps: force-closure rate (epsilon > 0.001), grip success rate, and the AUC of
epsilon for predicting grip success (Mann-Whitney, ties counted half).

    PYTHONPATH=src python tests/benchmarks/bench_holding.py [--per-object 2] [--objects 24] [--repeats 3]

With --dataset FOLDER: re-check every grasp of a synthesised dataset from its stored
parameters (`synth.holding.recheck`, all six directions) and print the share that passes
force closure and the grip test, with the stored q_epsilon / q_grip_held beside them.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from regiongrasp_cli.dataset.format import read_grasp_dataset
from regiongrasp_cli.hand import HandModel, load_hand
from regiongrasp_cli.objects.cache import object_geometry
from regiongrasp_cli.physics.closure import (
    contact_wrenches,
    find_contacts,
    force_closure,
    object_frame,
    wrench_epsilon,
)
from regiongrasp_cli.physics.grip import GripSettings, GripTester, hand_rig
from regiongrasp_cli.physics.simulate import ObjectShape

ROOT = Path(__file__).resolve().parents[2]


def auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """P(score of a positive > score of a negative), ties half; nan without both classes."""
    pos, neg = scores[labels], scores[~labels]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    greater = (pos[:, None] > neg[None, :]).sum() + 0.5 * (pos[:, None] == neg[None, :]).sum()
    return float(greater / (len(pos) * len(neg)))


def timed(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT / "data" / "synth-val-v0"))
    ap.add_argument("--objects", type=int, default=24)
    ap.add_argument("--per-object", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--test-steps", type=int, default=GripSettings.test_steps, help="steps per direction")
    ap.add_argument("--dataset", default=None, help="re-check every grasp of this synthesised dataset folder")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.dataset:
        return recheck_dataset(args.dataset)
    arrays = read_grasp_dataset(args.data).arrays
    ids = arrays["object_id"]
    objects = sorted(set(ids.tolist()))[: args.objects]
    model = HandModel(load_hand("open"))
    weights, axes, parents = model.weights.numpy(), model.joint_axes.numpy(), model.parents
    settings = GripSettings(test_steps=args.test_steps)
    tester = GripTester(settings)
    print(f"grip settings: {settings} (effective friction {settings.effective_friction:g})")
    rows = []
    for oid in objects:
        sel = np.flatnonzero(ids == oid)[: args.per_object]
        geom = object_geometry(oid)
        shape = ObjectShape.from_parts(geom.convex)
        frame = object_frame(geom.mesh)
        with torch.no_grad():
            out = model(*(torch.as_tensor(arrays[k][sel]) for k in ("global_orient", "hand_pose", "betas", "transl")))
        for i, v, t in zip(sel, out.vertices.numpy(), out.transforms.numpy()):
            con, t_con = timed(lambda: find_contacts(v, geom.mesh, sdf=geom.sdf), args.repeats)
            eps, t_eps = timed(lambda: wrench_epsilon(contact_wrenches(con.points, con.normals, *frame)), args.repeats)
            rig = hand_rig(v, weights, t, axes, parents, settings.squeeze_rad)
            res, t_grip = timed(lambda: tester.test(rig, oid, shape, geom.mesh.volume), args.repeats)
            rows.append((oid, int(i), len(con.points), eps, res, t_con, t_eps, t_grip))
            worst = max(res.displacement_cm.values())
            print(f"{oid:16s} #{i:3d} contacts {len(con.points):2d} eps {eps:.4f} grip {'held' if res.success else 'fail'}"
                  f" (worst {worst:.2f} cm, held {sum(res.held.values())}/6, settle {res.settle_cm:.2f} cm)"
                  f"  t contacts {t_con * 1e3:.1f} ms, eps {t_eps * 1e3:.1f} ms, grip {t_grip:.3f} s", flush=True)
    tester.close()
    eps = np.array([r[3] for r in rows])
    held = np.array([r[4].success for r in rows])
    fc = np.array([force_closure(e) for e in eps])
    print(f"\n{len(rows)} grasps over {len(objects)} objects ({args.data}), medians of {args.repeats} runs each")
    print(f"median time: contacts {statistics.median(r[5] for r in rows) * 1e3:.1f} ms, "
          f"epsilon {statistics.median(r[6] for r in rows) * 1e3:.1f} ms "
          f"(max {max(r[6] for r in rows) * 1e3:.1f} ms), grip test {statistics.median(r[7] for r in rows):.3f} s "
          f"(held grasps {statistics.median([r[7] for r in rows if r[4].success] or [float('nan')]):.3f} s)")
    print(f"force closure: {fc.mean() * 100:.1f} % ({fc.sum()}/{len(rows)}); grip success: {held.mean() * 100:.1f} % "
          f"({held.sum()}/{len(rows)}); AUC of epsilon for grip success: {auc(eps, held):.3f}")
    print(f"grip success among force closure: {held[fc].mean() * 100 if fc.any() else float('nan'):.1f} %, "
          f"among not: {held[~fc].mean() * 100 if (~fc).any() else float('nan'):.1f} %; "
          f"held directions per grasp (mean): {np.mean([sum(r[4].held.values()) for r in rows]):.2f}/6")


def recheck_dataset(folder: str) -> None:
    from regiongrasp_cli.synth.holding import ObjectHolding, recheck

    arrays = read_grasp_dataset(folder).arrays
    ids = arrays["object_id"]
    model = HandModel(load_hand("open"))
    rows = []
    for oid in sorted(set(ids.tolist())):
        sel = np.flatnonzero(ids == oid)
        geom = object_geometry(oid)
        holding = ObjectHolding.build(oid, geom.mesh, list(geom.convex), model, sdf=geom.sdf)
        for i, (eps, held, worst) in zip(sel, recheck(holding, model, arrays, sel)):
            rows.append((eps, held))
            print(f"{oid:24s} #{i:3d} eps {eps:.4f} (stored {arrays['q_epsilon'][i]:.4f}) held {held}/6 "
                  f"(stored {arrays['q_grip_held'][i]:.0f}) worst {worst:.2f} cm", flush=True)
        holding.close()
    eps = np.array([r[0] for r in rows])
    held = np.array([r[1] for r in rows])
    fc = np.array([force_closure(e) for e in eps])
    print(f"\n{len(rows)} grasps ({folder}): force closure {fc.mean() * 100:.1f} % ({fc.sum()}), "
          f"grip held in all six {np.mean(held == 6) * 100:.1f} % ({int((held == 6).sum())}), "
          f"mean directions held {held.mean():.2f}/6")


if __name__ == "__main__":
    main()
