"""The LBS layer: identities that must hold for any asset, checked on the open hand."""

import numpy as np
import pytest
import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand import HandModel, HandOutput, lbs
from regiongrasp_cli.hand.skeleton import PARENTS
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix


def _random_pose(b, scale=0.4, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, 3, generator=g) * scale, torch.randn(b, 45, generator=g) * scale


def test_zero_pose_and_betas_give_the_template(open_model):
    out = open_model(global_orient=torch.zeros(2, 3), hand_pose=torch.zeros(2, 45), betas=torch.zeros(2, 10))
    assert isinstance(out, HandOutput)
    assert out.vertices.shape == (2, open_model.num_vertices, 3)
    assert out.joints.shape == (2, 21, 3) and out.transforms.shape == (2, 16, 4, 4)
    torch.testing.assert_close(out.vertices[0], open_model.v_template, atol=1e-6, rtol=0)
    torch.testing.assert_close(out.joints[0, :16], open_model.j_regressor @ open_model.v_template, atol=1e-6, rtol=0)


def test_output_is_frozen(open_model):
    out = open_model()
    with pytest.raises(Exception):
        out.vertices = None


def test_translation_shifts_every_vertex_and_joint(open_model):
    go, hp = _random_pose(3)
    t = torch.tensor([[0.1, -0.2, 0.3], [0.0, 0.0, 0.0], [-1.0, 2.0, 0.5]])
    a = open_model(global_orient=go, hand_pose=hp)
    b = open_model(global_orient=go, hand_pose=hp, transl=t)
    torch.testing.assert_close(b.vertices - a.vertices, t[:, None].expand_as(a.vertices), atol=1e-5, rtol=0)
    torch.testing.assert_close(b.joints - a.joints, t[:, None].expand_as(a.joints), atol=1e-5, rtol=0)
    torch.testing.assert_close(b.transforms[..., :3, 3] - a.transforms[..., :3, 3], t[:, None].expand(3, 16, 3), atol=1e-5, rtol=0)


def test_global_rotation_is_rigid_about_the_wrist(open_model):
    _, hp = _random_pose(2)
    go = torch.tensor([[0.3, -1.2, 0.7], [2.0, 0.1, -0.4]])
    a = open_model(hand_pose=hp)
    b = open_model(global_orient=go, hand_pose=hp)
    r = axis_angle_to_matrix(go)
    wrist = a.joints[:, :1]
    expected = (a.vertices - wrist) @ r.transpose(1, 2) + wrist
    torch.testing.assert_close(b.vertices, expected, atol=1e-5, rtol=0)
    exact = "donot_use_mm_for_euclid_dist"
    da = torch.cdist(a.vertices.double(), a.vertices.double(), compute_mode=exact)
    db = torch.cdist(b.vertices.double(), b.vertices.double(), compute_mode=exact)
    assert (da - db).abs().max() < 1e-5


def test_gradients_are_finite(open_model):
    go, hp = _random_pose(4)
    go = torch.cat([torch.zeros(1, 3), go[1:]]).requires_grad_()  # row 0: the zero rotation
    hp = torch.cat([torch.zeros(1, 45), hp[1:]]).requires_grad_()
    betas = torch.randn(4, 10, generator=torch.Generator().manual_seed(1)).requires_grad_()
    transl = torch.zeros(4, 3, requires_grad=True)
    out = open_model(global_orient=go, hand_pose=hp, betas=betas, transl=transl)
    (out.vertices.square().sum() + out.joints.sum()).backward()
    for g in (go.grad, hp.grad, betas.grad, transl.grad):
        assert g is not None and torch.isfinite(g).all() and g.abs().sum() > 0


def test_rotmats_input_matches_axis_angle(open_model):
    go, hp = _random_pose(3)
    rot = axis_angle_to_matrix(torch.cat([go[:, None], hp.reshape(3, 15, 3)], 1))
    a = open_model(global_orient=go, hand_pose=hp)
    b = open_model(rotmats=rot)
    torch.testing.assert_close(a.vertices, b.vertices, atol=1e-6, rtol=0)
    with pytest.raises(InputError, match="either rotmats"):
        open_model(rotmats=rot, global_orient=go)


def test_level_kinematics_match_a_naive_chain():
    go, hp = _random_pose(2, seed=3)
    rot = axis_angle_to_matrix(torch.cat([go[:, None], hp.reshape(2, 15, 3)], 1)).double()
    joints = torch.randn(2, 16, 3, generator=torch.Generator().manual_seed(2)).double()
    world = lbs.forward_kinematics(rot, joints, PARENTS)
    for b in range(2):
        naive = []
        for j, p in enumerate(PARENTS):
            local = torch.eye(4, dtype=torch.float64)
            local[:3, :3] = rot[b, j]
            local[:3, 3] = joints[b, j] - (joints[b, p] if p >= 0 else 0)
            naive.append(local if p < 0 else naive[p] @ local)
        torch.testing.assert_close(world[b], torch.stack(naive))


