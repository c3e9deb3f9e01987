"""Metrics with the bundled open hand (the hand layer's real mesh and vertex sets)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from regiongrasp_cli.metrics import ObjectGeometry, interpenetration_volume, interpenetration_volume_naive
from regiongrasp_cli.metrics.grasp import evaluate_grasp
from regiongrasp_cli.physics import free_fall_distance, get_simulator
from tests.metrics.shapes import table

hand_mod = pytest.importorskip("regiongrasp_cli.hand")


@pytest.fixture(scope="module")
def open_hand():
    import torch

    asset = hand_mod.load_hand("open")
    model = hand_mod.HandModel(asset)
    poses = {}
    for name in ("rest", "fist"):
        p = torch.as_tensor(asset.poses[name], dtype=torch.float32)[None]
        with torch.no_grad():
            out = model(global_orient=p[:, :3], hand_pose=p[:, 3:])
        poses[name] = out.vertices[0].double().numpy()
    sets = {k: np.asarray(v, dtype=np.int64) for k, v in asset.vertex_sets.items()}
    return poses, model.faces.numpy(), model.sealed_faces.numpy(), sets


def _table_geometry(region_centre_xy, radius=0.02):
    t = table()
    xs = np.linspace(-0.09, 0.09, 61)
    pts = np.stack(np.meshgrid(xs, xs, [0.0], indexing="ij"), -1).reshape(-1, 3)
    region = np.flatnonzero(np.linalg.norm(pts[:, :2] - region_centre_xy, axis=1) < radius)
    return ObjectGeometry.build(t.vertices, t.faces, pts, region)


def _place(verts, pulp_ids, gap):
    """Put the thumb pulp's centre over the origin and the hand's lowest vertex at z = gap."""
    v = verts - [*verts[pulp_ids].mean(0)[:2], 0.0]
    return v + [0.0, 0.0, gap - v[:, 2].min()]


@pytest.mark.parametrize("gap, contact, depth_cm", [(0.0, True, 0.0), (0.003, True, 0.0), (-0.003, True, 0.3), (0.008, False, 0.0)])
def test_open_hand_on_off_into_a_table(open_hand, gap, contact, depth_cm):
    poses, faces, sealed, sets = open_hand
    v = _place(poses["rest"], sets["thumb_pulp"], gap)
    g = evaluate_grasp(v, faces, sealed, sets, _table_geometry((0.0, 0.0), radius=0.5))
    assert g.in_contact is contact
    assert g.depth_cm == pytest.approx(depth_cm, abs=1e-6)
    assert (g.contact_area_cm2 > 0) is contact
    if gap < 0:
        assert g.iv_cm3 > 0
    else:
        assert g.iv_cm3 == 0.0


def test_open_hand_cr_one_and_zero(open_hand):
    poses, faces, sealed, sets = open_hand
    v = poses["rest"]
    pulp = v[sets["thumb_pulp"]]
    # A cloud around the hand: points near the pulp are the region, or points far from it.
    cloud = np.concatenate([pulp + [0.0, 0.0, 0.004], pulp + [0.0, 0.0, 0.2]])
    tree = cKDTree(cloud)
    near = np.zeros(len(cloud), bool)
    near[: len(pulp)] = True
    g1 = evaluate_grasp(v, faces, sealed, sets, None, tree=tree, region_mask=near)
    g0 = evaluate_grasp(v, faces, sealed, sets, None, tree=tree, region_mask=~near)
    assert g1.cr == 1.0 and g0.cr == 0.0


def test_fast_iv_matches_naive_on_posed_hands(open_hand):
    poses, faces, sealed, sets = open_hand
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.025)
    for name in ("fist",):  # fingers folded into the palm: the self-intersecting case
        v = poses[name]
        ball_at = ball.copy()
        ball_at.apply_translation(v[sets["palm"]].mean(0))
        ref = interpenetration_volume_naive(v, sealed, ball_at.vertices, ball_at.faces)  # winding numbers
        fast = interpenetration_volume(v, sealed, ball_at.vertices, ball_at.faces)
        assert ref > 1.0
        # The same cells up to the fast winding number's approximation right at the surfaces.
        assert fast == pytest.approx(ref, rel=0.002)


def test_open_hand_far_from_a_box_lets_it_fall(open_hand):
    poses, faces, _, _ = open_hand
    cube = trimesh.creation.box((0.05, 0.05, 0.05))
    sim = get_simulator()
    held = sim.displacement(poses["rest"] + [0.0, 0.0, 0.5], faces, "cube5", [cube])
    assert held.displacement_cm == pytest.approx(free_fall_distance(), rel=0.01)


def test_joint_limit_violation_comes_from_the_hand_layer(open_hand, tmp_path):
    import json

    from regiongrasp_cli.metrics.evaluate import joint_limit_violations
    from regiongrasp_cli.rundir.read import load_run
    from tests.metrics.shapes import write_run

    poses, faces, sealed, sets = open_hand
    folder = write_run(tmp_path / "jl", np.stack([poses["rest"], poses["rest"]]), faces, sets, sealed_faces=sealed)
    meta = json.loads((folder / "grasps.json").read_text())
    meta["hand"]["id"] = "open-hand-v1"
    (folder / "grasps.json").write_text(json.dumps(meta))
    data = dict(np.load(folder / "grasps.npz"))
    data["hand_pose"] = np.zeros((2, 45), np.float32)
    data["hand_pose"][1, 3:6] = 3.0  # index PIP bent 3 rad about some axis: far out of range
    np.savez(folder / "grasps.npz", **data)
    values, source = joint_limit_violations(load_run(folder))
    assert "hand layer" in source
    assert values[0] == pytest.approx(0.0, abs=1e-9) and values[1] > 0.5
