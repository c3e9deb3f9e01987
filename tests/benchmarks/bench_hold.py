"""Grip-tested sampling (`generate --hold`) against the default screen: how many grasps hold.

The first K objects of a split (the synthesiser's order, families interleaved), two regions
each (the benchmark's farthest-point anchors of the object's resampled cloud); per region
`generate -n N` with default settings and with `hold=True`, both measured with the full
metrics (grip test and force closure; no GD simulation). Prints per object, then over all:
grip success, force closure, CR and strict region contact (%), IV (cm^3), DivDist (mm, the
mean over regions), and the median seconds a region took to generate, with the ratio.

    python tests/benchmarks/bench_hold.py [--split val] [--objects 12] [-n 10] [--weights W]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="val")
    ap.add_argument("--objects", type=int, default=12)
    ap.add_argument("-n", type=int, default=10)
    ap.add_argument("--weights", default=None)
    args = ap.parse_args()

    import regiongrasp_cli as rg
    from regiongrasp_cli.experiments.benchmark_generate import region_anchors, split_objects
    from regiongrasp_cli.experiments.dataset import library_object
    from regiongrasp_cli.synth import library

    model = rg.load_model(args.weights, threads=1)
    names = ("default", "hold")
    values = {n: holding_values() for n in names}
    seconds = {n: [] for n in names}
    print("| object | grip default (%) | grip --hold (%) | s default | s --hold |")
    print("|---|---|---|---|---|")
    for oid in split_objects(args.split, args.objects):
        mesh = library.object_mesh(oid)
        v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        points = library_object(oid).sample.points
        grip = {n: [] for n in names}
        for j, anchor in enumerate(region_anchors(points, 2)):
            for name in names:
                start = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = model.generate((v, f), center=tuple(points[anchor]), n=args.n, seed=j, hold=name == "hold",
                                       metrics="none")
                seconds[name].append(time.perf_counter() - start)
                grip[name].extend(add_measured(values[name], r)["grip_success"])
        print(f"| {oid} | " + " | ".join(f"{100 * np.mean(grip[n]):.0f}" for n in names) + " | "
              + " | ".join(f"{np.median(seconds[n][-2:]):.1f}" for n in names) + " |", flush=True)
    print()
    print("| | grip success (%) | force closure (%) | CR (%) | region contact (%) | IV (cm^3) | median s a region |")
    print("|---|---|---|---|---|---|---|")
    for name in names:
        print(f"| {name} | {holding_cells(values[name])} | {np.median(seconds[name]):.1f} |")
    ratio = np.median(np.asarray(seconds["hold"]) / np.asarray(seconds["default"]))
    print(f"median per-region time ratio --hold / default: {ratio:.1f}")


def holding_cells(values: dict) -> str:
    """Table cells of per-grasp lists (grip_success, force_closure, cr, region_contact,
    iv_cm3): grip success, force closure, CR, region contact (%) and IV (cm^3), their means."""
    a = {k: np.nanmean(v) for k, v in values.items()}
    return (f"{100 * a['grip_success']:.1f} | {100 * a['force_closure']:.1f} | {100 * a['cr']:.1f} | "
            f"{100 * a['region_contact']:.1f} | {a['iv_cm3']:.2f}")


HOLDING_KEYS = ("grip_success", "force_closure", "cr", "region_contact", "iv_cm3")


def holding_values() -> dict:
    """Empty per-grasp lists of HOLDING_KEYS, for `add_measured`."""
    return {k: [] for k in HOLDING_KEYS}


def add_measured(values: dict, result) -> dict:
    """Measure a Result's grasps (`_measure`), append them to `values` (HOLDING_KEYS lists)
    and return the per-grasp metrics."""
    m = _measure(result)
    for k in HOLDING_KEYS:
        values[k].extend(np.asarray(m[k], dtype=np.float64).tolist())
    return m


def print_holding_table(values: dict) -> None:
    """The summary table: one row per label of {label: HOLDING_KEYS lists}."""
    print()
    print("| | grip success (%) | force closure (%) | CR (%) | region contact (%) | IV (cm^3) |")
    print("|---|---|---|---|---|---|")
    for label, v in values.items():
        print(f"| {label} | {holding_cells(v)} |")


def _measure(result) -> dict:
    """The full metrics (grip test and force closure, no GD) of a Result's grasps, per grasp."""
    from regiongrasp_cli.api.result import metric_arrays
    from regiongrasp_cli.grasps.rank import measure_grasps
    from regiongrasp_cli.metrics.options import MetricsOptions

    return metric_arrays(measure_grasps(result.grasp_set, MetricsOptions(simulate=False)))


if __name__ == "__main__":
    main()
