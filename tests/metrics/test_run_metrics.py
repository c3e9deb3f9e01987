"""Per-run metrics: DivDist, cluster entropy, CCA/IV, GDR and the summary."""

from __future__ import annotations

import math

import numpy as np
import pytest

from regiongrasp_cli.metrics import cluster_diversity, div_dist
from regiongrasp_cli.metrics.summary import cca_over_iv, displacement_ratio, summarise


def test_divdist_zero_for_identical_samples():
    hand = np.random.default_rng(0).normal(size=(50, 3)) * 0.05
    d = div_dist(np.repeat(hand[None], 20, axis=0))
    assert d.rms_mm == 0.0 and d.mse_mm2 == 0.0 and d.num_pairs == 10 and d.num_groups == 1


def test_divdist_known_value_for_two_positions():
    # 10 samples at the origin and 10 moved 3 mm: pairs are either 0 or 3 mm apart, but the
    # split is random; with one group of 2 the single pair is exactly 3 mm apart.
    hand = np.zeros((30, 3))
    two = np.stack([hand, hand + [0.003, 0.0, 0.0]])
    d = div_dist(two)
    assert d.rms_mm == pytest.approx(3.0) and d.mse_mm2 == pytest.approx(9.0)
    assert d.paper_scale == pytest.approx(9.0 / 3000.0)


def test_divdist_groups_are_separate_and_seeded():
    rng = np.random.default_rng(1)
    a = np.repeat(rng.normal(size=(1, 40, 3)), 20, axis=0)  # identical within the group
    b = rng.normal(size=(20, 40, 3)) * 0.01
    verts = np.concatenate([a, b])
    labels = np.repeat([0, 1], 20)
    d = div_dist(verts, labels, seed=3)
    only_b = div_dist(b, seed=3)
    assert d.num_groups == 2 and d.num_pairs == 20
    assert d.rms_mm > 0 and d.rms_mm < only_b.rms_mm  # group a adds a zero
    assert div_dist(verts, labels, seed=3) == d


def test_cluster_entropy_one_cluster_vs_spread():
    rng = np.random.default_rng(0)
    same = np.zeros((100, 63))
    spread = np.concatenate([rng.normal(loc=10.0 * i, size=(10, 63)) for i in range(10)])
    c_same = cluster_diversity(same, k=10)
    c_spread = cluster_diversity(spread, k=10)
    assert c_same.entropy == pytest.approx(0.0, abs=1e-12)
    assert c_spread.entropy == pytest.approx(math.log(10), rel=1e-6)  # ten clear clusters of ten
    assert c_spread.normalized_entropy == pytest.approx(1.0, rel=1e-6)


def test_cca_iv_and_gdr():
    assert cca_over_iv(0.5, 20.0, 4.0) == pytest.approx(2.5)
    assert cca_over_iv(0.5, 20.0, 0.0) is None
    assert displacement_ratio([1.0, 3.0], [4.0]) == pytest.approx(0.5)
    assert displacement_ratio([1.0], []) is None


def test_summary_means_medians_and_rates():
    rows = [
        {"cr": 1.0, "contact_area_cm2": 10.0, "iv_cm3": 2.0, "gd_cm": 1.0, "region_contact": True,
         "finger_contact": {"thumb": True, "index": False}},
        {"cr": 0.0, "contact_area_cm2": 30.0, "iv_cm3": 6.0, "gd_cm": 9.0, "region_contact": False,
         "finger_contact": {"thumb": True, "index": True}},
        {"cr": 0.5, "contact_area_cm2": 20.0, "iv_cm3": 4.0, "gd_cm": None, "region_contact": None,
         "finger_contact": {"thumb": False, "index": True}},
    ]
    s = summarise(rows, gd_ground_truth=[2.5, 2.5])
    assert s["numbers"]["cr"]["mean"] == pytest.approx(0.5) and s["cr_percent"] == pytest.approx(50.0)
    assert s["numbers"]["gd_cm"]["n"] == 2 and s["numbers"]["gd_cm"]["median"] == pytest.approx(5.0)
    assert s["rates"]["region_contact"] == {"rate": 0.5, "n": 2}
    assert s["rates"]["gd_stable"]["rate"] == pytest.approx(0.5)
    assert s["finger_contact"]["thumb"]["rate"] == pytest.approx(2 / 3)
    assert s["cca_iv"] == pytest.approx(0.5 * 20.0 / 4.0)
    assert s["gdr"] == pytest.approx(5.0 / 2.5)
