from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.objects.io import export_mesh
from regiongrasp_cli.objects.library import load_mesh

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
# The library's booleans come from manifold3d, whose triangulation of the same solid changes
# between releases (mug-0000: 3110 faces with 3.x, 3064 with 4.0), so the committed meshes are
# compared as shapes: the same solid within 10 micrometres, not the same bytes.
SURFACE_TOL_M = 1e-5


def _one_sided_distance(a: trimesh.Trimesh, b: trimesh.Trimesh, n: int = 2000) -> float:
    points, _ = trimesh.sample.sample_surface(a, n, seed=0)
    return float(np.abs(trimesh.proximity.signed_distance(b, points)).max())


@pytest.mark.parametrize("name,object_id", [("mug", "mug-0000"), ("bottle", "bottle-0001"), ("box", "box-0005")])
def test_committed_examples_are_what_the_library_makes(tmp_path, name, object_id):
    committed = trimesh.load(EXAMPLES / f"{name}.obj", force="mesh")
    fresh_path = export_mesh(load_mesh(object_id), tmp_path / f"{name}.obj")
    fresh = trimesh.load(fresh_path, force="mesh")
    hint = f"regenerate with: regiongrasp objects export {object_id} examples/{name}.obj"
    assert committed.is_watertight and committed.volume > 0 and len(committed.faces) <= 5000
    assert fresh.is_watertight, hint
    np.testing.assert_allclose(fresh.bounds, committed.bounds, atol=SURFACE_TOL_M, err_msg=hint)
    assert fresh.volume == pytest.approx(committed.volume, rel=1e-5), hint
    assert fresh.area == pytest.approx(committed.area, rel=1e-4), hint
    assert _one_sided_distance(fresh, committed) < SURFACE_TOL_M, hint
    assert _one_sided_distance(committed, fresh) < SURFACE_TOL_M, hint


def test_the_shape_check_sees_a_changed_solid(tmp_path):
    committed = trimesh.load(EXAMPLES / "mug.obj", force="mesh")
    moved = committed.copy()
    moved.vertices[moved.vertices[:, 2] > 0.08] += [0.0, 0.0, 0.0005]  # the rim raised by 0.5 mm
    assert _one_sided_distance(moved, committed) > SURFACE_TOL_M
