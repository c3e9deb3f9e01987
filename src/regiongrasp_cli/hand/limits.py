"""Anatomical joint limits per joint, and how far a pose is outside them.

Each finger joint j (1-15) has three axes from `derive.joint_axes`, stored in the asset as
`joint_axes` (15, 3, 3), rows (flexion, abduction, twist), in the template frame. A pose's
angle about each axis is read as the projection of the joint's axis-angle vector on that axis:
exact for a rotation about one axis, a first-order approximation for combined rotations
(good to a few degrees below ~60 degrees of combined off-axis motion).

Sign conventions: positive flexion bends the bone towards the palm (its pad side); negative
flexion is hyperextension. Positive abduction turns the bone about its pad direction (for
the four fingers: towards the little-finger side). Twist is axial rotation about the bone.

Ranges, in degrees (lo, hi). Sources:
- [AAOS] American Academy of Orthopaedic Surgeons (1965), "Joint Motion: Method of Measuring
  and Recording": finger MCP flexion 0-90 / hyperextension 45; PIP 0-100; DIP 0-90 /
  hyperextension 10; thumb CMC abduction 0-70, flexion 15, extension 20; thumb MCP 0-50;
  thumb IP 0-80 / hyperextension 20; finger abduction at the MCP about 20.
- [Hume] Hume MC, Gellman H, McKellop H, Brumfield RH (1990), "Functional range of motion of
  the joints of the hand", J Hand Surg Am 15(2):240-243: active MCP ~100, PIP ~105, DIP ~85;
  thumb MCP ~56, IP ~73.
Twist and the off-axis ranges of the hinge joints (PIP, DIP, thumb MCP and IP) are small
allowances for soft tissue and measurement, not anatomical motion; the thumb CMC twist
allows the pronation that comes with opposition.
"""

from __future__ import annotations

import numpy as np
import torch

# (flexion, abduction, twist) ranges in degrees.
FINGER_MCP = ((-30.0, 90.0), (-20.0, 20.0), (-10.0, 10.0))  # AAOS 90 / -45 passive; Hume ~100
FINGER_PIP = ((-5.0, 105.0), (-5.0, 5.0), (-5.0, 5.0))  # AAOS 0-100; Hume 105
FINGER_DIP = ((-10.0, 90.0), (-5.0, 5.0), (-5.0, 5.0))  # AAOS 0-90, -10
THUMB_CMC = ((-20.0, 60.0), (-30.0, 45.0), (-20.0, 40.0))  # AAOS abduction 70, flex 15, ext 20
THUMB_MCP = ((-10.0, 60.0), (-10.0, 10.0), (-10.0, 10.0))  # AAOS 0-50; Hume 56
THUMB_IP = ((-20.0, 85.0), (-5.0, 5.0), (-5.0, 5.0))  # AAOS 0-80, -20; Hume 73

_BY_JOINT = {}
for _chain in ((1, 2, 3), (4, 5, 6), (7, 8, 9), (10, 11, 12)):
    for _j, _rng in zip(_chain, (FINGER_MCP, FINGER_PIP, FINGER_DIP)):
        _BY_JOINT[_j] = _rng
for _j, _rng in zip((13, 14, 15), (THUMB_CMC, THUMB_MCP, THUMB_IP)):
    _BY_JOINT[_j] = _rng


def anatomical_limits() -> np.ndarray:
    """(15, 3, 2) radians: joint 1-15, axis (flexion, abduction, twist), (lo, hi)."""
    return np.radians(np.array([_BY_JOINT[j] for j in range(1, 16)], dtype=np.float64))


def joint_angles(hand_pose: torch.Tensor, axes: torch.Tensor) -> torch.Tensor:
    """Angles about each joint's (flexion, abduction, twist) axes.

    Args:
        hand_pose: (B, 45) axis-angle of joints 1-15.
        axes: (15, 3, 3) rows (flexion, abduction, twist) per joint.
    Returns:
        (B, 15, 3) radians.
    """
    aa = hand_pose.reshape(hand_pose.shape[0], 15, 3)
    return torch.einsum("bjc,jkc->bjk", aa, axes.to(aa))


def pose_from_angles(angles: torch.Tensor, axes: torch.Tensor) -> torch.Tensor:
    """Inverse of `joint_angles` (exact for one axis per joint): (B, 15, 3) -> (B, 45)."""
    return torch.einsum("bjk,jkc->bjc", angles, axes.to(angles)).reshape(angles.shape[0], 45)


def joint_limit_violation(hand_pose: torch.Tensor, axes: torch.Tensor, limits: torch.Tensor) -> torch.Tensor:
    """How far each pose is outside the limits: the sum over joints and axes of the angle
    beyond the range, in radians (0 inside). Differentiable.

    Args:
        hand_pose: (B, 45); axes: (15, 3, 3); limits: (15, 3, 2) radians.
    Returns:
        (B,).
    """
    ang = joint_angles(hand_pose, axes)
    lim = limits.to(ang)
    over = torch.relu(lim[..., 0] - ang) + torch.relu(ang - lim[..., 1])
    return over.flatten(1).sum(1)


def clamp_pose(hand_pose: torch.Tensor, axes: torch.Tensor, limits: torch.Tensor) -> torch.Tensor:
    """Project poses into the limits, each joint's angle about each axis clamped to its range.

    Args:
        hand_pose: (B, 45); axes: (15, 3, 3); limits: (15, 3, 2) radians.
    Returns:
        (B, 45).
    """
    ang = joint_angles(hand_pose, axes)
    lim = limits.to(ang)
    ang = torch.minimum(torch.maximum(ang, lim[..., 0]), lim[..., 1])
    return pose_from_angles(ang, axes)
