"""Check: the fast force-closure epsilon against the committed one, on stored grasps.

Poses the grasps of a synthesised dataset (default data/synth-train-v3) from their stored
parameters, and for each also `--jitter` copies moved by a few millimetres (stand-ins for the
rejected candidates, whose parameters are not stored: they reach no contacts, few, or many),
then measures `ObjectHolding.epsilon` with this tree's `physics.closure` and with the one of
git revision `--base` (loaded from `git show`), in the same run. Prints per grasp nothing;
at the end the max relative difference of epsilon, the number of contact counts and
force-closure verdicts (epsilon > CLOSURE_EPSILON) that differ, how many epsilons are bit
equal, the stored q_epsilon / q_contacts agreement, and the median per-grasp time of each
(one core, CPU time, median of --repeats runs).

    PYTHONPATH=src python tests/benchmarks/check_epsilon.py [--per-object 2] [--objects 160] [--jitter 1]
"""

from __future__ import annotations

import argparse
import glob
import statistics
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
CLOSURE = "src/regiongrasp_cli/physics/closure.py"


def load_base(rev: str) -> types.ModuleType:
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{CLOSURE}"], check=True,
                         capture_output=True, text=True).stdout
    mod = types.ModuleType("closure_base")
    sys.modules["closure_base"] = mod  # dataclasses look their module up
    exec(compile(src, f"{rev}:{CLOSURE}", "exec"), mod.__dict__)
    return mod


def epsilon(mod, v: np.ndarray, mesh, sdf, frame) -> tuple[float, int]:
    """`synth.holding.ObjectHolding.epsilon` with closure module `mod`."""
    con = mod.find_contacts(v, mesh, sdf=sdf)
    if len(con.points) == 0:
        return 0.0, 0
    return float(mod.wrench_epsilon(mod.contact_wrenches(con.points, con.normals, *frame))), len(con.points)


def cpu_median(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t = time.thread_time()
        out = fn()
        times.append(time.thread_time() - t)
    return out, statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT / "data" / "synth-train-v3"))
    ap.add_argument("--objects", type=int, default=160)
    ap.add_argument("--per-object", type=int, default=2)
    ap.add_argument("--jitter", type=int, default=1, help="jittered copies per stored grasp")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dump", default=None, help="folder for the hand vertices of grasps that differ")
    ap.add_argument("--base", default="HEAD", help="git revision of the closure to compare with")
    args = ap.parse_args()
    torch.set_num_threads(1)
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.hand import load_hand
    from regiongrasp_cli.physics import closure as new
    from regiongrasp_cli.synth.library import object_geometry

    old = load_base(args.base)
    model = FitHand.from_asset(load_hand("open")).model
    rng = np.random.default_rng(0)
    rows = []  # (stored?, eps_old, n_old, eps_new, n_new, q_eps, q_con, t_old, t_new)
    files = [f for f in sorted(glob.glob(str(Path(args.data) / "objects" / "*.npz")))]
    done = 0
    for f in files:
        z = np.load(f)
        if len(z["object_id"]) == 0:
            continue
        if done == args.objects:
            break
        done += 1
        sel = np.arange(min(args.per_object, len(z["object_id"])))
        mesh, _, sdf = object_geometry(str(z["object_id"][0]))
        frame = new.object_frame(mesh)
        params = [torch.as_tensor(z[k][sel]) for k in ("global_orient", "hand_pose", "betas", "transl")]
        stored = [True] * len(sel)
        for _ in range(args.jitter):
            t = params[3][: len(sel)] + torch.as_tensor(rng.normal(scale=0.003, size=(len(sel), 3)), dtype=torch.float32)
            params = [torch.cat([p, p[: len(sel)] if k < 3 else t]) for k, p in enumerate(params)]
            stored += [False] * len(sel)
        with torch.no_grad():
            verts = model(*params).vertices.numpy().astype(np.float64)
        for j, v in enumerate(verts):
            (eo, no), to = cpu_median(lambda: epsilon(old, v, mesh, sdf, frame), args.repeats)
            (en, nn), tn = cpu_median(lambda: epsilon(new, v, mesh, sdf, frame), args.repeats)
            q = sel[j % len(sel)]
            rows.append((stored[j], eo, no, en, nn, float(z["q_epsilon"][q]), float(z["q_contacts"][q]), to, tn))
            if abs(en - eo) > 1e-12 * abs(eo) or no != nn:
                print(f"differs: {Path(f).stem} grasp {q} ({'stored' if stored[j] else 'jittered'}): epsilon "
                      f"{eo!r} -> {en!r}, contacts {no} -> {nn}", flush=True)
                np.save(Path(args.dump) / f"{Path(f).stem}-{j}.npy", v) if args.dump else None
    r = np.array(rows, dtype=np.float64)
    st = r[:, 0] > 0
    eo, en = r[:, 1], r[:, 3]
    rel = np.abs(en - eo) / np.maximum(np.abs(eo), 1e-300)
    rel[(eo == 0) & (en == 0)] = 0.0
    fc_o, fc_n = eo > old.CLOSURE_EPSILON, en > new.CLOSURE_EPSILON
    print(f"{len(r)} grasps on {done} objects: {int(st.sum())} stored, {int((~st).sum())} jittered "
          f"({int((eo == 0).sum())} with epsilon 0, {int(fc_o.sum())} in force closure)")
    print(f"old vs new: max relative difference of epsilon {rel.max():.3e} (stored {rel[st].max():.3e}); "
          f"bit-equal {int((eo == en).sum())}/{len(r)}; contact counts differing {int((r[:, 2] != r[:, 4]).sum())}; "
          f"verdicts differing {int((fc_o != fc_n).sum())}")
    print(f"stored q_epsilon (float32) vs new: max |diff| {np.abs(np.float32(en[st]) - r[st, 5]).max():.3e}, "
          f"q_contacts differing {int((r[st, 4] != r[st, 6]).sum())}")
    print(f"per-grasp epsilon time (CPU, median of {args.repeats} runs, then median over grasps): "
          f"old {np.median(r[:, 7]) * 1e3:.2f} ms, new {np.median(r[:, 8]) * 1e3:.2f} ms "
          f"(stored grasps: old {np.median(r[st, 7]) * 1e3:.2f}, new {np.median(r[st, 8]) * 1e3:.2f} ms)")


if __name__ == "__main__":
    main()
