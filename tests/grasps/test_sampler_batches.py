"""Decoding in batches (bounded memory for large -n) gives the grasps of one big batch."""

from pathlib import Path

import numpy as np

from regiongrasp_cli.grasps.sampler import GraspSampler
from regiongrasp_cli.points.prepare import prepare_object
from regiongrasp_cli.points.region import select_region

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"


def test_batch_size_does_not_change_the_grasps(random_weights, monkeypatch):
    sampler = GraspSampler.load(random_weights, device="cpu")
    obj = prepare_object(MUG)
    region = select_region(obj, center=(0.0, -0.04, 0.045))
    monkeypatch.setattr(sampler, "decode_batch", 64)
    one = sampler.sample(obj, region, num_grasps=7, seed=3)
    monkeypatch.setattr(sampler, "decode_batch", 3)  # 3 + 3 + 1
    split = sampler.sample(obj, region, num_grasps=7, seed=3)
    for name in ("rotmats", "transl", "betas", "vertices"):
        a, b = getattr(one, name), getattr(split, name)
        assert a.shape == b.shape and a.shape[0] == 7, name
        np.testing.assert_allclose(a, b, atol=1e-5, err_msg=name)
