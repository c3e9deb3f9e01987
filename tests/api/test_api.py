"""The Python API against the CLI: the same grasps for the same seed, from a file and from
arrays; a vertex-index region; the folder `Result.write` makes reads back; the model loads once."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

import regiongrasp_cli as rg
from regiongrasp_cli.cli import app
from regiongrasp_cli.mesh import load_mesh

ROOT = Path(__file__).resolve().parents[2]
MUG = ROOT / "examples" / "mug.obj"
CENTRE = (0.0, -0.04, 0.045)
PARAMS = ("global_orient", "hand_pose", "betas", "transl", "vertices")
runner = CliRunner()
pytestmark = pytest.mark.filterwarnings("ignore:.*passed the screen")  # the tiny random weights rarely pass it


def _cli(out: Path, weights: Path, *args: str) -> Path:
    result = runner.invoke(app, ["generate", str(MUG), "--weights", str(weights), "--out", str(out), "--seed", "3",
                                 "-n", "3", *args])
    assert result.exit_code == 0, result.output
    return out


def _rows(folder: Path) -> list[dict]:
    """report.json's per-grasp rows without the timings and the folder's name."""
    rows = json.loads((folder / "report.json").read_text())["grasps"]
    return [{k: v for k, v in r.items() if k not in ("timings", "run")} for r in rows]


def test_path_and_arrays_give_the_cli_grasps(tmp_path, model, random_weights):
    cli = np.load(_cli(tmp_path / "cli", random_weights, "--center", "0,-0.04,0.045") / "grasps.npz")
    loaded = load_mesh(MUG)
    surface = trimesh.load(MUG, process=False)
    for mesh in (MUG, str(MUG), (loaded.vertices, loaded.faces), (surface.vertices, surface.faces), surface):
        result = model.generate(mesh, center=CENTRE, n=3, seed=3)
        assert len(result) == 3
        for name in PARAMS:
            np.testing.assert_array_equal(getattr(result, name).astype(np.float32), cli[name], err_msg=name)
        np.testing.assert_array_equal(result.faces, cli["faces"])
        np.testing.assert_array_equal(result.region.point_ids, cli["region_point_ids"])
        np.testing.assert_allclose(result.object_points, cli["object_points"], atol=1e-6)
    assert model.generate(MUG, center=CENTRE, n=3, seed=4).hand_pose.tolist() != result.hand_pose.tolist()


def test_write_makes_the_cli_folder(tmp_path, model, random_weights):
    cli = _cli(tmp_path / "cli", random_weights, "--center", "0,-0.04,0.045")
    result = model.generate(MUG, center=CENTRE, n=3, seed=3)
    assert set(result.metrics) >= {"cr", "region_contact", "joint_limit_violation"}
    assert "iv_cm3" not in result.metrics  # the quick tier leaves it out
    out = result.write(tmp_path / "api")
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in cli.iterdir())
    a, b = np.load(out / "grasps.npz"), np.load(cli / "grasps.npz")
    assert sorted(a.files) == sorted(b.files)
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert _rows(out) == _rows(cli)
    np.testing.assert_array_equal(result.metrics["cr"], [r["cr"] for r in _rows(cli)])
    doc = json.loads((out / "grasps.json").read_text())
    assert doc["command"].startswith("python:") and doc["metrics_report"]["tier"] == "quick"


def test_written_folder_is_read_by_metrics_and_readers(tmp_path, model):
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.rundir.read import load_run

    out = model.generate(MUG, center=CENTRE, n=2, metrics="none").write(tmp_path / "run")
    assert not (out / "report.json").exists() and (out / "viewer.html").is_file()  # as --no-metrics
    assert load_run(out).num_grasps == 2
    done = runner.invoke(app, ["metrics", str(out), "--no-sim", "--no-grip"])
    assert done.exit_code == 0, done.output
    report = json.loads((out / "report.json").read_text())
    assert len(report["grasps"]) == 2 and report["grasps"][0]["iv_cm3"] is not None
    again = model.generate(MUG, center=CENTRE, n=2)
    with pytest.raises(InputError, match="already exists"):
        again.write(out)
    again.write(out, overwrite=True)  # a run folder may be replaced
    assert json.loads((out / "report.json").read_text())["tier"] == "quick"


def test_vertex_index_region(model, random_weights, tmp_path):
    loaded = load_mesh(MUG)
    result = model.generate(MUG, vertex=100, n=2, seed=1)
    np.testing.assert_allclose(result.region.requested_center, loaded.vertices[100])
    assert result.region.off_surface == 0.0
    assert np.linalg.norm(result.region.center - loaded.vertices[100]) < 0.01  # snapped to a nearby sample
    cli = np.load(_cli(tmp_path / "cli", random_weights, "--point-index", "100", "--no-metrics") / "grasps.npz")
    other = model.generate((loaded.vertices, loaded.faces), vertex=100, n=3, seed=3, metrics="none")
    np.testing.assert_array_equal(other.hand_pose, cli["hand_pose"])
    assert other.metrics == {}


def test_full_metrics_and_top_k(model):
    result = model.generate(MUG, center=CENTRE, n=4, top_k=2, simulate=False, grip=False)
    assert len(result) == 2 and sorted(result.ranking) == ["sample_index", "score"]
    assert result.ranking["score"][0] >= result.ranking["score"][1]
    assert {"iv_cm3", "depth_cm", "epsilon", "in_contact"} <= set(result.metrics)
    assert "gd_cm" not in result.metrics  # not simulated
    assert result.metrics["in_contact"].dtype == bool and result.metrics["iv_cm3"].shape == (2,)


def test_point_cloud_arrays(model):
    points = trimesh.load(MUG, process=False).sample(3000, seed=0)
    result = model.generate((points, None), center=CENTRE, n=2)
    assert result.vertices.shape[0] == 2 and "cr" in result.metrics and "region_contact" not in result.metrics


def test_the_model_is_loaded_once(monkeypatch, random_weights):
    import regiongrasp_cli.model.load as load

    calls = []
    real = load.load_trained
    monkeypatch.setattr(load, "load_trained", lambda *a, **k: calls.append(a) or real(*a, **k))
    model = rg.load_model(random_weights, device="cpu")
    a = model.generate(MUG, center=CENTRE, n=2, seed=0, metrics="none")
    b = model.generate(MUG, center=CENTRE, n=2, seed=1, metrics="none")
    assert len(calls) == 1 and a.grasp_set.hand_id == b.grasp_set.hand_id
    assert not np.array_equal(a.hand_pose, b.hand_pose)


def test_import_is_light():
    """`import regiongrasp_cli` (and its lazy API names' presence) costs neither numpy nor torch."""
    code = ("import sys, regiongrasp_cli as rg\nassert 'load_model' in dir(rg)\n"
            "print(sorted(m for m in ('numpy', 'torch', 'trimesh') if m in sys.modules))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
    with pytest.raises(AttributeError):
        rg.no_such_name  # noqa: B018


def test_example_script_runs(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
           "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "api_example.py"), str(tmp_path / "out")],
                          capture_output=True, text=True, env=env, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "10 grasps" in done.stdout and (tmp_path / "out" / "report.json").is_file()
