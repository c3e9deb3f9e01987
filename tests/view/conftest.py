"""A real output folder (the mug, a side-wall region, open-hand pinches), built once per session."""

from __future__ import annotations

import shutil

import pytest

from tests.view.folder import make_output_folder

NUM_GRASPS = 5


@pytest.fixture(scope="session")
def run_folder(tmp_path_factory):
    """A pristine generate output folder; copy it (run_copy) before changing anything in it."""
    return make_output_folder(tmp_path_factory.mktemp("view") / "run", k=NUM_GRASPS)


@pytest.fixture(scope="session")
def run_scene(run_folder):
    from regiongrasp_cli.view.scene import load_view_scene

    return load_view_scene(run_folder)


@pytest.fixture
def run_copy(run_folder, tmp_path):
    return shutil.copytree(run_folder, tmp_path / "run")
