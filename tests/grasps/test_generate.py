"""generate end to end with small random weights: files, JSON schema, seeds, frames, errors."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
from regiongrasp_cli.grasps.sampler import GraspSampler

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MUG = EXAMPLES / "mug.obj"
runner = CliRunner()


@pytest.fixture(scope="module")
def sampler(random_weights):
    return GraspSampler.load(random_weights, device="cpu")


def test_cli_writes_a_consistent_run(tmp_path, random_weights):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "4",
                                 "--weights", str(random_weights), "--out", str(out), "--json", "--metrics", "full",
                                 "--no-simulate"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["runs"][0]["num_grasps"] == 4
    assert "CR (%)" in summary["runs"][0]["metrics"]
    report = json.loads((out / "report.json").read_text())
    assert len(report["grasps"]) == 4 and report["inputs"][0]["folder"] == "run"
    assert (out / "report.md").is_file()
    doc = json.loads((out / "grasps.json").read_text())
    for key in ("tool", "version", "command", "seed", "mesh", "hand", "region", "grasps"):
        assert key in doc
    assert doc["mesh"]["sha256"] and doc["hand"]["num_vertices"] == 1609
    assert len(doc["hand"]["thumb_pulp_vertex_ids"]) > 0
    g0 = doc["grasps"][0]
    assert [len(g0[k]) for k in ("global_orient", "hand_pose", "betas", "transl")] == [3, 45, 10, 3]
    assert 0.0 <= g0["metrics"]["cr"] <= 1.0 and "iv_cm3" in g0["metrics"]
    data = np.load(out / "grasps.npz")
    assert data["vertices"].shape == (4, 1609, 3)
    assert sorted(p.name for p in (out / "hands").iterdir()) == [f"grasp_{i:03d}.obj" for i in range(4)]
    # The parameters in the files pose the hand that the files show.
    import torch

    from regiongrasp_cli.hand import HandModel, load_hand

    hand = HandModel(load_hand("open"))
    t = lambda k: torch.as_tensor(data[k][:1])  # noqa: E731
    posed = hand(global_orient=t("global_orient"), hand_pose=t("hand_pose"), betas=t("betas"), transl=t("transl"))
    np.testing.assert_allclose(posed.vertices[0].numpy(), data["vertices"][0], atol=2e-4)


def test_same_seed_same_grasps_other_seed_other_grasps(sampler):
    regions = [RegionRequest(center=(0.0, -0.04, 0.045))]
    a = generate([MUG], regions, sampler, GenerateOptions(num_grasps=3, seed=1))[0][2]
    b = generate([MUG], regions, sampler, GenerateOptions(num_grasps=3, seed=1))[0][2]
    c = generate([MUG], regions, sampler, GenerateOptions(num_grasps=3, seed=2))[0][2]
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert not np.allclose(a.vertices, c.vertices)


def test_a_translated_mesh_gives_translated_grasps(tmp_path, sampler):
    shift = np.array([0.3, -0.2, 0.1])
    moved = tmp_path / "moved.obj"
    trimesh.load(MUG, process=False).apply_translation(shift).export(moved)
    opts = GenerateOptions(num_grasps=3, seed=0)
    a = generate([MUG], [RegionRequest(center=(0.0, -0.04, 0.045))], sampler, opts)[0][2]
    b = generate([moved], [RegionRequest(center=tuple(np.array([0.0, -0.04, 0.045]) + shift))], sampler, opts)[0][2]
    np.testing.assert_allclose(b.vertices_file(), a.vertices_file() + shift, atol=1e-5)
    np.testing.assert_array_equal(a.region.patch_ids, b.region.patch_ids)


def test_units_map_back_to_the_file(tmp_path, sampler):
    cm = tmp_path / "mug_cm.obj"
    trimesh.load(MUG, process=False).apply_scale(100).export(cm)
    a = generate([MUG], [RegionRequest(point_index=5)], sampler, GenerateOptions(num_grasps=2))[0][2]
    b = generate([cm], [RegionRequest(point_index=5)], sampler, GenerateOptions(num_grasps=2, units="cm"))[0][2]
    np.testing.assert_allclose(b.vertices_file(), a.vertices_file() * 100, atol=2e-3)


def test_several_meshes_and_centres_in_one_call(tmp_path, random_weights):
    csv = tmp_path / "centres.csv"
    csv.write_text("x,y,z\n0,-0.04,0.045\n0,0,0\n")
    out = tmp_path / "many"
    result = runner.invoke(app, ["generate", str(MUG), str(EXAMPLES / "box.obj"), "--centers-csv", str(csv), "-n", "2",
                                 "--weights", str(random_weights), "--out", str(out), "--no-metrics"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["box_r00", "box_r01", "mug_r00", "mug_r01"]


@pytest.mark.parametrize(
    "args,message",
    [
        (["--center", "5,5,5"], "from the surface"),
        (["--center", "0,0"], "needs 3"),
        (["-n", "0", "--center", "0,0,0"], "-n/--num-grasps must be 1..10000"),
        (["--point-index", "999999"], "out of range"),
        ([], "give a region"),
        (["--center", "0,0,0", "--hand", "left"], "--hand"),
        (["--center", "0,0,0", "--device", "tpu"], "--device"),
        (["--center", "0,0,0", "--units", "in"], "--units"),
        (["--center", "0,0,0", "--centers-csv", "/nonexistent.csv"], "not found"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, random_weights, args, message):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), *args, "--weights", str(random_weights), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_weights_that_are_not_a_model_are_refused(tmp_path):
    from safetensors.torch import save_file
    import torch

    bad = tmp_path / "other.safetensors"
    save_file({"x": torch.zeros(2)}, str(bad), metadata={"holds": "something else"})
    truncated = tmp_path / "cut.safetensors"
    truncated.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":")
    for path, message in ((bad, "does not hold RegionGrasp-CVAE"), (truncated, "not a readable safetensors")):
        result = runner.invoke(app, ["generate", str(MUG), "-c", "0,0,0", "--weights", str(path), "--out", str(tmp_path / "o")])
        assert result.exit_code == 2 and message in result.stderr, result.output


def test_preview_draws_a_sheet_and_embeds_it_in_the_report(tmp_path, random_weights):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "2", "--no-simulate",
                                 "--preview", "--weights", str(random_weights), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "sheet.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "![contact sheet](sheet.png)" in (out / "report.md").read_text()
    assert (out / "viewer.html").is_file()


def _heavy_modules_after_generate(tmp_path, weights, flags: tuple[str, ...], modules: tuple[str, ...],
                                  env_extra: dict) -> list[str]:
    """Run `regiongrasp generate mug -n 2 FLAGS` in a fresh interpreter; which of `modules` it imported."""
    import os
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from regiongrasp_cli.cli import main\n"
        f"sys.argv = ['regiongrasp', 'generate', {str(MUG)!r}, '--center', '0,-0.04,0.045', '-n', '2',\n"
        f"            '--out', {str(tmp_path / 'run')!r}, '--weights', {str(weights)!r}, *{list(flags)!r}]\n"
        "try:\n    main()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
        f"print(sorted(m for m in {modules!r} if m in sys.modules))\n"
    )
    src = str(Path(__file__).resolve().parents[2] / "src")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH", "")) if p),
           "OMP_NUM_THREADS": "1", **env_extra}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=180)
    assert done.returncode == 0, done.stderr[-2000:]
    import ast

    return ast.literal_eval(done.stdout.strip().splitlines()[-1])  # the printed list of names


def test_generate_without_metrics_does_not_import_trimesh(tmp_path, random_weights):
    """Start-up budget (issue 10): trimesh and networkx cost ~0.2-0.4 s to import; a plain
    `generate --no-metrics` reads, samples, places the region and writes without them."""
    assert _heavy_modules_after_generate(tmp_path, random_weights, ("--no-metrics",),
                                         ("trimesh", "networkx", "matplotlib", "pybullet"), {}) == []
    assert (tmp_path / "run" / "scene.glb").is_file() and (tmp_path / "run" / "viewer.html").is_file()


@pytest.mark.parametrize("flags", [(), ("--metrics", "full", "--no-simulate", "--no-grip")], ids=["quick", "full-no-sim"])
def test_generate_metrics_import_neither_trimesh_nor_matplotlib(tmp_path, random_weights, flags):
    """The metrics (the default quick report, and the full one) read generate's own object.obj
    with numpy and draw the histograms with Pillow: trimesh (~0.3 s) and matplotlib (~1 s) stay
    out (with the simulations, the displacement and the grip test, trimesh stays out once the
    object's shape is in the user cache: tests/metrics/test_fast_paths.py); the quick report
    imports no pybullet either."""
    modules = ("trimesh", "networkx", "matplotlib") + (("pybullet",) if not flags else ())
    assert _heavy_modules_after_generate(tmp_path, random_weights, flags, modules,
                                         {"REGIONGRASP_CACHE": str(tmp_path / "cache")}) == []
    run = tmp_path / "run"
    assert (run / "report.json").is_file() and (run / "report_histograms.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_long_object_is_resampled_within_reach_of_the_region(tmp_path, random_weights):
    """A 40 cm rod with the region at one end: the model's cloud is the surface within the
    reach (default 15 cm), grasps.json says so; --reach-cm 0 gives the whole rod."""
    rod = tmp_path / "rod.obj"
    trimesh.creation.box((0.4, 0.03, 0.03)).export(rod)
    clouds, centres = {}, {}
    for reach in (None, "0", "10"):
        out = tmp_path / f"run-{reach}"
        args = ["generate", str(rod), "--center", "0.2,0,0", "-n", "2", "--weights", str(random_weights),
                "--out", str(out), "--metrics", "none", *([] if reach is None else ["--reach-cm", reach])]
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        doc = json.loads((out / "grasps.json").read_text())
        clouds[reach] = np.load(out / "grasps.npz")["object_points"]
        centres[reach] = np.asarray(doc["region"]["center"])  # the crop's centre: the resampled point it snapped to
        assert doc["region"]["points_within_m"] == {None: 0.15, "0": None, "10": 0.1}[reach]
    assert np.linalg.norm(clouds[None] - centres[None], axis=1).max() <= 0.15 + 1e-3  # about the first snap, 1 mm from the second
    assert np.linalg.norm(clouds["10"] - centres["10"], axis=1).max() <= 0.10 + 1e-3
    assert clouds["0"][:, 0].min() < -0.19  # the whole rod, both ends


@pytest.mark.parametrize("reach", ["2", "nan", "-1", "inf"])
def test_a_reach_out_of_bounds_is_refused(tmp_path, random_weights, reach):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "2", "--weights",
                                 str(random_weights), "--out", str(out), "--reach-cm", reach])
    assert result.exit_code == 2 and "--reach-cm must be 0" in result.output
    assert not out.exists()
