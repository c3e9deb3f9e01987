"""Keep the metrics' on-disk caches (object occupancy grids) inside each test's tmp folder."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "cache"))
