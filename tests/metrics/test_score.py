"""The --top-k quality score on hand-made metric rows (the definition in metrics/README.md)."""

import pytest

from regiongrasp_cli.metrics.score import quality_score, score_terms

GOOD = {"region_contact": True, "cr": 1.0, "num_fingers_in_contact": 5, "iv_cm3": 0.0, "depth_cm": 0.0,
        "gd_cm": 0.0, "sim_failed": False, "epsilon": 0.05, "force_closure": True, "grip_held": 6,
        "grip_success": True, "grip_max_cm": 0.3, "joint_limit_violation": 0.0}


def test_a_perfect_grasp_scores_six():
    assert quality_score(GOOD) == pytest.approx(6.0)


def test_each_penalty_is_one_at_its_threshold():
    assert quality_score({**GOOD, "iv_cm3": 2.0}) == pytest.approx(5.0)
    assert quality_score({**GOOD, "depth_cm": 0.5}) == pytest.approx(5.0)
    assert quality_score({**GOOD, "region_contact": False}) == pytest.approx(5.0)
    assert quality_score({**GOOD, "joint_limit_violation": 1.0}) == pytest.approx(5.0)
    assert quality_score({**GOOD, "force_closure": False}) == pytest.approx(5.0)


def test_displacement_is_reported_but_not_scored():
    assert quality_score({**GOOD, "gd_cm": 10.0, "sim_failed": True}) == pytest.approx(6.0)


def test_grip_success_outranks_force_closure_outranks_neither():
    grips = {**GOOD, "force_closure": False}
    closes = {**GOOD, "grip_success": False, "grip_held": 3}
    neither = {**closes, "force_closure": False}
    assert quality_score(grips) > quality_score(closes) > quality_score(neither)
    assert score_terms(grips)["hold"] == pytest.approx(2.0)
    assert score_terms(closes)["hold"] == pytest.approx(1.5)


def test_more_directions_held_rank_higher_among_failures():
    rows = [{**GOOD, "grip_success": False, "grip_held": h} for h in (5, 2, 0)]
    scores = [quality_score(r) for r in rows]
    assert scores == sorted(scores, reverse=True) and len(set(scores)) == 3


def test_joint_limit_violation_lowers_the_rank():
    # the README example's kept grasps had 0.48-1.92 rad of violation
    rows = [{**GOOD, "grip_success": False, "grip_held": 2, "joint_limit_violation": v} for v in (0.48, 1.0, 1.92)]
    scores = [quality_score(r) for r in rows]
    assert scores == sorted(scores, reverse=True) and len(set(scores)) == 3
    # passing the grip test outweighs up to 2 rad more violation
    gripping = {**GOOD, "joint_limit_violation": 1.92}
    slipping = {**GOOD, "grip_success": False, "grip_held": 0, "joint_limit_violation": 0.0}
    assert quality_score(gripping) > quality_score(slipping)


def test_contact_and_penetration_still_order_grasps_that_hold_alike():
    deep = {**GOOD, "iv_cm3": 3.0, "depth_cm": 0.8}
    shallow = {**GOOD, "iv_cm3": 0.5, "depth_cm": 0.1}
    off_region = {**GOOD, "region_contact": False, "cr": 0.2}
    assert quality_score(GOOD) > quality_score(shallow) > quality_score(deep)
    assert quality_score(GOOD) > quality_score(off_region)


def test_unmeasured_values_add_nothing():
    row = {"cr": 0.5, "region_contact": None, "num_fingers_in_contact": None, "iv_cm3": None,
           "depth_cm": None, "gd_cm": None, "epsilon": None, "force_closure": None, "grip_held": None,
           "grip_success": None, "joint_limit_violation": None}
    assert quality_score(row) == pytest.approx(0.5)
    no_grip = {**GOOD, "grip_held": None, "grip_success": None, "grip_max_cm": None}
    assert quality_score(no_grip) == pytest.approx(4.0)
