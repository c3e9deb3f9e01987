"""The open hand build script's pure helpers (the full build needs anny and ~25 s; not run here)."""

import numpy as np

from tests.tools import build_open_hand as B


def test_rotation_between_takes_a_to_b():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = rng.normal(size=(2, 3))
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        r = B._rotation_between(a, b)
        np.testing.assert_allclose(r @ a, b, atol=1e-9)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(r) > 0


def test_fold_weights_maps_every_bone_and_keeps_rows_normalised():
    labels = list(B.BONE_TO_JOINT)
    w = np.random.default_rng(1).random((50, len(labels)))
    w /= w.sum(1, keepdims=True)
    folded = B.fold_weights(w, labels)
    np.testing.assert_allclose(folded.sum(1), 1.0)
    meta = [labels.index(f"metacarpal{k}.R") for k in range(1, 5)] + [labels.index("root"), labels.index("wrist.R")]
    np.testing.assert_allclose(folded[:, 0], w[:, meta].sum(1))
    np.testing.assert_allclose(folded[:, 13], w[:, labels.index("finger1-1.R")])  # thumb -> 13
    np.testing.assert_allclose(folded[:, 7], w[:, labels.index("finger5-1.R")])  # little -> 7


def test_shape_space_is_centred_and_scaled():
    rng = np.random.default_rng(2)
    basis = rng.normal(size=(3, 20 * 3))
    coeff = rng.normal(size=(200, 3)) * [3.0, 2.0, 1.0]
    flats = (5.0 + coeff @ basis).reshape(200, 20, 3)
    mean, dirs, explained = B.shape_space(flats, num_betas=3)
    np.testing.assert_allclose(mean, flats.mean(0), atol=1e-9)
    assert explained > 0.999999
    betas = np.linalg.lstsq(dirs.reshape(60, 3), (flats - mean).reshape(200, 60).T, rcond=None)[0]
    np.testing.assert_allclose(betas.std(1, ddof=1), 1.0, atol=1e-6)  # betas ~ unit variance


def test_regressor_recovers_convex_combinations():
    rng = np.random.default_rng(3)
    flats = rng.normal(size=(30, 40, 3))
    true = np.zeros((16, 40))
    for j in range(16):
        ids = rng.choice(40, size=4, replace=False)
        true[j, ids] = rng.dirichlet(np.ones(4))
    joints = np.einsum("jv,nvc->njc", true, flats)
    reg, err = B.fit_regressor(flats, joints, flats.mean(0), support=40)
    assert err.max() < 1e-6 and (reg >= 0).all()
    np.testing.assert_allclose(reg.sum(1), 1.0)


def test_phenotype_samples_are_seeded_and_adult():
    labels = list(B.PHENOTYPE_RANGES)
    a, b = B.sample_phenotypes(64, labels), B.sample_phenotypes(64, labels)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a[0], 0.5)
    assert a[:, labels.index("age")].min() >= 0.5
