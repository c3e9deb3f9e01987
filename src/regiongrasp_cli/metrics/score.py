"""One number per grasp for ranking (`generate --top-k`): holding plus contact minus
penetration minus joint-limit violation, from the per-grasp metrics of
`metrics.grasp.evaluate_grasp`.

    score = hold + contact - penetration - joints                          (higher is better)

    hold        = [grip_success] + grip_held / 6 + [force_closure]                  in [0, 3]
    contact     = [region_contact] + cr + fingers_in_contact / 5                    in [0, 3]
    penetration = iv_cm3 / 2.0 + depth_cm / 0.5
    joints      = joint_limit_violation / 1.0 rad

hold: a grasp that passes the grip test (all six directions: grip_success, and grip_held = 6)
earns 2, one in force closure 1 more; among grasps that fail the grip test the directions
held order them. Penetration: each penalty is 1 at the project's acceptance threshold for a
synthesised grasp (`synth.filters`: IV 2 cm^3, depth 0.5 cm), as much as losing strict region
contact. Joints: 1 a radian of violation summed over joints and axes (the acceptance
threshold, 0.1 rad, would cost 5-19 on the generated grasps of the README example, 0.5-1.9
rad, and rank on nothing else; at 1 rad, passing the grip test outweighs 2 rad more). The
static-hand displacement GD is reported but not scored: its hand applies no force and holds
by resting friction and overlap, so GD rewards penetration. A value that was not measured (None: a point
cloud has no contact or penetration, `--no-grip` has no grip test) adds 0, so the grasps of
one run are ranked on the same terms.
"""

from __future__ import annotations

import math

IV_SCALE_CM3 = 2.0
DEPTH_SCALE_CM = 0.5
JOINT_SCALE_RAD = 1.0
SCORE_DEFINITION = (
    "score = hold + contact - penetration - joints, higher is better; hold = [grip_success] + grip_held/6 + "
    "[force_closure] (0..3); contact = [region_contact] + cr + fingers_in_contact/5 (0..3); penetration = "
    "iv_cm3/2 + depth_cm/0.5; joints = joint_limit_violation/1 rad; unmeasured values add 0"
)


def _value(row: dict, key: str) -> float | None:
    v = row.get(key)
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def score_terms(row: dict) -> dict[str, float]:
    """The four terms of the score of one per-grasp metrics row (see the module doc)."""
    held = _value(row, "grip_held")
    hold = (1.0 if row.get("grip_success") else 0.0) + (0.0 if held is None else held / 6.0) \
        + (1.0 if row.get("force_closure") else 0.0)
    fingers = row.get("num_fingers_in_contact")
    contact = (1.0 if row.get("region_contact") else 0.0) + (_value(row, "cr") or 0.0) \
        + (0.0 if fingers is None else float(fingers) / 5.0)
    iv, depth = _value(row, "iv_cm3"), _value(row, "depth_cm")
    penetration = (iv or 0.0) / IV_SCALE_CM3 + (depth or 0.0) / DEPTH_SCALE_CM
    joints = max(0.0, _value(row, "joint_limit_violation") or 0.0) / JOINT_SCALE_RAD
    return {"hold": hold, "contact": contact, "penetration": penetration, "joints": joints}


def quality_score(row: dict) -> float:
    """score = hold + contact - penetration - joints of one metrics row (a dict with the keys
    of `GraspMetrics`: grip_success, grip_held, force_closure, region_contact, cr,
    num_fingers_in_contact, iv_cm3, depth_cm, joint_limit_violation)."""
    t = score_terms(row)
    return t["hold"] + t["contact"] - t["penetration"] - t["joints"]
