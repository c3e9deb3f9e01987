"""Fixtures of the bad-input tables (tests/reliability/bad_inputs.py): what they share, each
case's folders, and BAD_INPUTS.md written at the end of a session that ran every row."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.reliability.bad_inputs import Env, build_shared, table, tiny_hand_spec


@pytest.fixture(scope="session")
def shared(tmp_path_factory):
    """Tiny weights, a generate run, a tiny dataset and a training checkpoint, built once."""
    root = tmp_path_factory.mktemp("shared")
    return {**build_shared(root), "cache": root / "cache"}


@pytest.fixture
def env(shared, tmp_path, monkeypatch):
    """One case's input and output folders; caches in the shared folder and the tiny hand of
    the shared training run in place for this case only."""
    from regiongrasp_cli.train import handspec

    monkeypatch.setenv("REGIONGRASP_CACHE", str(shared["cache"]))
    monkeypatch.setattr(handspec, "load_hand_spec", tiny_hand_spec)
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    e = Env(inputs=tmp_path / "in", outs=tmp_path / "out", monkeypatch=monkeypatch, cleanups=[],
            **{k: v for k, v in shared.items() if k != "cache"})
    yield e
    for undo in reversed(e.cleanups):
        undo()


@pytest.fixture(scope="session", autouse=True)
def write_bad_inputs_table():
    """With BAD_INPUTS_TABLE=path, write what every row gave once all of them have run."""
    yield
    target = os.environ.get("BAD_INPUTS_TABLE")
    text = table() if target else None
    if text is not None:
        Path(target).write_text(text)
