"""One number per grasp for ranking (`generate --top-k`): contact minus penetration minus
instability, from the per-grasp metrics of `metrics.grasp.evaluate_grasp`.

    score = contact - penetration - instability      (higher is better)

    contact     = [region_contact] + cr + fingers_in_contact / 5             in [0, 3]
    penetration = iv_cm3 / 2.0 + depth_cm / 0.5
    instability = min(gd_cm, 10) / 3.0

Each penalty is 1 at the project's acceptance threshold for a synthesised grasp
(`synth.filters`: IV 2 cm^3, depth 0.5 cm; stability: GD 3 cm, `gd_stable`), so one
threshold's worth of a fault costs as much as losing strict region contact. A value that was
not measured (None: a point cloud has no contact or penetration, `--no-simulate` has no GD)
adds 0, so grasps of one run are ranked on the same terms. `sim_failed` counts as GD 10 cm.
"""

from __future__ import annotations

import math

IV_SCALE_CM3 = 2.0
DEPTH_SCALE_CM = 0.5
GD_SCALE_CM = 3.0
GD_CAP_CM = 10.0
SCORE_DEFINITION = (
    "score = contact - penetration - instability, higher is better; contact = [region_contact] + cr + "
    "fingers_in_contact/5 (0..3); penetration = iv_cm3/2 + depth_cm/0.5; instability = min(gd_cm, 10)/3; "
    "unmeasured values add 0"
)


def _value(row: dict, key: str) -> float | None:
    v = row.get(key)
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def score_terms(row: dict) -> dict[str, float]:
    """The three terms of the score of one per-grasp metrics row (see the module doc)."""
    fingers = row.get("num_fingers_in_contact")
    contact = (1.0 if row.get("region_contact") else 0.0) + (_value(row, "cr") or 0.0) \
        + (0.0 if fingers is None else float(fingers) / 5.0)
    iv, depth = _value(row, "iv_cm3"), _value(row, "depth_cm")
    penetration = (iv or 0.0) / IV_SCALE_CM3 + (depth or 0.0) / DEPTH_SCALE_CM
    gd = GD_CAP_CM if row.get("sim_failed") else _value(row, "gd_cm")
    instability = 0.0 if gd is None else min(gd, GD_CAP_CM) / GD_SCALE_CM
    return {"contact": contact, "penetration": penetration, "instability": instability}


def quality_score(row: dict) -> float:
    """score = contact - penetration - instability of one metrics row (a dict with the keys of
    `GraspMetrics`: region_contact, cr, num_fingers_in_contact, iv_cm3, depth_cm, gd_cm)."""
    t = score_terms(row)
    return t["contact"] - t["penetration"] - t["instability"]
