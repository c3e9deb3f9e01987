"""Per-run figures: means and medians of every per-grasp value, and the paper's run metrics.

- CCA/IV (cm^-1) = mean CR (fraction) x mean CA (cm^2) / mean IV (cm^3), the means over every
  grasp of the run, as the paper; None when mean IV is 0 (no interpenetration at all).
- GDR = mean GD of the generated grasps / mean GD of the ground-truth grasps (when given).
- Holding: the force-closure rate and mean epsilon, the grip success rate (and mean
  directions held), from the rows' `force_closure`, `epsilon`, `grip_success`, `grip_held`.
- Booleans become rates (share of grasps where true); None values are left out of a figure,
  and the figure says how many grasps it is over.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np

STABLE_CM = 3.0
"""A grasp with GD under 3 cm is counted as stable (the peers' threshold)."""


def _values(rows: Sequence[dict], key: str) -> list:
    return [r[key] for r in rows if r.get(key) is not None]


def number_stats(values: Iterable[float]) -> dict:
    """mean, median, min, max and count of the finite values (None when there are none)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return {"mean": None, "median": None, "min": None, "max": None, "n": 0}
    return {"mean": float(v.mean()), "median": float(np.median(v)), "min": float(v.min()),
            "max": float(v.max()), "n": int(v.size)}


def rate(values: Iterable[bool]) -> dict:
    """Share of True among the non-None values."""
    v = [bool(x) for x in values if x is not None]
    return {"rate": (sum(v) / len(v)) if v else None, "n": len(v)}


def cca_over_iv(cr_mean: float | None, ca_mean: float | None, iv_mean: float | None) -> float | None:
    """The paper's CCA/IV = CR x CA / IV over run means (cm^-1); None if undefined."""
    if cr_mean is None or ca_mean is None or iv_mean is None or iv_mean <= 0:
        return None
    return float(cr_mean * ca_mean / iv_mean)


def displacement_ratio(gd_generated: Sequence[float], gd_ground_truth: Sequence[float]) -> float | None:
    """GDR = mean GD (generated) / mean GD (ground truth); None when either is empty or zero."""
    g = number_stats(gd_generated)["mean"]
    r = number_stats(gd_ground_truth)["mean"]
    if g is None or r is None or r <= 0:
        return None
    return float(g / r)


NUMBER_KEYS = ("cr", "contact_area_cm2", "num_fingers_in_contact", "iv_cm3", "depth_cm", "gd_cm",
               "strict_gd_cm", "epsilon", "grip_held", "grip_max_cm", "joint_limit_violation")
BOOL_KEYS = ("region_contact", "in_contact", "sim_failed", "strict_stable", "force_closure", "grip_success")


def summarise(rows: Sequence[dict], gd_ground_truth: Sequence[float] | None = None) -> dict:
    """Run summary from per-grasp dicts (GraspMetrics.to_dict()).

    Returns numbers (key -> stats), rates (key -> rate), finger contact rates, CCA/IV, GDR and
    the headline values of the paper's Table 1 (CR in %).
    """
    numbers = {k: number_stats(_values(rows, k)) for k in NUMBER_KEYS}
    rates = {k: rate(_values(rows, k)) for k in BOOL_KEYS}
    gd = _values(rows, "gd_cm")
    rates["gd_stable"] = rate([x < STABLE_CM for x in gd])
    fingers: dict[str, list] = {}
    for r in rows:
        for name, hit in (r.get("finger_contact") or {}).items():
            fingers.setdefault(name, []).append(hit)
    finger_rates = {name: rate(v) for name, v in fingers.items()}
    cca_iv = cca_over_iv(numbers["cr"]["mean"], numbers["contact_area_cm2"]["mean"], numbers["iv_cm3"]["mean"])
    gdr = displacement_ratio(gd, gd_ground_truth) if gd_ground_truth is not None else None
    cr_mean = numbers["cr"]["mean"]
    return {
        "num_grasps": len(rows),
        "numbers": numbers,
        "rates": rates,
        "finger_contact": finger_rates,
        "cca_iv": cca_iv,
        "gdr": gdr,
        "gd_ground_truth_mean_cm": number_stats(gd_ground_truth)["mean"] if gd_ground_truth is not None else None,
        "cr_percent": None if cr_mean is None else 100.0 * cr_mean,
    }
