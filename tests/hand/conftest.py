import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def open_asset():
    from regiongrasp_cli.hand import load_hand

    return load_hand("open")


@pytest.fixture(scope="session")
def open_model(open_asset):
    from regiongrasp_cli.hand import HandModel

    return HandModel(open_asset)


@pytest.fixture(scope="session")
def mano_file(tmp_path_factory):
    """A synthetic MANO_RIGHT.pkl on disk, and its fields as plain arrays."""
    from synthetic_mano import synthetic_mano_bytes

    data, fields = synthetic_mano_bytes()
    path = tmp_path_factory.mktemp("mano") / "MANO_RIGHT.pkl"
    path.write_bytes(data)
    return path, fields
