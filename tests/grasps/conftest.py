"""Fixtures for the generate pipeline's tests."""

import pytest

from tests.grasps.tiny import tiny_weights


@pytest.fixture(scope="session")
def random_weights(tmp_path_factory):
    """The tiny random CVAE (tests/grasps/tiny.py), written once per session."""
    return tiny_weights(tmp_path_factory.mktemp("weights") / "tiny.safetensors")


@pytest.fixture(scope="session")
def mano_file(tmp_path_factory):
    """A synthetic MANO_RIGHT.pkl (tests/hand/synthetic_mano.py) on disk."""
    from tests.hand.synthetic_mano import synthetic_mano_bytes

    path = tmp_path_factory.mktemp("mano") / "MANO_RIGHT.pkl"
    path.write_bytes(synthetic_mano_bytes()[0])
    return path
