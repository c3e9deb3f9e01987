"""Named hand poses: flat, rest, fist, pinch, built from each asset's own joint axes.

A pose is (global_orient (3,), hand_pose (45,)) axis-angle. They are computed once when an
asset is built or converted (`build_named_poses`) and stored in it as `pose__<name>` (48,).

- flat: hand_pose = 0 (the template).
- rest: a relaxed hand (the open hand's relaxed anny pose; MANO's hands_mean; otherwise a
  gentle curl).
- fist: fingers flexed at every joint (angles below), thumb folded over the index and middle.
- pinch: index and thumb curled so that the thumb pulp meets the index fingertip pad: the
  thumb's and index's angles are solved by a short deterministic gradient descent on the LBS.
"""

from __future__ import annotations

import numpy as np
import torch

from regiongrasp_cli.hand.skeleton import FINGER_JOINTS

POSE_NAMES = ("flat", "rest", "fist", "pinch")

# (flexion, abduction, twist) degrees per joint of each finger, proximal to distal.
_FIST_FINGER = ((85.0, 0.0, 0.0), (100.0, 0.0, 0.0), (60.0, 0.0, 0.0))
_FIST_THUMB = ((35.0, 25.0, 20.0), (45.0, 0.0, 0.0), (55.0, 0.0, 0.0))
_CURL = ((20.0, 0.0, 0.0), (25.0, 0.0, 0.0), (15.0, 0.0, 0.0))
_PINCH_INDEX = ((30.0, 0.0, 0.0), (35.0, 0.0, 0.0), (15.0, 0.0, 0.0))
_PINCH_OTHERS = ((35.0, 0.0, 0.0), (50.0, 0.0, 0.0), (30.0, 0.0, 0.0))


def _angles(per_finger: dict[str, tuple]) -> np.ndarray:
    """{finger: three (flex, abd, twist)} -> (15, 3) radians by joint 1-15."""
    out = np.zeros((15, 3))
    for name, rows in per_finger.items():
        for j, row in zip(FINGER_JOINTS[name], rows):
            out[j - 1] = np.radians(row)
    return out


def _pose(angles: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(15, 3) angles on the joints' axes -> (45,) axis-angle (sum of the axis components)."""
    return np.einsum("jk,jkc->jc", angles, axes).reshape(45)


def _solve_thumb(arrays: dict, start: np.ndarray, target: str, steps: int = 300) -> np.ndarray:
    """Adjust the thumb's (flex, abd, twist) angles (and for a pinch the index finger's) from
    `start` (15, 3) radians so that the thumb pulp's centroid reaches a target, staying within the joint limits and (weighted
    heavily) out of the other fingers' capsules.

    target: "index_pad" (the index fingertip pad's centroid: a pinch) or "index_middle"
    (the middle of the index and middle fingers' middle phalanges: a fist).
    Returns (45,) hand_pose.
    """
    from regiongrasp_cli.hand import lbs, limits, self_contact
    from regiongrasp_cli.ops.rotations import axis_angle_to_matrix

    f64 = torch.float64
    v = torch.as_tensor(arrays["v_template"], dtype=f64)
    w = torch.as_tensor(arrays["weights"], dtype=f64)
    reg = torch.as_tensor(arrays["j_regressor"], dtype=f64)
    sd = torch.as_tensor(arrays["shapedirs"], dtype=f64)
    parents = tuple(int(p) for p in arrays["parents"])
    axes = torch.as_tensor(arrays["joint_axes"], dtype=f64)
    lim = torch.as_tensor(arrays["joint_limits"], dtype=f64)
    radii = torch.as_tensor(arrays["capsule_radii"], dtype=f64)
    tips = torch.as_tensor(arrays["tip_vertex_ids"])
    pulp = torch.as_tensor(arrays["vs__thumb_pulp"])
    pad = torch.as_tensor(arrays["vs__tip_index"])
    base = torch.as_tensor(start, dtype=f64).reshape(1, 15, 3)
    # Free joints: the thumb's (13-15); for a pinch also the index finger's (1-3).
    free = torch.zeros(15, 3, dtype=f64)
    free[12:] = 1.0
    if target == "index_pad":
        free[:3] = 1.0
    delta = torch.zeros(15, 3, dtype=f64, requires_grad=True)
    opt = torch.optim.Adam([delta], lr=0.03)

    def pose() -> torch.Tensor:
        return limits.pose_from_angles(base + (delta * free)[None], axes)

    for _ in range(steps):
        hp = pose()
        rot = axis_angle_to_matrix(torch.cat([torch.zeros(1, 1, 3, dtype=f64), hp.reshape(1, 15, 3)], 1))
        verts, joints, _ = lbs.lbs(rot, None, v, sd, reg, w, parents)
        if target == "index_pad":
            goal = verts[0, pad].mean(0)
        else:
            goal = (joints[0, 2] + joints[0, 3] + joints[0, 5] + joints[0, 6]) / 4
        gap = (verts[0, pulp].mean(0) - goal).square().sum()
        j21 = torch.cat([joints, verts[:, tips]], dim=1)
        pen = self_contact.finger_penetration(j21, radii)
        loss = gap + 100.0 * pen.square().sum() + 0.01 * limits.joint_limit_violation(hp, axes, lim).square().sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return pose()[0].numpy()


def build_named_poses(arrays: dict, rest_pose: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """name -> (48,) [global_orient, hand_pose] for every name in POSE_NAMES.

    arrays: an asset's arrays, with joint_axes, joint_limits and the vertex sets (vs__*).
    """
    axes = np.asarray(arrays["joint_axes"], dtype=np.float64)
    zero3 = np.zeros(3)
    if rest_pose is None:
        rest_pose = _pose(_angles({n: _CURL for n in FINGER_JOINTS}), axes)
    start = _angles({"index": _PINCH_INDEX, "middle": _PINCH_OTHERS, "ring": _PINCH_OTHERS,
                     "little": _PINCH_OTHERS, "thumb": ((20.0, 10.0, 10.0), (20.0, 0.0, 0.0), (20.0, 0.0, 0.0))})
    fist_angles = _angles({n: (_FIST_THUMB if n == "thumb" else _FIST_FINGER) for n in FINGER_JOINTS})
    # Hundreds of tiny ops: one thread is much faster than a contended pool (and the
    # result does not depend on the thread count in float64 for ops this small).
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        pinch = _solve_thumb(arrays, start, "index_pad")
        fist = _solve_thumb(arrays, fist_angles, "index_middle")
    finally:
        torch.set_num_threads(threads)
    return {
        "flat": np.zeros(48),
        "rest": np.concatenate([zero3, np.asarray(rest_pose, dtype=np.float64).reshape(45)]),
        "fist": np.concatenate([zero3, fist]),
        "pinch": np.concatenate([zero3, pinch]),
    }


def named_pose(asset, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(global_orient (3,), hand_pose (45,)) float32 of a named pose of an asset."""
    from regiongrasp_cli.errors import InputError

    if name not in asset.poses:
        raise InputError(f"unknown pose {name!r}; choose one of {', '.join(sorted(asset.poses))}")
    pose = np.asarray(asset.poses[name], dtype=np.float32)
    return pose[:3].copy(), pose[3:].copy()
