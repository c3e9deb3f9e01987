"""Screened sampling (`generate --oversample`): the check on known geometry, the choice, and
the pipeline with the tiny random weights."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate, redraw_seed
from regiongrasp_cli.grasps.sampler import GraspSampler
from regiongrasp_cli.grasps.screen import (
    MIN_EPSILON,
    PREFER_EPSILON,
    PREFER_REDRAWS,
    passing,
    preferred,
    MAX_DEPTH_M,
    MAX_GAP_M,
    MIN_OPPOSITION,
    REDRAWS,
    ScreenValues,
    contact_opposition,
    screen,
    screen_hands,
    screen_values,
)

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
runner = CliRunner()


def _plane(n: int = 21):
    """A 10 cm square of z = 0 (normals +z); the region is the points with x < 0."""
    g = np.linspace(-0.05, 0.05, n)
    xx, yy = np.meshgrid(g, g)
    points = np.stack([xx.ravel(), yy.ravel(), np.zeros(n * n)], 1)
    normals = np.tile([0.0, 0.0, 1.0], (n * n, 1))
    return points, normals, np.flatnonzero(points[:, 0] < -1e-9)


def _slab(n: int = 21, thickness: float = 0.05):
    """The plane's cloud as the top of a slab -thickness < z < 0, plus its bottom face (normals
    -z): a surface with opposite sides to grasp. Region: top points with x < 0."""
    top, up, region = _plane(n)
    bottom = top - np.array([0.0, 0.0, thickness])
    return np.concatenate([top, bottom]), np.concatenate([up, -up]), region


def test_screen_values_on_a_slab():
    points, normals, region = _slab()
    # Hand 0: "thumb" (vertices 0-1) 2 mm above the region, vertex 3 2 mm under the bottom face
    # (opposed contacts), vertex 2 3 cm up. Hand 1: thumb over the region but 2 cm up; hand 2:
    # thumb on the far side (x > 0) touching; hand 3: thumb on the region, one vertex 15 mm
    # below the top face (nearer the top than the bottom).
    hands = np.zeros((4, 4, 3))
    hands[:, :, 2] = 0.03
    hands[0, :2] = [[-0.03, 0.0, 0.002], [-0.02, 0.01, 0.002]]
    hands[0, 3] = [-0.02, 0.0, -0.052]
    hands[1, :2] = [[-0.03, 0.0, 0.02], [-0.02, 0.01, 0.02]]
    hands[2, :2] = [[0.03, 0.0, 0.001], [0.02, 0.01, 0.001]]
    hands[3, :2] = [[-0.03, 0.0, 0.001], [-0.02, 0.01, 0.001]]
    hands[3, 3] = [-0.01, 0.0, -0.015]
    v = screen_values(hands, np.array([0, 1]), points, normals, region)
    np.testing.assert_allclose(v.cr, [1.0, 1.0, 0.0, 1.0])
    np.testing.assert_allclose(v.gap, [0.002, 0.02, 0.001, 0.001], atol=1e-9)
    np.testing.assert_allclose(v.depth, [0.0, 0.0, 0.0, 0.015], atol=1e-9)
    # Only hand 0 touches both faces; the others touch the top alone (or nothing).
    np.testing.assert_allclose(v.opposition, [1.0, -1.0, -1.0, -1.0])
    result = screen(v, 1)
    assert result.passed.tolist() == [True, False, False, False] and result.kept.tolist() == [0]
    # Without the bottom contact hand 0 would pass every check but the opposition.
    one_sided = screen_values(hands[:1, :3], np.array([0, 1]), points, normals, region)
    assert one_sided.opposition[0] == -1.0 and not screen(one_sided, 1).passed[0]


def test_closure_check_on_a_slab():
    """Force closure (closure=True): a pinch of two pads spread over both faces of the slab is
    in closure and passes; two single opposite points pass the opposition check, yet their
    wrenches span less than 6-D (epsilon 0) and fail once closure is checked."""
    points, normals, region = _slab()
    pad = np.array([[0.0, 0.0], [0.015, 0.0], [0.0, 0.015], [0.015, 0.015]]) - 0.03
    hands = np.zeros((2, 8, 3))
    hands[:, :, 2] = 0.03  # spare vertices far above
    hands[0, :4, :2] = pad
    hands[0, :4, 2] = 0.001
    hands[0, 4:, :2] = pad
    hands[0, 4:, 2] = -0.051
    hands[1, :2] = [[-0.03, 0.0, 0.001], [-0.03, 0.0, 0.001]]
    hands[1, 2] = [-0.03, 0.0, -0.051]
    plain = screen_values(hands, np.array([0, 1]), points, normals, region)
    assert plain.epsilon is None and passing(plain).tolist() == [True, True]
    v = screen_values(hands, np.array([0, 1]), points, normals, region, closure=True)
    assert v.epsilon[0] > 0.01 and v.epsilon[1] == 0.0
    assert passing(v).tolist() == [True, False]
    kept = screen_hands(hands[::-1].copy(), np.array([0, 1]), points, normals, region, 1, closure=True)
    assert kept.kept.tolist() == [1] and kept.accepted == 1


def _values(epsilon, cr=None):
    """ScreenValues of hands that pass every geometric check, with these epsilons (and CRs)."""
    n = len(epsilon)
    cr = np.ones(n) if cr is None else np.asarray(cr, dtype=float)
    return ScreenValues(cr, np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n), np.asarray(epsilon, dtype=float))


def test_the_preferred_epsilon_comes_first_then_the_other_passing_hands():
    """Of six hands (draw order), two preferred (epsilon >= PREFER_EPSILON), two only in force
    closure, two failing (no closure; thumb off the region): keep 3 takes the two preferred
    and the first closure-only hand; keep 5 all four passing and the failure closest to
    passing; keep 2 the preferred alone."""
    weak = 0.5 * (MIN_EPSILON + PREFER_EPSILON)
    v = _values([weak, PREFER_EPSILON, 0.0, weak, 2 * PREFER_EPSILON, 0.3], cr=[1, 1, 1, 1, 1, 0.2])
    assert passing(v).tolist() == [True, True, False, True, True, False]
    assert preferred(v).tolist() == [False, True, False, False, True, False]
    r = screen(v, 3)
    assert r.kept.tolist() == [0, 1, 4] and r.accepted == 3 and r.preferred == 2
    r = screen(v, 5)
    assert r.kept.tolist() == [0, 1, 2, 3, 4] and r.accepted == 4 and r.preferred == 2
    r = screen(v, 2)
    assert r.kept.tolist() == [1, 4] and r.accepted == 2 and r.preferred == 2


def test_contact_opposition_is_the_most_opposed_pair_of_contact_normals():
    """Contacts (signed distance <= MAX_GAP_M) on faces at 0, 90 and 135 degrees: -cos 135 deg;
    a far-off vertex on the opposite face does not count."""
    a = np.radians(135.0)
    normals = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [np.cos(a), np.sin(a), 0.0], [-1.0, 0.0, 0.0]])
    nearest = np.array([[0, 1, 2, 3]])
    signed = np.array([[0.001, -0.003, MAX_GAP_M, 0.03]])
    np.testing.assert_allclose(contact_opposition(signed, nearest, normals), [-np.cos(a)])
    assert contact_opposition(signed[:, :1], nearest[:, :1], normals)[0] == -1.0  # one contact
    assert -np.cos(a) >= MIN_OPPOSITION > -np.cos(np.radians(90.0))  # 135 degrees passes, 90 does not


def test_overlap_counts_cloud_points_inside_the_hand():
    """A closed box 'hand' (2 x 2 x 2 cm, outward faces) around part of a plane's cloud: the
    cloud points more than 4 mm inside it count as overlap; the same box moved off the plane
    overlaps nothing."""
    import trimesh

    from regiongrasp_cli.grasps.screen import OVERLAP_MARGIN_M, overlap_counts

    box = trimesh.creation.box(extents=(0.02, 0.02, 0.02)).subdivide().subdivide()
    points, _, _ = _plane(41)  # 2.5 mm spacing
    inside = np.asarray(box.vertices)[None]
    away = inside + np.array([0.0, 0.0, 0.03])
    counts = overlap_counts(np.concatenate([inside, away]), np.asarray(box.faces), points, np.arange(len(box.vertices)))
    # Points of z = 0 with |x|, |y| < 1 cm - 4 mm are more than 4 mm inside the box.
    half = 0.01 - OVERLAP_MARGIN_M
    expected = int(((np.abs(points[:, 0]) < half - 1e-9) & (np.abs(points[:, 1]) < half - 1e-9)).sum())
    assert counts[1] == 0 and abs(counts[0] - expected) <= 0.2 * expected and expected > 10


def test_checking_in_chunks_stops_early_and_chooses_as_checking_all():
    """screen_hands checks `keep` hands at a time and stops once enough pass; its choice is
    that of screening every hand, also when too few pass and failures fill up."""
    points, normals, region = _slab()
    rng = np.random.default_rng(0)
    hands = rng.uniform(-0.05, 0.05, (24, 6, 3))
    hands[:, :, 2] = rng.uniform(-0.005, 0.006, (24, 6))  # near the top face
    hands[:, 5, 2] = rng.choice([-0.053, 0.02], 24)  # under the bottom face (opposed) or in the air
    for keep in (1, 3, 5, 12, 24):
        full = screen(screen_values(hands, np.array([0, 1]), points, normals, region), keep)
        chunked = screen_hands(hands, np.array([0, 1]), points, normals, region, keep)
        assert chunked.kept.tolist() == full.kept.tolist() and chunked.accepted == full.accepted, keep
    few = screen_hands(hands, np.array([0, 1]), points, normals, region, 1)
    assert np.isnan(few.values.cr).sum() > 0  # stopped before the end


def test_a_further_round_resumes_from_the_values_of_the_first():
    """screen_hands over first-round hands, then over them with a second round appended (done=
    the first call's values): the same choice as screening both rounds at once, and the first
    round is not checked again."""
    points, normals, region = _slab()
    rng = np.random.default_rng(1)
    hands = rng.uniform(-0.05, 0.05, (24, 6, 3))
    hands[:, :, 2] = rng.uniform(-0.005, 0.006, (24, 6))
    hands[:, 5, 2] = rng.choice([-0.053, 0.02], 24)
    pulp = np.array([0, 1])
    full_pass = passing(screen_values(hands, pulp, points, normals, region)).sum()
    keep = int(passing(screen_values(hands[:12], pulp, points, normals, region)).sum()) + 1  # the first round falls short
    assert keep <= full_pass
    first = screen_hands(hands[:12], pulp, points, normals, region, keep)
    assert first.accepted < keep
    poisoned = hands.copy()
    poisoned[:12] += 1.0  # were the first round checked again, none of it would pass
    resumed = screen_hands(poisoned, pulp, points, normals, region, keep, done=first.values)
    both = screen_hands(hands, pulp, points, normals, region, keep)
    assert resumed.kept.tolist() == both.kept.tolist() and resumed.accepted == both.accepted == keep
    # A round followed by another need not fill up: the choice after the last is the same.
    faces = np.array([[0, 1, 2], [3, 4, 5], [0, 2, 4]])  # with faces: overlaps counted for the fill-up
    hasty = screen_hands(hands[:12], pulp, points, normals, region, keep, None, faces, fill_up=False)
    assert np.isnan(hasty.values.overlap).sum() >= np.isnan(
        screen_hands(hands[:12], pulp, points, normals, region, keep, None, faces).values.overlap).sum()
    again = screen_hands(hands, pulp, points, normals, region, keep, None, faces, done=hasty.values)
    assert again.kept.tolist() == screen_hands(hands, pulp, points, normals, region, keep, None, faces).kept.tolist()
    assert 1 < passing(screen_values(hands, np.array([0, 1]), points, normals, region)).sum() < 24


def test_screen_keeps_the_first_passing_in_draw_order_and_fills_with_the_closest():
    ok = dict(cr=1.0, gap=0.0, depth=0.0, opposition=1.0)
    rows = [ok, dict(ok, cr=0.2), ok, dict(ok, gap=0.05), dict(ok, gap=MAX_GAP_M * 2), ok,
            dict(ok, depth=MAX_DEPTH_M * 3), dict(ok, opposition=MIN_OPPOSITION - 1.5)]
    v = ScreenValues(*(np.array([r[k] for r in rows]) for k in ("cr", "gap", "depth")), np.zeros(len(rows)),
                     np.array([r["opposition"] for r in rows]))
    two = screen(v, 2)
    assert two.kept.tolist() == [0, 2] and two.accepted == 2
    assert screen(v, 3).kept.tolist() == [0, 2, 5]
    five = screen(v, 5)  # 3 pass; the closest failures are 4 (gap 2x: -1) and 1 (cr 0.2)
    assert five.accepted == 3 and five.kept.tolist() == [0, 1, 2, 4, 5]
    six = screen(v, 6)  # then 7 (opposition 1.5 short: cr - 1.5), before 6 (depth 3x: -2)
    assert six.kept.tolist() == [0, 1, 2, 4, 5, 7]
    with pytest.raises(ValueError):
        screen(v, 9)


def test_oversampled_run_records_the_screen_and_keeps_sampled_hands(random_weights, tmp_path, monkeypatch):
    from regiongrasp_cli.grasps.frames import redraw_turn

    sampler = GraspSampler.load(random_weights, device="cpu")
    regions = [RegionRequest(center=(0.0, -0.04, 0.045))]
    raw = generate([MUG], regions, sampler, GenerateOptions(num_grasps=12, seed=3, oversample=1))[0][2]
    calls = []
    sample = sampler.sample

    def recorded(obj, region, num, seed=0, mask_region=False, turn=None):
        out = sample(obj, region, num, seed=seed, mask_region=mask_region, turn=turn)
        calls.append((num, seed, turn, obj.points_model, out.vertices.copy()))
        return out

    monkeypatch.setattr(sampler, "sample", recorded)
    screened = generate([MUG], regions, sampler, GenerateOptions(num_grasps=3, seed=3, oversample=4))[0][2]
    meta = screened.meta["screen"]
    # The random weights miss: short of 3 preferred, further rounds of 12 draws were screened.
    assert len(screened) == 3 and 0 <= meta["kept_preferred"] <= meta["kept_passing"] <= 3
    assert meta["drawn"] == 12 * (1 + meta["redraws"]) == 12 * len(calls) and meta["redraws"] <= REDRAWS
    # The rounds stop early only once 3 are preferred, or 3 pass and PREFER_REDRAWS rounds were drawn.
    if meta["kept_passing"] < 3:
        assert meta["redraws"] == REDRAWS
    if meta["redraws"] < REDRAWS:
        assert meta["kept_preferred"] == 3 or (meta["kept_passing"] == 3 and meta["redraws"] >= PREFER_REDRAWS)
    assert 3 <= meta["checked"] <= meta["drawn"]
    assert "screen" in screened.meta["timing_s"]
    # Round r: 12 draws seeded by redraw_seed, the cloud turned by redraw_turn; round 0 the
    # run's own seed and pose, the very draws of the unscreened run.
    for r, (num, seed, turn, points, _) in enumerate(calls):
        assert num == 12 and seed == (3 if r == 0 else redraw_seed(3, r))
        expected = None if r == 0 else redraw_turn(points, r)
        assert (turn is None) == (expected is None) and (turn is None or np.allclose(turn, expected))
    np.testing.assert_allclose(calls[0][4], raw.vertices, atol=1e-5)
    drawn = np.concatenate([c[4] for c in calls])
    np.testing.assert_array_equal(screened.vertices, drawn[meta["sample_index"]])
    monkeypatch.setattr(sampler, "sample", sample)
    once = generate([MUG], regions, sampler, GenerateOptions(num_grasps=3, seed=3, oversample=4))[0][2]
    assert once.meta["screen"]["sample_index"] == meta["sample_index"]  # deterministic
    baseline = generate([MUG], regions, sampler, GenerateOptions(num_grasps=3, seed=3, oversample=4, mask_region=True))[0][2]
    assert "screen" not in baseline.meta  # the region-agnostic baseline knows no region to screen for


def test_cli_oversample(random_weights, tmp_path):
    out = tmp_path / "run"
    args = ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "2", "--weights", str(random_weights),
            "--no-metrics", "--out", str(out)]
    result = runner.invoke(app, args + ["--oversample", "3"])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "grasps.json").read_text())
    assert doc["screen"]["drawn"] == 6 * (1 + doc["screen"]["redraws"]) and len(doc["grasps"]) == 2
    # A run that had to fill up with failures says so on stderr (the random weights miss often).
    short = doc["screen"]["kept_passing"] < 2
    assert ("passed the screen" in result.output) == short
    bad = runner.invoke(app, args[:-1] + [str(tmp_path / "bad"), "--oversample", "0"])
    assert bad.exit_code != 0 and "--oversample" in bad.output and not (tmp_path / "bad").exists()


def test_cli_defaults_are_the_library_defaults():
    """cli/generate.py leaves --oversample and --refine-steps unset (None) so that the
    library's defaults (configs/screen.toml, configs/refine.toml) apply: no copy to agree."""
    import importlib
    import inspect

    cli_generate = importlib.import_module("regiongrasp_cli.cli.generate")
    from regiongrasp_cli.grasps.screen import DEFAULT_OVERSAMPLE

    params = inspect.signature(cli_generate.generate).parameters
    assert params["oversample"].default is None and params["refine_steps"].default is None
    assert DEFAULT_OVERSAMPLE == GenerateOptions().oversample


def test_fill_up_ranks_failures_with_their_overlap():
    """When no hand passes, the fill-up ranks the failures by score, overlap included (it is
    computed for them then): of two boxes off the region, the one a plane passes through loses."""
    import trimesh

    from regiongrasp_cli.grasps.screen import screen_hands

    box = trimesh.creation.box(extents=(0.02, 0.02, 0.02)).subdivide().subdivide()
    points, normals, _ = _plane(41)
    region = np.flatnonzero(points[:, 0] > 0.045)  # far from both boxes: CR 0, both fail
    through = np.asarray(box.vertices)  # the plane z = 0 cuts it in half
    above = through + np.array([0.0, 0.0, 0.011])  # resting 1 mm above the plane
    pulp = np.array([int(np.argmin(through[:, 2]))])
    result = screen_hands(np.stack([through, above]), pulp, points, normals, region, keep=1,
                          faces=np.asarray(box.faces))
    assert result.accepted == 0 and result.kept.tolist() == [1]
    assert result.values.overlap[0] > 10 and result.values.overlap[1] == 0


def test_fill_up_counts_only_the_overlaps_it_needs_and_chooses_as_with_all():
    """The fill-up counts overlaps in order of the score they could reach at best and stops
    once the best known scores beat the rest: the same hands as with every overlap counted."""
    from regiongrasp_cli.grasps.screen import _overlaps_for_fill_up

    rng = np.random.default_rng(1)
    skipped = 0
    for trial in range(40):
        m, keep = 48, int(rng.integers(1, 12))
        true_overlap = rng.choice([0.0, 5.0, 30.0, 200.0], m)
        v = ScreenValues(rng.uniform(0.0, 1.0, m), rng.uniform(-0.002, 0.012, m), rng.uniform(0.0, 0.02, m),
                         np.full(m, np.nan), rng.uniform(-1.0, 1.0, m))
        counted = []

        def count(ids):
            counted.extend(ids.tolist())
            return true_overlap[ids]

        _overlaps_for_fill_up(v, keep, count)
        full = ScreenValues(v.cr, v.gap, v.depth, true_overlap, v.opposition)
        if screen(full, keep).accepted < keep:  # a fill-up case
            assert screen(v, keep).kept.tolist() == screen(full, keep).kept.tolist(), trial
        assert len(set(counted)) == len(counted)  # each counted once
        skipped += m - len(counted)
    assert skipped > 40 * 48 // 4  # most trials stopped well before counting every overlap


def test_a_run_short_of_passing_grasps_warns_with_its_mesh_and_region():
    from regiongrasp_cli.errors import RegionGraspWarning
    from regiongrasp_cli.grasps.generate import _warn_if_screen_fell_short

    with pytest.warns(RegionGraspWarning, match=r"mug.obj, vertex 3: 5 of the 20 grasps passed the screen \(160 drawn\)"):
        _warn_if_screen_fell_short({"kept_passing": 5, "drawn": 160}, 20, "mug.obj, vertex 3")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_if_screen_fell_short({"kept_passing": 20, "drawn": 160}, 20, "mug.obj, vertex 3")
        _warn_if_screen_fell_short(None, 20, "the no-region baseline")


def test_further_rounds_stop_within_the_draw_bound(random_weights, monkeypatch):
    """A region's draws stay within limits.MAX_REDRAWN: a run whose next round would pass it
    fills up instead (the random weights never pass)."""
    import regiongrasp_cli.limits as limits

    sampler = GraspSampler.load(random_weights, device="cpu")
    regions = [RegionRequest(center=(0.0, -0.04, 0.045))]
    monkeypatch.setattr(limits, "MAX_REDRAWN", 30)  # 12 a round: 24 fit, 36 would not
    run = generate([MUG], regions, sampler, GenerateOptions(num_grasps=3, seed=3, oversample=4))[0][2]
    assert run.meta["screen"]["drawn"] == 24 and run.meta["screen"]["redraws"] == 1
