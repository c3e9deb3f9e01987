"""The --top-k quality score on hand-made metric rows (the definition in metrics/README.md)."""

import pytest

from regiongrasp_cli.metrics.score import quality_score, score_terms

GOOD = {"region_contact": True, "cr": 1.0, "num_fingers_in_contact": 5, "iv_cm3": 0.0, "depth_cm": 0.0,
        "gd_cm": 0.0, "sim_failed": False}


def test_a_perfect_grasp_scores_three():
    assert quality_score(GOOD) == pytest.approx(3.0)


def test_each_penalty_is_one_at_its_threshold():
    assert quality_score({**GOOD, "iv_cm3": 2.0}) == pytest.approx(2.0)
    assert quality_score({**GOOD, "depth_cm": 0.5}) == pytest.approx(2.0)
    assert quality_score({**GOOD, "gd_cm": 3.0}) == pytest.approx(2.0)
    assert quality_score({**GOOD, "region_contact": False}) == pytest.approx(2.0)


def test_failed_or_huge_displacement_is_capped_at_ten_cm():
    assert score_terms({**GOOD, "sim_failed": True})["instability"] == pytest.approx(10 / 3)
    assert score_terms({**GOOD, "gd_cm": 50.0})["instability"] == pytest.approx(10 / 3)


def test_unmeasured_values_add_nothing():
    row = {"cr": 0.5, "region_contact": None, "num_fingers_in_contact": None, "iv_cm3": None,
           "depth_cm": None, "gd_cm": None}
    assert quality_score(row) == pytest.approx(0.5)
    assert quality_score({**GOOD, "gd_cm": None}) == pytest.approx(3.0)
