"""Optimiser, filters, runner, resume and the CLI on small objects (sphere, box, mug)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.fitting.optimise import OptimConfig, optimise_grasps
from regiongrasp_cli.synth.filters import FILTER_NAMES, FilterConfig
from regiongrasp_cli.synth.init import initial_grasps
from regiongrasp_cli.synth.run import run_synth
from regiongrasp_cli.synth.synthesise import SynthConfig, synthesise_object

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def hand():
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.hand import load_hand

    return FitHand.from_asset(load_hand("open"))


def _sphere():
    return trimesh.creation.icosphere(subdivisions=3, radius=0.035)


def _box():
    return trimesh.creation.box(extents=(0.05, 0.07, 0.09))


def _mug():
    return trimesh.load(EXAMPLES / "mug.obj", force="mesh")


MESHES = {"sphere": _sphere, "box": _box, "mug": _mug}


@pytest.fixture(scope="module")
def scenes():
    from regiongrasp_cli.fitting.scene import Scene

    return {name: Scene.build(name, make()) for name, make in MESHES.items()}


def geometry(object_id):
    mesh = MESHES[object_id]()
    return mesh, [mesh.convex_hull]


def _optimise_some(hand, scene, bsz, seed, steps):
    """Initialise and optimise bsz hands on a scene's first bsz targets (grasp types in turn)."""
    ids = scene.target_ids(bsz)
    target = torch.as_tensor(scene.sample_points[ids])
    normal = torch.as_tensor(scene.sample_normals[ids])
    gtype = torch.arange(bsz) % 3
    ini = initial_grasps(hand, scene.sdf, scene.centre, target, normal, gtype, torch.Generator().manual_seed(seed))
    res = optimise_grasps(hand, scene, ini.global_orient, ini.hand_pose, ini.transl, target, normal,
                          hand.type_poses[gtype], config=OptimConfig(steps=steps))
    return ini, res, target, normal, gtype


@pytest.mark.parametrize("name", ["sphere", "box", "mug"])
def test_energy_decreases_under_optimisation(hand, scenes, name):
    scene = scenes[name]
    ini, res, target, normal, gtype = _optimise_some(hand, scene, 4, seed=1, steps=30)
    start, end = res.history[0].item(), res.energy.mean().item()
    assert end < 0.6 * start
    assert res.history[-1] <= res.history[0]
    # every hand ends no worse than it started (the best parameters seen are kept), and the
    # thumb pulp is closer to its target than the 1.5 cm start gap for most hands
    from regiongrasp_cli.fitting.optimise import evaluate
    from regiongrasp_cli.ops.rotations import axis_angle_to_matrix

    with torch.no_grad():
        e0 = evaluate(hand, scene, axis_angle_to_matrix(ini.global_orient), ini.hand_pose, ini.transl, target,
                      normal, hand.type_poses[gtype], res.weights if hasattr(res, "weights") else __import__(
                          "regiongrasp_cli.fitting.energies", fromlist=["EnergyWeights"]).EnergyWeights())
    assert (res.energy <= e0.total * 1.001 + 1e-4).all()
    assert (res.terms["thumb"] < e0.terms["thumb"]).float().mean() >= 0.5
    assert torch.isfinite(res.global_orient).all() and torch.isfinite(res.hand_pose).all()


@pytest.fixture(scope="module")
def sphere_result(hand, scenes):
    mesh = _sphere()
    cfg = SynthConfig(grasps_per_object=3, targets_per_object=8, batch_size=8, max_candidates_factor=3,
                      optim=OptimConfig(steps=40))
    return synthesise_object(scenes["sphere"], hand, [mesh.convex_hull], cfg), cfg


def test_every_candidate_has_a_verdict_and_values(sphere_result):
    res, _ = sphere_result
    failed = res.candidates["failed"]
    assert len(failed) >= 3 and (failed == "").sum() <= 3
    assert set(failed) <= set(FILTER_NAMES) | {""}
    # values of filters a candidate reached are stored (not NaN)
    reached_fingers = failed != "thumb"
    assert np.isfinite(res.candidates["q_fingers"][reached_fingers]).all()
    assert np.isfinite(res.candidates["q_thumb_sd_mm"]).all()


