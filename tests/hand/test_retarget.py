"""fitting.retarget: a MANO-layout hand fitted to MANO-posed and open-hand-posed hands."""

import numpy as np
import pytest
import torch

from regiongrasp_cli.fitting.retarget import (fit_hand, initial_parameters, kabsch, rotation_between,
                                              surface_error_mm)
from regiongrasp_cli.hand import HandModel
from regiongrasp_cli.hand.limits import pose_from_angles
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One torch thread, as generate runs (--threads 1): on a busy machine more wait on each other."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def mano_model(mano_file):
    from regiongrasp_cli.hand.mano import convert_mano

    return HandModel(convert_mano(mano_file[0].read_bytes(), "mano-test", "synthetic"))  # no cache written


def _posed(model, batch: int, seed: int, betas_scale: float = 0.8, spread: float = 0.6):
    """Hands of `model` posed by known parameters: joint angles inside the limits (a share
    `spread` of each range), a random wrist rotation, shape and translation."""
    g = torch.Generator().manual_seed(seed)
    lim = model.joint_limits
    mid = lim.mean(-1)
    ang = mid + spread * (lim[..., 1] - lim[..., 0]) * (torch.rand(batch, 15, 3, generator=g) - 0.5)
    params = dict(global_orient=torch.randn(batch, 3, generator=g), hand_pose=pose_from_angles(ang, model.joint_axes),
                  betas=betas_scale * torch.randn(batch, model.num_betas, generator=g),
                  transl=0.1 * torch.randn(batch, 3, generator=g))
    with torch.no_grad():
        return params, model(**params)


def test_kabsch_and_rotation_between_on_known_geometry():
    g = torch.Generator().manual_seed(0)
    src = torch.randn(6, 3, generator=g)
    rot = axis_angle_to_matrix(torch.tensor([[0.3, -1.2, 0.5], [2.0, 0.1, 0.0]]))
    t = torch.tensor([[0.1, 0.2, 0.3], [-1.0, 0.0, 2.0]])
    r, tt = kabsch(src, (rot @ src.T).transpose(1, 2) + t[:, None])
    torch.testing.assert_close(r, rot, atol=1e-5, rtol=0)
    torch.testing.assert_close(tt, t, atol=1e-5, rtol=0)
    a, b = torch.randn(5, 3, generator=g), torch.randn(5, 3, generator=g)
    turned = (rotation_between(a, b) @ a[..., None])[..., 0]
    torch.testing.assert_close(torch.nn.functional.normalize(turned, dim=-1), torch.nn.functional.normalize(b, dim=-1),
                               atol=1e-5, rtol=0)


def test_surface_error_is_the_offset_of_a_shifted_square():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    shifted = v + [0, 0, 0.002]
    np.testing.assert_allclose(surface_error_mm(v[None], f, v[None], f), [0.0], atol=1e-9)
    np.testing.assert_allclose(surface_error_mm(v[None], f, shifted[None], f), [2.0], atol=1e-9)


def test_the_start_puts_every_joint_of_a_mean_shape_hand_in_place(mano_model):
    _, out = _posed(mano_model, 4, seed=1, betas_scale=0.0)
    go, hp, tr = initial_parameters(mano_model, out.joints)
    with torch.no_grad():
        start = mano_model(global_orient=go, hand_pose=hp, transl=tr)
    err_mm = (start.joints - out.joints).norm(dim=-1) * 1e3  # (B, 21)
    assert err_mm[:, :16].max() < 0.05, err_mm  # bone directions fix the 16 joints
    assert err_mm[:, 16:].max() < 3.0, err_mm  # tips are skinned vertices off the bone axis: twist is left


def test_mano_posed_by_known_parameters_is_recovered(mano_model):
    _, out = _posed(mano_model, 4, seed=2)
    fit = fit_hand(mano_model, out.joints, out.vertices, mano_model.faces.numpy())
    vertex_mm = ((fit.vertices - out.vertices).norm(dim=-1).mean(1) * 1e3).numpy()
    assert (fit.joint_error_mm < 1.0).all(), fit.joint_error_mm
    assert (fit.surface_error_mm < 1.0).all(), fit.surface_error_mm
    assert (vertex_mm < 2.0).all(), vertex_mm  # same topology: vertex to vertex
    # The written parameters pose the fitted mesh, and a second fit is the same.
    with torch.no_grad():
        again = mano_model(global_orient=fit.global_orient, hand_pose=fit.hand_pose, betas=fit.betas, transl=fit.transl)
    torch.testing.assert_close(again.vertices, fit.vertices, atol=1e-6, rtol=0)
    twice = fit_hand(mano_model, out.joints, out.vertices, mano_model.faces.numpy())
    torch.testing.assert_close(twice.hand_pose, fit.hand_pose, atol=0, rtol=0)


def test_open_hand_poses_fit_the_mano_layout_model(mano_model, open_model, open_asset):
    poses = torch.as_tensor(np.stack([open_asset.poses[k] for k in ("fist", "pinch", "rest")]))
    with torch.no_grad():
        out = open_model(global_orient=poses[:, :3] + 0.4, hand_pose=poses[:, 3:], transl=torch.full((3, 3), 0.05))
    fit = fit_hand(mano_model, out.joints, out.vertices, open_asset.faces)
    assert (fit.joint_error_mm < 1.5).all() and (fit.surface_error_mm < 1.5).all(), (fit.joint_error_mm, fit.surface_error_mm)


def test_the_errors_are_measured_not_assumed(mano_model):
    """A fit stopped at its start (no steps) reports larger errors than the full fit."""
    from dataclasses import replace

    from regiongrasp_cli.fitting.retarget import RetargetConfig

    _, out = _posed(mano_model, 2, seed=3, betas_scale=2.0)
    faces = mano_model.faces.numpy()
    start = fit_hand(mano_model, out.joints, out.vertices, faces, replace(RetargetConfig(), steps=0))
    full = fit_hand(mano_model, out.joints, out.vertices, faces)
    assert (start.joint_error_mm > 2 * full.joint_error_mm).all(), (start.joint_error_mm, full.joint_error_mm)
    assert (start.surface_error_mm > 2 * full.surface_error_mm).all(), (start.surface_error_mm, full.surface_error_mm)
