"""Shared fixtures: small meshes written by trimesh into a temporary folder."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh


@pytest.fixture
def box_mesh() -> trimesh.Trimesh:
    """An 8 x 6 x 4 cm box centred at (0.1, 0.2, 0.3) m: off the origin on purpose."""
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.04))
    box.apply_translation((0.1, 0.2, 0.3))
    return box


@pytest.fixture
def sphere_mesh() -> trimesh.Trimesh:
    """A 4 cm radius icosphere at the origin."""
    return trimesh.creation.icosphere(subdivisions=4, radius=0.04)


@pytest.fixture
def box_obj(tmp_path, box_mesh):
    path = tmp_path / "box.obj"
    box_mesh.export(path)
    return path


@pytest.fixture
def tube_obj(tmp_path):
    """A 1 cm thick tube (outer radius 4 cm): its walls are closer than a patch is wide."""
    path = tmp_path / "tube.obj"
    trimesh.creation.annulus(0.03, 0.04, 0.1).export(path)
    return path


def surface_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    return trimesh.proximity.closest_point(mesh, points)[1]
