"""How well the cheap per-grasp numbers predict the grip test: AUC against grip success.

Reads the per-grasp values of full metrics reports (report.json of `regiongrasp metrics`,
grip test included) and prints, per report and for all together, the area under the ROC
curve of each number for "passes the grip test in all six directions" (0.5: no better than
chance; below 0.5: lower values hold more often), and the grip success rate in bands of
the Ferrari-Canny epsilon and of the deepest hand point.

    regiongrasp metrics --benchmark val --objects 12 --regions 2 --samples 20 --baseline none \\
        --no-sim --out runs/val
    python tests/benchmarks/closure_vs_grip.py runs/val/*/report.json

The AUC is `bench_holding.auc` (over (held, dropped) pairs, ties counted half); grasps with
no value for a number (None) are left out of that number's AUC.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench_holding import auc  # the script beside this one

NUMBERS = ("epsilon", "force_closure", "depth_cm", "iv_cm3", "contact_area_cm2", "num_fingers_in_contact", "cr")
EPSILON_BANDS = (0.0, 0.001, 0.01, 0.03, 0.06, 0.1, np.inf)
DEPTH_BANDS_CM = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, np.inf)


def finite_auc(values, held) -> float:
    """`bench_holding.auc` of `values` for `held` (bool) over the grasps with a value."""
    x = np.asarray(values, dtype=np.float64)
    y = np.asarray(held, dtype=bool)
    ok = np.isfinite(x)
    return auc(x[ok], y[ok])


def column(grasps: list[dict], name: str) -> np.ndarray:
    return np.array([np.nan if g.get(name) is None else float(g[name]) for g in grasps])


def banded(values: np.ndarray, held: np.ndarray, edges) -> str:
    parts = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (values >= lo) & (values < hi)
        if m.any():
            parts.append(f"[{lo:g}, {hi:g}): {100 * held[m].mean():.1f} % of {int(m.sum())}")
    return "; ".join(parts)


def describe(label: str, grasps: list[dict]) -> None:
    held = np.array([bool(g["grip_success"]) for g in grasps])
    print(f"{label}: {len(grasps)} grasps, grip success {100 * held.mean():.1f} %")
    for name in NUMBERS:
        print(f"  AUC {name:24s} {finite_auc(column(grasps, name), held):.3f}")
    print("  grip success by epsilon: " + banded(np.nan_to_num(column(grasps, "epsilon")), held, EPSILON_BANDS))
    print("  grip success by depth (cm): " + banded(np.nan_to_num(column(grasps, "depth_cm")), held, DEPTH_BANDS_CM))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reports", nargs="+", type=Path, help="report.json files with the grip test")
    args = ap.parse_args()
    every = []
    for path in args.reports:
        grasps = [g for g in json.loads(path.read_text())["grasps"] if g.get("grip_success") is not None]
        if not grasps:
            raise SystemExit(f"error: {path} has no grip-test results (measure with the grip test on)")
        describe(str(path), grasps)
        every += grasps
    if len(args.reports) > 1:
        describe("all", every)


if __name__ == "__main__":
    main()
