"""Grasps that hold: the closing phase (`fitting.close`), the closure and grip filters, and a
tiny synthesis whose accepted grasps pass both when re-checked from their stored parameters."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.fitting.close import FINGER_CHAINS, CloseConfig, close_fingers, segment_vertices
from regiongrasp_cli.fitting.optimise import OptimConfig
from regiongrasp_cli.objects.sdf import query_sdf
from regiongrasp_cli.synth.synthesise import SynthConfig, synthesise_object


@pytest.fixture(scope="module")
def hand():
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.hand import load_hand

    return FitHand.from_asset(load_hand("open"))


def _box():
    return trimesh.creation.box(extents=(0.05, 0.07, 0.09))


@pytest.fixture(scope="module")
def box_scene():
    from regiongrasp_cli.fitting.scene import Scene

    return Scene.build("box", _box())


def _segment_min_sd(hand, scene, go, pose, tr):
    ids, mask = segment_vertices(np.asarray(hand.segments), 2)
    with torch.no_grad():
        v = hand.model(global_orient=go, hand_pose=pose, transl=tr).vertices
        sd = query_sdf(scene.sdf, v[:, ids.reshape(-1)]).reshape(len(v), *ids.shape)
    return torch.where(mask, sd, torch.full_like(sd, np.inf)).amin(-1)  # (B, S)


def test_closing_closes_open_fingers_until_contact_and_leaves_touching_ones(hand, box_scene):
    from regiongrasp_cli.synth.init import InitConfig, initial_grasps

    scene = box_scene
    ids = scene.target_ids(8)
    gen = torch.Generator().manual_seed(0)
    gtype = torch.arange(8) % 3
    ini = initial_grasps(hand, scene.sdf, scene.centre, torch.as_tensor(scene.sample_points[ids]),
                         torch.as_tensor(scene.sample_normals[ids]), gtype, gen, InitConfig(gap=0.005))
    cfg = CloseConfig()
    before = _segment_min_sd(hand, scene, ini.global_orient, ini.hand_pose, ini.transl)
    res = close_fingers(hand, scene.sdf, ini.global_orient, ini.hand_pose, ini.transl, config=cfg)
    again = close_fingers(hand, scene.sdf, ini.global_orient, ini.hand_pose, ini.transl, config=cfg)
    assert torch.equal(res.hand_pose, again.hand_pose)  # deterministic
    after = _segment_min_sd(hand, scene, ini.global_orient, res.hand_pose, ini.transl)
    from regiongrasp_cli.hand.limits import joint_angles

    ang = joint_angles(res.hand_pose, hand.axes)[..., 0]
    upper = hand.limits[:, 0, 1]
    closed_onto = 0
    for b in range(8):
        for name, chain in FINGER_CHAINS.items():
            joints = [s - 1 for s in chain]
            if name == "thumb":
                assert (res.steps[b, joints] == 0).all()
                continue
            if before[b, chain[-1]] <= cfg.touch_m:  # fingertip touching: the finger stays
                assert (res.steps[b, joints] == 0).all()
                assert torch.equal(res.hand_pose[b, 3 * joints[0]:3 * joints[-1] + 3],
                                   ini.hand_pose[b, 3 * joints[0]:3 * joints[-1] + 3])
                continue
            tip_touch = after[b, chain[-1]] <= cfg.touch_m
            at_limit = bool((ang[b, joints[-1]] >= upper[joints[-1]] - 1e-4))
            assert tip_touch or at_limit or res.steps[b, joints].max() == cfg.max_steps
            # within about a step of the surface, not sunk into it
            assert after[b, list(chain)].min() > -0.004
            closed_onto += int(bool(tip_touch) and before[b, list(chain)].min() > cfg.touch_m)
    assert closed_onto >= 3  # open fingers were closed onto the box


def test_one_sided_grasp_is_rejected_by_closure(hand, box_scene):
    from regiongrasp_cli.synth.filters import FilterConfig, check_grasp
    from regiongrasp_cli.synth.holding import ObjectHolding

    mesh = _box()
    holding = ObjectHolding.build("box", mesh, [mesh.convex_hull], hand.model)
    # a hand flattened onto the top face: every contact pushes the same way
    with torch.no_grad():
        v = hand.model(hand_pose=torch.zeros(1, 45)).vertices[0].numpy().astype(np.float64)
    v = v - v.mean(0)
    v[:, 2] = 0.045 + 0.001
    eps, n = holding.epsilon(v)
    assert n > 10 and eps <= FilterConfig().min_epsilon

    class OneSided:  # the real geometry up to the closure filter, the one-sided hand's epsilon
        def epsilon(self, vertices):
            return eps, n

        def grip(self, *a, **k):
            raise AssertionError("the grip test must not run after closure failed")

    ok = _accepted_box_grasp(hand, box_scene)
    q = check_grasp(ok["v"], ok["t"], 0.0, 0.0, box_scene, ok["region"], hand.vertex_sets,
                    hand.sealed_faces.numpy(), OneSided(), FilterConfig())
    assert q.failed == "closure" and q.epsilon == eps


_CACHE = {}


def _tiny_run(hand, scene):
    if "res" not in _CACHE:
        cfg = SynthConfig(grasps_per_object=1, targets_per_object=8, batch_size=8, max_candidates_factor=24,
                          simulate=True, optim=OptimConfig(steps=40))
        mesh = _box()
        _CACHE["res"] = synthesise_object(scene, hand, [mesh.convex_hull], cfg)
    return _CACHE["res"]


def _accepted_box_grasp(hand, scene):
    res = _tiny_run(hand, scene)
    acc = res.accepted
    assert len(acc["object_id"]) == 1, np.unique(res.candidates["failed"], return_counts=True)
    with torch.no_grad():
        out = hand.model(global_orient=torch.as_tensor(acc["global_orient"]), hand_pose=torch.as_tensor(acc["hand_pose"]),
                         transl=torch.as_tensor(acc["transl"]))
    return {"v": out.vertices[0].numpy().astype(np.float64), "t": out.transforms[0].numpy().astype(np.float64),
            "region": scene.region(int(acc["region_anchor"][0]), int(acc["region_size"][0])).point_ids}


def test_accepted_grasp_holds_when_rechecked_from_stored_parameters(hand, box_scene):
    from regiongrasp_cli.synth.holding import ObjectHolding, recheck

    res = _tiny_run(hand, box_scene)
    acc = res.accepted
    assert len(acc["object_id"]) == 1
    assert acc["q_grip_held"][0] == 6 and acc["q_epsilon"][0] > 0.001
    mesh = _box()
    holding = ObjectHolding.build("box-recheck", mesh, [mesh.convex_hull], hand.model)
    [(eps, held, worst)] = recheck(holding, hand.model, acc, [0])
    holding.close()
    assert eps > 0.001
    assert held == 6 and worst < 2.0


def test_recheck_reproduces_the_acceptance_measurement_exactly(hand, box_scene):
    # the grip test is chaotic, so a re-check only agrees with acceptance when both pose the
    # hand identically (`stored_hand`): same float32 columns, the hand evaluated alone
    from regiongrasp_cli.synth.holding import ObjectHolding, recheck, stored_hand

    acc = _tiny_run(hand, box_scene).accepted
    mesh = _box()
    holding = ObjectHolding.build(box_scene.object_id, box_scene.mesh, [mesh.convex_hull], hand.model,
                                  sdf=box_scene.sdf)
    [(eps, held, worst)] = recheck(holding, hand.model, acc, [0])
    holding.close()
    assert np.float32(worst) == acc["q_grip_max_cm"][0]
    assert np.float32(eps) == acc["q_epsilon"][0] and held == acc["q_grip_held"][0]
    v, t = stored_hand(hand.model, acc, 0)
    assert v.dtype == np.float64 and v.shape == (len(hand.model.v_template), 3) and t.shape == (16, 4, 4)


def test_grip_filter_wants_a_margin_under_the_drop_distance(hand, box_scene):
    # held in all six directions but with 1.8 cm of travel: a chaotic simulation would drop it
    # for a perturbation of the hand's float32 rounding, so acceptance wants < max_grip_cm
    from types import SimpleNamespace

    from regiongrasp_cli.synth.filters import FilterConfig, check_grasp

    ok = _accepted_box_grasp(hand, box_scene)
    dirs = ("+x", "-x", "+y", "-y", "+z", "-z")

    class Held:
        def __init__(self, worst):
            self.worst = worst

        def epsilon(self, vertices):
            return 0.05, 20

        def grip(self, *a, **k):
            return SimpleNamespace(held={d: True for d in dirs}, displacement_cm={d: self.worst for d in dirs})

    args = (ok["v"], ok["t"], 0.0, 0.0, box_scene, ok["region"], hand.vertex_sets, hand.sealed_faces.numpy())
    margin = FilterConfig().max_grip_cm
    assert 1.0 <= margin < 2.0
    assert check_grasp(*args, Held(margin - 0.1), FilterConfig()).accepted
    q = check_grasp(*args, Held(margin + 0.3), FilterConfig())
    assert q.failed == "grip" and q.grip_held == 6 and q.grip_max_cm == pytest.approx(margin + 0.3)