def test_accepted_grasps_pass_each_filter_when_rechecked(hand, scenes, sphere_result):
    """Re-measure accepted grasps with independent code paths (trimesh distances, the lead's
    region selection, the hand's limits, force closure and the grip test again)."""
    from regiongrasp_cli.hand.limits import joint_limit_violation
    from regiongrasp_cli.metrics import interpenetration_volume_naive
    from regiongrasp_cli.synth.holding import ObjectHolding, recheck

    res, cfg = sphere_result
    acc = res.accepted
    n = len(acc["object_id"])
    assert n >= 1, f"no accepted grasp on the sphere: {res.candidates['failed']}"
    f = cfg.filters
    scene = scenes["sphere"]
    mesh = _sphere()
    with torch.no_grad():
        out = hand.model(global_orient=torch.as_tensor(acc["global_orient"]), hand_pose=torch.as_tensor(acc["hand_pose"]),
                         transl=torch.as_tensor(acc["transl"]))
    jv = joint_limit_violation(torch.as_tensor(acc["hand_pose"]), hand.axes, hand.limits)
    holding = ObjectHolding.build("sphere-recheck", mesh, [mesh.convex_hull], hand.model)
    held = recheck(holding, hand.model, acc, range(n))
    holding.close()
    pulp = hand.vertex_sets["thumb_pulp"]
    for i in range(n):
        v = out.vertices[i].numpy().astype(np.float64)
        sd = -trimesh.proximity.signed_distance(mesh, v)  # trimesh: positive inside
        # thumb: a pulp vertex within 5 mm whose nearest sample point is in the region
        region = scene.region(int(acc["region_anchor"][i]), int(acc["region_size"][i]))
        near = sd[pulp] <= f.contact_m
        assert near.any()
        nearest = np.linalg.norm(v[pulp][near][:, None] - scene.sample_points[None], axis=-1).argmin(1)
        assert np.isin(nearest, region.point_ids).any()
        assert np.allclose(acc["region_center"][i], scene.sample_points[acc["region_anchor"][i]])
        # fingers
        count = sum(bool((sd[hand.vertex_sets[f"finger_{k}"]] <= f.contact_m).any())
                    for k in ("index", "middle", "ring", "little"))
        assert count >= f.min_fingers
        assert jv[i] <= f.max_joint_violation_rad
        assert max(0.0, -sd.min()) * 100 <= f.max_depth_cm + 0.02
        iv = interpenetration_volume_naive(v, hand.sealed_faces.numpy(), mesh.vertices, mesh.faces)
        assert iv <= f.max_volume_cm3 + 0.05
        # force closure and the grip test, run again in a world of their own
        eps, directions, _ = held[i]
        assert eps > f.min_epsilon
        assert directions >= f.min_grip_directions - 1  # pybullet is not bit-reproducible across worlds


def _small_config():
    return SynthConfig(grasps_per_object=1, targets_per_object=4, batch_size=4, max_candidates_factor=4,
                       simulate=False, optim=OptimConfig(steps=30))


def test_resume_after_interrupt_gives_same_accepted_set(tmp_path):
    from regiongrasp_cli.dataset.format import read_grasp_dataset

    ids = ["sphere", "box"]
    cfg = _small_config()
    full = run_synth(tmp_path / "full", ids, geometry, cfg)

    class Killed(Exception):
        pass

    def kill_in_second_object(event, **kw):
        if event == "batch" and kw["object_id"] == "box":
            raise Killed

    with pytest.raises(Killed):
        run_synth(tmp_path / "cut", ids, geometry, cfg, progress=kill_in_second_object)
    assert (tmp_path / "cut" / "objects" / "sphere.npz").exists()
    assert not (tmp_path / "cut" / "objects" / "box.npz").exists()
    assert not list((tmp_path / "cut").glob("**/*.tmp"))
    resumed = run_synth(tmp_path / "cut", ids, geometry, cfg)
    assert resumed.done_before == 1
    assert full.accepted >= 1
    a, b = read_grasp_dataset(tmp_path / "full").arrays, read_grasp_dataset(tmp_path / "cut").arrays
    assert full.accepted == resumed.accepted
    for key in ("object_id", "global_orient", "hand_pose", "transl", "region_anchor"):
        assert np.array_equal(a[key], b[key]), key
    m = json.loads((tmp_path / "cut" / "manifest.json").read_text())
    assert m["format"] == "regiongrasp-grasps/1" and m["num_grasps"] == resumed.accepted


