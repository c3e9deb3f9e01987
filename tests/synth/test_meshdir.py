"""`regiongrasp synth --mesh-dir`: a folder of the user's meshes synthesised into a dataset."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app

SMALL = ["--grasps-per-object", "1", "--batch-size", "4", "--steps", "10", "--targets", "4",
         "--max-candidates-factor", "4"]


def _synth(out, mesh_dir, *extra):
    """synth on `mesh_dir`, whose meshes are in cm."""
    return CliRunner().invoke(app, ["synth", "--out", str(out), "--mesh-dir", str(mesh_dir), "--units", "cm",
                                    *SMALL, *extra])


@pytest.fixture
def mesh_dir(tmp_path, monkeypatch):
    """A box (OBJ, in cm) and a cylinder (STL), beside a file that is no mesh."""
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "meshes"
    folder.mkdir()
    trimesh.creation.box((5.0, 7.0, 9.0)).export(folder / "box.obj")
    trimesh.creation.cylinder(radius=3.0, height=10.0, sections=24).export(folder / "can.stl")
    (folder / "notes.txt").write_text("not a mesh")
    return folder


def test_each_mesh_becomes_an_object_of_the_dataset(mesh_dir, tmp_path):
    from regiongrasp_cli.dataset.format import read_grasp_dataset
    from regiongrasp_cli.train.dataset import object_clouds_loader

    out = tmp_path / "ds"
    result = _synth(out, mesh_dir, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout[result.stdout.index("{"):])
    assert summary["objects"] == 2 and summary["done_before"] == 0
    data = read_grasp_dataset(out)
    manifest = data.manifest
    assert manifest["objects"] == {"box": "meshes/box.obj", "can": "meshes/can.obj"}
    assert manifest["made"]["mesh_dir"] == str(mesh_dir) and manifest["made"]["split"] is None
    assert manifest["made"]["objects"] == ["box", "can"] and manifest["made"]["units"] == "cm"
    assert set(data.arrays["object_id"]) <= {"box", "can"}
    solid = trimesh.load(out / "meshes" / "box.obj", force="mesh")
    assert solid.is_watertight and np.allclose(sorted(solid.extents), [0.05, 0.07, 0.09], atol=1e-6)  # cm -> m
    points, _ = object_clouds_loader(out, manifest, 256)("can")  # training reads the copied solid
    assert points.shape == (256, 3) and np.abs(points).max() < 0.06
    again = _synth(out, mesh_dir, "--json")  # a rerun resumes
    assert again.exit_code == 0 and json.loads(again.stdout[again.stdout.index("{"):])["done_before"] == 2
    trimesh.creation.box((6.0, 7.0, 9.0)).export(mesh_dir / "box.obj")  # a mesh changed under the dataset
    changed = _synth(out, mesh_dir)
    assert changed.exit_code == 2 and "box.obj changed since" in changed.stderr


def _one_line_error(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in result.output
    return lines[0]


@pytest.mark.parametrize("name, text", [
    ("cloud.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "end_header\n0 0 0\n5 0 0\n0 5 0\n"),
    ("sheet.obj", "v 0 0 0\nv 5 0 0\nv 0 5 0\nv 5 5 0\nf 1 2 3\nf 2 4 3\n"),  # no solid to be made
])
def test_a_bad_mesh_stops_the_run_naming_it_before_anything_is_written(mesh_dir, tmp_path, name, text):
    (mesh_dir / name).write_text(text)
    line = _one_line_error(_synth(tmp_path / "ds", mesh_dir))
    assert name in line
    assert not (tmp_path / "ds").exists()


def test_mesh_dir_options_that_do_not_fit_are_refused(mesh_dir, tmp_path):
    assert "--split" in _one_line_error(_synth(tmp_path / "ds", mesh_dir, "--split", "train"))
    assert "--mesh-dir" in _one_line_error(CliRunner().invoke(app, ["synth", "--out", str(tmp_path / "ds"),
                                                                   "--units", "cm"]))
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no mesh files" in _one_line_error(_synth(tmp_path / "ds", empty))
    assert "not a folder" in _one_line_error(_synth(tmp_path / "ds", tmp_path / "missing"))
    trimesh.creation.box((5.0, 5.0, 5.0)).export(mesh_dir / "box.stl")
    assert "box.obj and box.stl" in _one_line_error(_synth(tmp_path / "ds", mesh_dir))
    assert not (tmp_path / "ds").exists()
