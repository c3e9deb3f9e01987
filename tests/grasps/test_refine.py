"""--refine: the synthesiser's energy goes down from the sampled hands, penetration does not
grow, the thumb stays in the region, and the files carry the hands before and after."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
from regiongrasp_cli.grasps.refine import RefineConfig, object_scene, refine_grasps, thumb_targets
from regiongrasp_cli.grasps.sampler import GraspSampler

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MUG = EXAMPLES / "mug.obj"
MUG_CENTRE = (0.0, -0.04, 0.045)
runner = CliRunner()


@pytest.fixture(scope="module")
def sampled():
    """Four grasps of the bundled weights on the mug (real grasps near the surface)."""
    sampler = GraspSampler.load(device="cpu")
    grasps = generate([MUG], [RegionRequest(center=MUG_CENTRE)], sampler, GenerateOptions(num_grasps=4, seed=3))[0][2]
    return sampler, grasps


@pytest.fixture(scope="module")
def refined(sampled):
    from regiongrasp_cli.fitting.hand import FitHand

    sampler, grasps = sampled
    # The default 40 steps: after 10, a hand can still be on its way back to the region (v5's
    # seed-3 hands 1 and 3: 7 -> 11 and 4 -> 12 mm from it at step 10, 3 and 7 mm at step 40).
    return refine_grasps(grasps, FitHand.from_asset(sampler.asset), RefineConfig())


def _pulp_in_region(grasps) -> np.ndarray:
    pulp = grasps.vertex_sets["thumb_pulp"]
    pts = grasps.obj.points_model
    nearest = np.linalg.norm(grasps.vertices[:, pulp].mean(1)[:, None] - pts[None], axis=-1).argmin(1)
    return np.isin(nearest, grasps.region.point_ids)


def test_refinement_lowers_the_energy_and_not_the_penetration(refined):
    grasps, info = refined
    assert np.all(info.energy_after <= info.energy_before + 1e-4)
    assert info.energy_after.mean() < 0.9 * info.energy_before.mean()
    from regiongrasp_cli.geometry.distance import signed_distance

    obj = grasps.obj
    mesh_v = obj.mesh.vertices_m - obj.frame.offset
    depth = lambda v: np.clip(-signed_distance(v.reshape(-1, 3), mesh_v, obj.mesh.faces), 0, None)  # noqa: E731
    before = depth(grasps.unrefined.vertices.astype(np.float64)).reshape(len(grasps), -1).max(1)
    after = depth(grasps.vertices.astype(np.float64)).reshape(len(grasps), -1).max(1)
    assert after.mean() <= before.mean() + 1e-4, (before, after)


def test_thumb_stays_in_the_region(refined):
    grasps, info = refined
    assert np.isin(info.target_ids, grasps.region.point_ids).all()
    assert _pulp_in_region(grasps).sum() >= _pulp_in_region(grasps.unrefined).sum()
    # Held near its target: a thumb that starts on it (the screened samples of generate's
    # default, 1-4 mm from it) may give a millimetre or two to the contact and penetration
    # terms (v9, seed 3: 3.1 -> 3.9 mm mean), one sampled off it is pulled back.
    assert info.terms_after["thumb"].mean() <= info.terms_before["thumb"].mean() + 0.002
    assert info.terms_after["thumb"].max() <= max(0.01, info.terms_before["thumb"].max())


def test_refined_parameters_pose_the_refined_hands(sampled, refined):
    import torch

    sampler, _ = sampled
    grasps, _ = refined
    t = lambda x: torch.as_tensor(x)  # noqa: E731
    out = sampler.hand_model(global_orient=t(grasps.global_orient), hand_pose=t(grasps.hand_pose),
                             betas=t(grasps.betas), transl=t(grasps.transl))
    np.testing.assert_allclose(out.vertices.numpy(), grasps.vertices, atol=2e-5)
    assert grasps.meta["refine"]["steps"] == RefineConfig().steps and len(grasps.unrefined) == len(grasps)


def test_zero_steps_keep_the_sampled_hands(sampled):
    _, grasps = sampled
    refined, info = refine_grasps(grasps, config=RefineConfig(steps=0), scene=object_scene(grasps))
    np.testing.assert_allclose(refined.vertices, grasps.vertices, atol=2e-5)
    np.testing.assert_allclose(info.energy_after, info.energy_before, rtol=1e-4)


def test_thumb_targets_are_the_nearest_region_points():
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], float)
    centres = np.array([[2.9, 0, 0], [0.1, 0, 0]])
    assert thumb_targets(centres, pts, np.array([1, 2])).tolist() == [2, 1]


def test_negative_steps_are_refused():
    with pytest.raises(InputError, match="--refine-steps"):
        RefineConfig(steps=-1)


def test_cli_refine_reports_before_and_after(tmp_path, random_weights):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "2", "--refine",
                                 "--refine-steps", "3", "--metrics", "full", "--no-simulate", "--weights", str(random_weights),
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = np.load(out / "grasps.npz")
    assert data["before_refine_vertices"].shape == data["vertices"].shape == (2, 1609, 3)
    assert not np.allclose(data["before_refine_vertices"], data["vertices"])
    doc = json.loads((out / "grasps.json").read_text())
    assert doc["refine"]["steps"] == 3 and doc["refine"]["energy_mean_after"] <= doc["refine"]["energy_mean_before"]
    assert "iv_cm3" in doc["grasps"][0]["metrics"] and "iv_cm3" in doc["grasps"][0]["before_refine"]["metrics"]
    report = json.loads((out / "report.json").read_text())
    assert len(report["before_refine"]["grasps"]) == 2 and "numbers" in report["before_refine"]["summary"]
    before = [r["iv_cm3"] for r in report["before_refine"]["grasps"]]
    assert before == [g["before_refine"]["metrics"]["iv_cm3"] for g in doc["grasps"]]
    assert "## Before refinement and after" in (out / "report.md").read_text()


def test_a_thumb_on_the_region_is_not_taken_off_it(sampled, monkeypatch):
    """An energy step that lowers the energy but moves the thumb pulp 2 cm from its target
    is refused for the hands whose thumb was on it (within tolerances.CONTACT_M)."""
    import torch

    from regiongrasp_cli.fitting import optimise
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.tolerances import CONTACT_M

    def away(hand, scene, go, hp, tr, *args, **kwargs):
        shift = torch.tensor([0.02, 0.0, 0.0])
        terms = {"thumb": torch.full((go.shape[0],), 0.02)}
        return optimise.OptimResult(global_orient=go, hand_pose=hp, transl=tr + shift, energy=torch.full((go.shape[0],), -1e9),
                                    history=torch.zeros(1), terms=terms, seconds=0.0)

    sampler, grasps = sampled
    monkeypatch.setattr(optimise, "optimise_grasps", away)
    from dataclasses import replace

    # the thumb rule alone (a 2 cm shift also fails the screen, which keep_screened guards)
    config = replace(RefineConfig(), keep_screened=False)
    refined, info = refine_grasps(grasps, FitHand.from_asset(sampler.asset), config)
    on = info.terms_before["thumb"] <= CONTACT_M
    assert on.any() and (~on).any(), info.terms_before["thumb"]  # the fixture has both kinds
    assert (info.kept_sampled == on).all()
    np.testing.assert_array_equal(refined.transl[on], grasps.transl[on])
    assert not np.allclose(refined.transl[~on], grasps.transl[~on])


@pytest.fixture(scope="module")
def eight_on_the_mug(sampled):
    """Eight screened grasps on the mug, seed 0: refining two of them (v17) loses the screen."""
    sampler, _ = sampled
    grasps = generate([MUG], [RegionRequest(center=MUG_CENTRE)], sampler, GenerateOptions(num_grasps=8, seed=0))[0][2]
    return sampler, grasps


@pytest.mark.parametrize("keep_screened", [True, False])
def test_a_hand_that_passes_the_screen_still_passes_it_refined(eight_on_the_mug, keep_screened):
    from dataclasses import replace

    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.grasps.refine import screen_passing

    sampler, grasps = eight_on_the_mug
    config = replace(RefineConfig(), keep_screened=keep_screened)
    refined, info = refine_grasps(grasps, FitHand.from_asset(sampler.asset), config)
    was = screen_passing(grasps, grasps.vertices)
    now = screen_passing(grasps, refined.vertices)
    assert was.all()  # generate's screened grasps
    if keep_screened:
        assert now[was].all()
        assert info.screen_kept.any()  # the rule had something to do here
        assert np.array_equal(refined.hand_pose[info.screen_kept], grasps.hand_pose[info.screen_kept])
        assert info.kept_sampled[info.screen_kept].all()
    else:  # what the rule guards against: refined hands that no longer pass
        assert not now.all()
        assert not info.screen_kept.any()