def test_shards_split_objects_and_merge_in_manifest(tmp_path):
    from regiongrasp_cli.dataset.format import read_grasp_dataset

    ids = ["sphere", "box"]
    cfg = _small_config()
    s0 = run_synth(tmp_path, ids, geometry, cfg, shard=(0, 2))
    s1 = run_synth(tmp_path, ids, geometry, cfg, shard=(1, 2))
    assert s0.objects == 1 and s1.objects == 1
    data = read_grasp_dataset(tmp_path)
    assert data.manifest["num_grasps"] == s0.accepted + s1.accepted == data.num_grasps
    assert set(data.arrays["object_id"]) <= {"sphere", "box"}


def test_changed_settings_refuse_to_mix(tmp_path):
    from regiongrasp_cli.errors import InputError

    run_synth(tmp_path, ["sphere"], geometry, _small_config())
    with pytest.raises(InputError):
        run_synth(tmp_path, ["sphere"], geometry, replace(_small_config(), seed=5))


def test_cli_synth_runs_and_reports(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from regiongrasp_cli.cli import app
    from regiongrasp_cli.synth import library, run

    monkeypatch.setattr(library, "object_ids", lambda split: ["sphere", "box"])
    monkeypatch.setattr(library, "object_geometry", geometry)
    out = tmp_path / "ds"
    result = CliRunner().invoke(app, ["synth", "--out", str(out), "--objects", "1", "--grasps-per-object", "1",
                                      "--batch-size", "4", "--steps", "10", "--targets", "4",
                                      "--max-candidates-factor", "4", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout[result.stdout.index("{"):])
    assert summary["objects"] == 1 and set(summary["acceptance"]) == set(FILTER_NAMES)
    assert (out / "manifest.json").exists() and (out / "shard-00000.npz").exists()


@pytest.mark.parametrize("args", [["--shard", "3/2"], ["--shard", "x"], ["--grasps-per-object", "0"]])
def test_cli_synth_bad_options_one_line(tmp_path, args):
    from typer.testing import CliRunner

    from regiongrasp_cli.cli import app

    result = CliRunner().invoke(app, ["synth", "--out", str(tmp_path / "d"), *args])
    assert result.exit_code == 2
    assert result.output.strip().startswith("error:") and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "d").exists()


def test_main_unknown_split_exits_2_with_one_line(tmp_path, capsys):
    from regiongrasp_cli.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["synth", "--out", str(tmp_path / "d"), "--split", "nope", "--objects", "1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "split" in err[0]
    assert not (tmp_path / "d").exists()


def test_betas_variation_draws_shapes_and_stores_them(hand, scenes):
    from regiongrasp_cli.synth.synthesise import candidate_betas

    assert hand.num_betas == 10
    assert candidate_betas(hand, SynthConfig(), "sphere", 0, 4) is None
    cfg = replace(_small_config(), grasps_per_object=2, betas_std=1.0)
    b = candidate_betas(hand, cfg, "sphere", 0, 4)
    assert b.shape == (4, 10) and b.abs().max() <= 2.0 and torch.equal(b, candidate_betas(hand, cfg, "sphere", 0, 4))
    res = synthesise_object(scenes["sphere"], hand, [_sphere().convex_hull], cfg)
    acc = res.accepted
    assert len(acc["object_id"]) >= 1, res.candidates["failed"]
    assert (np.abs(acc["betas"]).sum(1) > 0).all()
    # the stored shape is the one the filters measured: re-posed with it, the thumb pulp
    # touches the sphere (within 5 mm)
    with torch.no_grad():
        v = hand.model(global_orient=torch.as_tensor(acc["global_orient"]), hand_pose=torch.as_tensor(acc["hand_pose"]),
                       betas=torch.as_tensor(acc["betas"]), transl=torch.as_tensor(acc["transl"])).vertices
    pulp = v[:, hand.vertex_sets["thumb_pulp"]]
    assert (pulp.norm(dim=-1).min(dim=1).values - 0.035 <= 0.005).all()


def test_run_folder_without_a_newer_option_still_resumes(tmp_path):
    cfg = _small_config()
    run_synth(tmp_path, ["sphere"], geometry, cfg)
    path = tmp_path / "settings.json"
    settings = json.loads(path.read_text())
    del settings["config"]["betas_std"]  # as written before the option existed
    path.write_text(json.dumps(settings))
    assert run_synth(tmp_path, ["sphere"], geometry, cfg).done_before == 1
    from regiongrasp_cli.errors import InputError

    with pytest.raises(InputError):
        run_synth(tmp_path, ["sphere"], geometry, replace(cfg, betas_std=0.5))
    # a nested option added later (optim.project_limits), left at its default, resumes too
    settings = json.loads(path.read_text())
    del settings["config"]["optim"]["project_limits"]
    path.write_text(json.dumps(settings))
    assert run_synth(tmp_path, ["sphere"], geometry, cfg).done_before == 1
    with pytest.raises(InputError):
        run_synth(tmp_path, ["sphere"], geometry, replace(cfg, optim=replace(cfg.optim, project_limits=True)))


def test_projected_limits_keep_every_joint_inside(hand, scenes):
    from regiongrasp_cli.hand.limits import joint_angles

    scene = scenes["sphere"]
    ids = scene.target_ids(4)
    target = torch.as_tensor(scene.sample_points[ids])
    normal = torch.as_tensor(scene.sample_normals[ids])
    gtype = torch.arange(4) % len(hand.grasp_types)
    ini = initial_grasps(hand, scene.sdf, scene.centre, target, normal, gtype, torch.Generator().manual_seed(0))
    lim = hand.limits
    wild = ini.hand_pose + 0.8 * torch.randn(ini.hand_pose.shape, generator=torch.Generator().manual_seed(1))

    def outside(pose):
        ang = joint_angles(pose, hand.axes)
        return float(((lim[..., 0] - ang).clamp(min=0) + (ang - lim[..., 1]).clamp(min=0)).sum(dim=(1, 2)).max())

    assert outside(wild) > 0.5
    for project in (False, True):
        res = optimise_grasps(hand, scene, ini.global_orient, wild, ini.transl, target, normal, hand.type_poses[gtype],
                              config=OptimConfig(steps=10, project_limits=project))
        assert (outside(res.hand_pose) < 1e-4) == project


def test_give_up_after_stops_an_object_without_grasps(hand, scenes):
    # an unreachable force-closure threshold: nothing is accepted, so the object stops at
    # the first batch boundary at or past give_up_after instead of max_candidates_factor x m
    impossible = replace(_small_config(), grasps_per_object=4, batch_size=4, max_candidates_factor=4, simulate=False,
                         filters=FilterConfig(min_epsilon=1e9), optim=OptimConfig(steps=5))
    full = synthesise_object(scenes["sphere"], hand, [_sphere().convex_hull], impossible)
    early = synthesise_object(scenes["sphere"], hand, [_sphere().convex_hull], replace(impossible, give_up_after=8))
    assert len(full.accepted["object_id"]) == len(early.accepted["object_id"]) == 0
    assert len(full.candidates["failed"]) == 16 and len(early.candidates["failed"]) == 8
    # an object that accepts early is not affected
    ok = replace(impossible, filters=FilterConfig(), grasps_per_object=1)
    assert len(synthesise_object(scenes["sphere"], hand, [_sphere().convex_hull], replace(ok, give_up_after=4))
               .candidates["failed"]) == len(synthesise_object(scenes["sphere"], hand, [_sphere().convex_hull], ok)
                                             .candidates["failed"])


def test_families_keeps_those_families_in_order_and_names_a_bad_one(tmp_path):
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.objects.library import parse_id
    from regiongrasp_cli.synth.job import SynthJob, plan_job
    from regiongrasp_cli.synth.library import object_ids

    first = object_ids("train")[:60]
    plan = plan_job(SynthJob(out=tmp_path / "d", objects=60, families=("mug", "stone")))
    assert plan.object_ids == [i for i in first if parse_id(i)[0] in ("mug", "stone")]
    assert {parse_id(i)[0] for i in plan.object_ids} == {"mug", "stone"}
    with pytest.raises(InputError, match="no library family 'mugs'"):
        plan_job(SynthJob(out=tmp_path / "d", objects=60, families=("mugs",)))
    with pytest.raises(InputError, match="none of the run's objects"):
        plan_job(SynthJob(out=tmp_path / "d", objects=60, families=("wrench",)))
    with pytest.raises(InputError, match="--mesh-dir"):
        plan_job(SynthJob(out=tmp_path / "d", families=("mug",), mesh_dir=tmp_path))
    assert not (tmp_path / "d").exists()
