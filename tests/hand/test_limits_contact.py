"""Joint limits, finger self-penetration and the named poses."""

import numpy as np
import pytest
import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand import limits, self_contact
from regiongrasp_cli.hand.poses import POSE_NAMES, named_pose


def _axes(asset):
    return torch.as_tensor(asset.joint_axes), torch.as_tensor(asset.joint_limits)


def test_limit_violation_is_zero_inside_and_measures_the_excess(open_asset):
    axes, lim = _axes(open_asset)
    assert float(limits.joint_limit_violation(torch.zeros(1, 45), axes, lim)) == 0.0
    ang = torch.zeros(2, 15, 3)
    ang[0, 1, 0] = np.radians(60)  # index PIP flexed 60 deg: inside 0..105
    ang[1, 1, 0] = np.radians(-35)  # index PIP hyperextended 35 deg: 30 beyond -5
    viol = limits.joint_limit_violation(limits.pose_from_angles(ang, axes), axes, lim)
    assert float(viol[0]) == pytest.approx(0.0, abs=1e-6)
    assert float(viol[1]) == pytest.approx(np.radians(30), abs=1e-4)
    ang2 = limits.joint_angles(limits.pose_from_angles(ang, axes), axes)
    torch.testing.assert_close(ang2, ang, atol=1e-5, rtol=0)


def test_limits_table_is_sane():
    lim = limits.anatomical_limits()
    assert lim.shape == (15, 3, 2) and (lim[..., 0] < lim[..., 1]).all()
    assert np.degrees(lim[0, 0, 1]) == pytest.approx(90)  # index MCP flexion (AAOS)


def _posed(model, asset, name):
    go, hp = named_pose(asset, name)
    return model(global_orient=torch.as_tensor(go)[None], hand_pose=torch.as_tensor(hp)[None])


@pytest.mark.parametrize("name", POSE_NAMES)
def test_named_poses_keep_fingers_apart(open_model, open_asset, name):
    out = _posed(open_model, open_asset, name)
    pen = self_contact.finger_penetration(out.joints, torch.as_tensor(open_asset.capsule_radii))
    assert float(pen) < 0.001, f"{name}: {float(pen) * 1000:.2f} mm"


def test_fist_and_pinch_are_within_limits(open_asset):
    axes, lim = _axes(open_asset)
    for name in ("fist", "pinch", "flat"):
        _, hp = named_pose(open_asset, name)
        assert float(limits.joint_limit_violation(torch.as_tensor(hp)[None], axes, lim)) < np.radians(5), name


def test_fist_is_closed(open_model, open_asset):
    out = _posed(open_model, open_asset, "fist")
    flat = _posed(open_model, open_asset, "flat")
    ext = lambda v: float(v[0, :, 0].max() - v[0, :, 0].min())  # noqa: E731
    assert ext(out.vertices) < 0.65 * ext(flat.vertices)  # fingers folded back along x
    # Fingertips end up near the palm, below the knuckles.
    tips = out.joints[0, 17:21]
    knuckles = out.joints[0, [1, 4, 10, 7]]
    assert (tips[:, 0] < knuckles[:, 0]).all()


def test_crossing_fingers_are_measured(open_model, open_asset):
    axes, _ = _axes(open_asset)
    ang = torch.zeros(1, 15, 3)
    ang[0, 0, 1] = np.radians(35)  # index MCP turned towards the little finger...
    ang[0, 3, 1] = np.radians(-35)  # ...middle MCP towards the thumb: they cross
    out = open_model(hand_pose=limits.pose_from_angles(ang, axes))
    pen = self_contact.finger_penetration(out.joints, torch.as_tensor(open_asset.capsule_radii))
    assert float(pen) > 0.005


def test_pinch_brings_thumb_pulp_to_the_index_pad(open_model, open_asset):
    out = _posed(open_model, open_asset, "pinch")
    v = out.vertices[0]
    pulp = v[open_asset.vertex_sets["thumb_pulp"]].mean(0)
    pad = v[open_asset.vertex_sets["tip_index"]].mean(0)
    assert float((pulp - pad).norm()) < 0.012
    flat = _posed(open_model, open_asset, "flat").vertices[0]
    assert float((flat[open_asset.vertex_sets["thumb_pulp"]].mean(0) - flat[open_asset.vertex_sets["tip_index"]].mean(0)).norm()) > 0.05


def test_penetration_has_gradients(open_model, open_asset):
    hp = torch.zeros(1, 45)
    axes, _ = _axes(open_asset)
    ang = torch.zeros(1, 15, 3)
    ang[0, 0, 1] = np.radians(35)
    ang[0, 3, 1] = np.radians(-35)
    hp = limits.pose_from_angles(ang, axes).requires_grad_()
    out = open_model(hand_pose=hp)
    self_contact.finger_penetration(out.joints, torch.as_tensor(open_asset.capsule_radii)).sum().backward()
    assert torch.isfinite(hp.grad).all() and hp.grad.abs().sum() > 0


def test_unknown_pose(open_asset):
    with pytest.raises(InputError, match="unknown pose"):
        named_pose(open_asset, "wave")
