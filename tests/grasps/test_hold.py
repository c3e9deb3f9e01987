"""--hold: the grasps it counts as held pass the metrics' grip test; the order it keeps; refusals."""

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.grasps.batch import BatchOptions
from regiongrasp_cli.grasps.hold import hold_order

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
MUG_CENTRE = (0.01, 0.02, 0.05)  # the README's example
runner = CliRunner()


def test_held_come_first_then_screened_then_closest_failures():
    held = np.array([0, 0, 1, 0, 1, 0, 0], bool)
    passed = np.array([0, 1, 1, 0, 1, 1, 0], bool)
    score = np.array([0.1, 0, 0, 0.9, 0, 0, np.nan])
    assert hold_order(held, passed, score, 7).tolist() == [2, 4, 1, 5, 3, 0, 6]
    assert hold_order(held, passed, score, 3).tolist() == [2, 4, 1]


def test_grasps_counted_as_held_hold_in_the_metrics():
    """Bundled weights on the example mug: the first screen.grip.held grasps are those the
    metrics' own grip test finds held (same test, same frame, same object parts)."""
    import regiongrasp_cli as rg

    model = rg.load_model(threads=1)
    r = model.generate(MUG, center=MUG_CENTRE, n=3, seed=0, hold=True, metrics="full", simulate=False)
    grip = r.meta["screen"]["grip"]
    assert 1 <= grip["held"] <= grip["tested"]
    assert r.metrics["grip_success"][: grip["held"]].all()
    assert r.meta["screen"]["drawn"] == 3 * 32


def test_hold_refuses_a_point_cloud(random_weights):
    import regiongrasp_cli as rg

    model = rg.load_model(random_weights, device="cpu", threads=1)
    points = np.random.default_rng(0).normal(size=(3000, 3)) * 0.03
    with pytest.raises(InputError, match="--hold needs a triangle mesh"):
        model.generate((points, None), center=tuple(points[0]), n=2, hold=True)


def test_hold_draws_its_own_oversample_within_the_limit():
    BatchOptions(num_grasps=20, hold=True).check()
    assert BatchOptions(num_grasps=20, hold=True).generate_options().oversample == 32
    assert BatchOptions(num_grasps=20, hold=True, oversample=4).generate_options().oversample == 4
    with pytest.raises(InputError, match="--oversample 32"):
        BatchOptions(num_grasps=4000, hold=True).check()


def test_cli_hold_writes_the_count(tmp_path):
    import json

    out = tmp_path / "o"
    result = runner.invoke(app, ["generate", str(MUG), "--center", ",".join(map(str, MUG_CENTRE)), "-n", "2",
                                 "--hold", "--oversample", "8", "--no-metrics", "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    screen = json.loads((out / "grasps.json").read_text())["screen"]
    assert screen["drawn"] == 16 and 0 <= screen["grip"]["held"] <= screen["grip"]["tested"]


def test_cli_hold_refuses_a_point_cloud_before_writing(tmp_path):
    """A batch whose second mesh is a point cloud fails on one line and writes no folder."""
    import trimesh

    cloud = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).normal(size=(3000, 3)) * 0.03).export(cloud)
    out = tmp_path / "runs"
    result = runner.invoke(app, ["generate", str(MUG), str(cloud), "--center", ",".join(map(str, MUG_CENTRE)),
                                 "-n", "2", "--hold", "--no-metrics", "--out", str(out), "--quiet"])
    assert result.exit_code != 0
    assert "cloud.ply: --hold needs a triangle mesh" in result.output
    assert "Traceback" not in result.output and not out.exists()


def test_hold_draws_rounds_of_the_screen_oversample_as_given_then_turned(random_weights):
    from regiongrasp_cli.grasps.frames import redraw_turn
    from regiongrasp_cli.grasps.generate import hold_draws, redraw_seed, round_draws
    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.grasps.screen import DEFAULT_OVERSAMPLE
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region

    sampler = GraspSampler.load(random_weights, device="cpu")
    obj = prepare_object(MUG)
    region = select_region(obj, center=MUG_CENTRE)
    calls = []
    sample = sampler.sample

    def recorded(o, r, num, seed=0, mask_region=False, turn=None):
        calls.append((num, seed, turn))
        return sample(o, r, num, seed=seed, mask_region=mask_region, turn=turn)

    sampler.sample = recorded
    drawn = hold_draws(sampler, obj, region, 2, 3 * DEFAULT_OVERSAMPLE + 1, seed=4)  # 3 full rounds and 2 draws
    assert len(drawn.vertices) == 2 * (3 * DEFAULT_OVERSAMPLE + 1)
    assert [c[0] for c in calls] == [2 * DEFAULT_OVERSAMPLE] * 3 + [2]
    assert [c[1] for c in calls] == [4] + [redraw_seed(4, r) for r in (1, 2, 3)]
    assert calls[0][2] is None and calls[3][2] is None  # as given, then long axis up, down, as given
    np.testing.assert_allclose(calls[1][2], redraw_turn(obj.points_model, 1))
    np.testing.assert_allclose(calls[2][2], redraw_turn(obj.points_model, 2))
    second = round_draws(sampler, obj, region, 2 * DEFAULT_OVERSAMPLE, 4, 1)
    np.testing.assert_allclose(drawn.vertices[2 * DEFAULT_OVERSAMPLE:4 * DEFAULT_OVERSAMPLE], second.vertices, atol=1e-3)
