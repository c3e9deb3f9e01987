"""Fixtures of the Python API's tests: the tiny random weights (tests/grasps/tiny.py), loaded once."""

import pytest

from tests.grasps.tiny import tiny_weights


@pytest.fixture(scope="session")
def random_weights(tmp_path_factory):
    return tiny_weights(tmp_path_factory.mktemp("weights") / "tiny.safetensors")


@pytest.fixture(scope="module")
def model(random_weights):
    import regiongrasp_cli as rg

    return rg.load_model(random_weights, device="cpu", threads=1)