def test_betas_change_the_shape_and_dtype_follows_inputs(open_model):
    betas = torch.zeros(1, 10, dtype=torch.float64)
    betas[0, 0] = 2.0
    out = open_model(betas=betas)
    assert out.vertices.dtype == torch.float64
    ext = lambda v: (v.max(0).values - v.min(0).values).norm()  # noqa: E731
    assert abs(float(ext(out.vertices[0]) - ext(open_model.v_template.double()))) > 0.005
    short = open_model(betas=betas[:, :3])  # fewer coefficients are allowed
    torch.testing.assert_close(short.vertices, out.vertices)


def test_fingertip_joints_are_tip_vertices(open_model, open_asset):
    _, hp = _random_pose(2)
    out = open_model(hand_pose=hp)
    torch.testing.assert_close(out.joints[:, 16:], out.vertices[:, torch.as_tensor(open_asset.tip_vertex_ids)])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(hand_pose=torch.zeros(2, 44)), "hand_pose must have shape"),
        (dict(global_orient=torch.zeros(2, 3), hand_pose=torch.zeros(3, 45)), "batch size"),
        (dict(betas=torch.zeros(1, 11)), "betas has 11"),
        (dict(rotmats=torch.zeros(1, 15, 3, 3)), "rotmats must have shape"),
        (dict(transl=torch.zeros(1, 3, dtype=torch.long)), "floating-point"),
    ],
)
def test_bad_inputs_name_the_argument(open_model, kwargs, match):
    with pytest.raises(InputError, match=match):
        open_model(**kwargs)


def test_pose_correctives_apply_when_present(open_asset):
    from dataclasses import replace

    rng = np.random.default_rng(0)
    posedirs = rng.normal(scale=1e-3, size=(open_asset.num_vertices, 3, 135)).astype(np.float32)
    with_pd = HandModel(replace(open_asset, posedirs=posedirs))
    plain = HandModel(open_asset)
    _, hp = _random_pose(1)
    assert (with_pd(hand_pose=hp).vertices - plain(hand_pose=hp).vertices).abs().max() > 1e-4
    torch.testing.assert_close(with_pd().vertices, plain().vertices)  # zero pose: no correction


def test_shared_betas_match_per_hand_betas(open_model):
    go, hp = _random_pose(40)  # more than one chunk of rotate_offsets
    betas = torch.randn(1, 10, generator=torch.Generator().manual_seed(5))
    shared = open_model(global_orient=go, hand_pose=hp, betas=betas)
    each = open_model(global_orient=go, hand_pose=hp, betas=betas.expand(40, -1))
    torch.testing.assert_close(shared.vertices, each.vertices, atol=1e-5, rtol=0)
    torch.testing.assert_close(shared.joints, each.joints, atol=1e-5, rtol=0)


def test_skinning_matches_a_naive_per_vertex_loop(open_model):
    go, hp = _random_pose(2, seed=7)
    betas = torch.randn(2, 10, generator=torch.Generator().manual_seed(8))
    out = open_model(global_orient=go, hand_pose=hp, betas=betas)
    shaped = open_model.v_template + lbs.blend_shapes(betas, open_model.shapedirs)
    joints = lbs.vertices_to_joints(open_model.j_regressor, shaped)
    rot = axis_angle_to_matrix(torch.cat([go[:, None], hp.reshape(2, 15, 3)], 1))
    a = lbs.skinning_transforms(lbs.forward_kinematics(rot, joints, PARENTS), joints)  # (B, J, 3, 4)
    per_vertex = torch.einsum("vj,bjik->bvik", open_model.weights, a)
    naive = (per_vertex[..., :3] @ shaped[..., None])[..., 0] + per_vertex[..., 3]
    torch.testing.assert_close(out.vertices, naive, atol=1e-5, rtol=0)


def test_transforms_carry_rigidly_skinned_vertices(open_model):
    go, hp = _random_pose(2, seed=11)
    t = torch.tensor([[0.1, 0.2, 0.3], [-0.1, 0.0, 0.05]])
    out = open_model(global_orient=go, hand_pose=hp, transl=t)
    rest_joints = open_model.j_regressor @ open_model.v_template
    w = open_model.weights
    for j in (0, 3, 15):
        ids = torch.nonzero(w[:, j] > 0.999).flatten()[:5]
        assert len(ids) > 0
        p = open_model.v_template[ids] - rest_joints[j]
        ph = torch.cat([p, torch.ones(len(ids), 1)], 1)  # (n, 4)
        moved = (out.transforms[:, j] @ ph.T).transpose(1, 2)[..., :3]
        torch.testing.assert_close(moved, out.vertices[:, ids], atol=1e-5, rtol=0)
    torch.testing.assert_close(out.transforms[:, :, :3, 3], out.joints[:, :16])


def test_model_wraps_limits_and_penetration(open_model, open_asset):
    from regiongrasp_cli.hand import limits, self_contact

    _, hp = _random_pose(3, scale=1.0)
    expected = limits.joint_limit_violation(hp, torch.as_tensor(open_asset.joint_axes), torch.as_tensor(open_asset.joint_limits))
    torch.testing.assert_close(open_model.limit_violation(hp), expected)
    j = open_model(hand_pose=hp).joints
    torch.testing.assert_close(open_model.finger_penetration(j), self_contact.finger_penetration(j, torch.as_tensor(open_asset.capsule_radii)))
