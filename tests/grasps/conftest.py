"""Fixtures for the generate pipeline's tests."""

import pytest

from tests.grasps.tiny import tiny_weights


@pytest.fixture(scope="session")
def random_weights(tmp_path_factory):
    """The tiny random CVAE (tests/grasps/tiny.py), written once per session."""
    return tiny_weights(tmp_path_factory.mktemp("weights") / "tiny.safetensors")
