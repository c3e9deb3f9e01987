from pathlib import Path

import pytest
import trimesh

from regiongrasp_cli.objects.io import export_mesh
from regiongrasp_cli.objects.library import load_mesh

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name,object_id", [("mug", "mug-0000"), ("bottle", "bottle-0001"), ("box", "box-0005")])
def test_committed_examples_are_what_the_library_makes(tmp_path, name, object_id):
    committed = EXAMPLES / f"{name}.obj"
    fresh = export_mesh(load_mesh(object_id), tmp_path / f"{name}.obj")
    assert fresh.read_bytes() == committed.read_bytes(), f"regenerate with: regiongrasp objects export {object_id} {committed}"
    mesh = trimesh.load(committed, force="mesh")
    assert mesh.is_watertight and mesh.volume > 0 and len(mesh.faces) <= 5000
