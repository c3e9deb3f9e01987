"""Fields derived by rule from any MANO-layout asset: vertex sets, sealed faces, joint axes.

The same rules run on the bundled open hand and on a user's MANO file, so every asset has the
same named sets. Inputs are the template (V, 3), faces (F, 3), skinning weights (V, 16) and
joint regressor (16, V); the joint order is MANO's (see `skeleton`).

The hand frame is read from the template's joints (right hands):
- x: wrist -> middle finger knuckle (joint 4), the direction the fingers point;
- y: palmar normal, unit(radial x x) with radial = index knuckle - little knuckle;
- z = x cross y, towards the thumb (radial side).
"""

from __future__ import annotations

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.geometry.normals import vertex_normals
from regiongrasp_cli.hand.skeleton import FINGER_JOINTS, TIP_ORDER

PAD_NORMAL_COS = 0.5  # fingertip pads face within 60 degrees of the pad direction
PAD_SPAN = (0.35, 0.97)  # along the distal segment, as a fraction of joint -> tip length
PULP_NORMAL_COS = 0.34  # the thumb pulp: within 70 degrees, over most of the segment
PULP_SPAN = (0.1, 1.0)
PALM_NORMAL_COS = 0.6  # palm candidates face within ~53 degrees of the palmar normal
PALM_SPAN = (0.1, 0.95)  # wrist -> knuckle line, fraction of the wrist-to-middle-knuckle length


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def hand_frame(joints: np.ndarray) -> np.ndarray:
    """Rows x (fingers), y (palmar), z (thumb side) from the 16 template joints: (3, 3)."""
    x = _unit(joints[4] - joints[0])
    radial = joints[1] - joints[7]
    y = _unit(np.cross(radial, x))
    y = _unit(y - (y @ x) * x)
    return np.stack([x, y, np.cross(x, y)])


def dominant_joint(weights: np.ndarray) -> np.ndarray:
    """(V,) the joint each vertex is skinned to most."""
    return weights.argmax(1)


def finger_groups(weights: np.ndarray) -> dict[str, np.ndarray]:
    """finger_<name>: vertices skinned mostly to one of that finger's three joints."""
    dom = dominant_joint(weights)
    return {f"finger_{name}": np.flatnonzero(np.isin(dom, joints)) for name, joints in FINGER_JOINTS.items()}


def tip_vertices(vertices: np.ndarray, weights: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(5,) one tip vertex per finger (thumb, index, middle, ring, little): of the vertices
    skinned mostly to the distal joint, the one furthest along the distal segment's direction
    (the direction from the middle joint to the distal joint)."""
    dom = dominant_joint(weights)
    tips = []
    for name in TIP_ORDER:
        _, mid, distal = FINGER_JOINTS[name]
        ids = np.flatnonzero(dom == distal)
        u = _unit(joints[distal] - joints[mid])
        tips.append(ids[np.argmax((vertices[ids] - joints[distal]) @ u)])
    return np.asarray(tips, dtype=np.int64)


def pad_directions(vertices: np.ndarray, weights: np.ndarray, joints: np.ndarray, tips: np.ndarray) -> np.ndarray:
    """(5, 3) the palmar direction of each distal segment (thumb, index, middle, ring, little),
    perpendicular to the segment.

    Fingers: the hand's palmar normal. Thumb: its distal segment is flatter across its pad
    than along it, so the pad direction is the segment's axis of least spread (after removing
    the along-segment direction), signed to face the palm side and the fingers
    (positive on palmar normal + direction to the index knuckle).
    """
    frame = hand_frame(joints)
    dom = dominant_joint(weights)
    out = []
    for k, name in enumerate(TIP_ORDER):
        _, mid, distal = FINGER_JOINTS[name]
        u = _unit(vertices[tips[k]] - joints[distal])
        if name != "thumb":
            p = frame[1] - (frame[1] @ u) * u
        else:
            pts = vertices[dom == distal] - vertices[dom == distal].mean(0)
            pts = pts - np.outer(pts @ u, u)
            evals, evecs = np.linalg.eigh(pts.T @ pts)
            # eigh sorts ascending; the along-segment direction was removed (eigenvalue ~0).
            order = np.argsort(evals)
            p = evecs[:, order[1]]
            towards = frame[1] + _unit(joints[1] - joints[distal])
            if p @ towards < 0:
                p = -p
        out.append(_unit(p - (p @ u) * u))
    return np.stack(out)


def pads(vertices, faces, weights, joints, tips, directions, span=PAD_SPAN, normal_cos=PAD_NORMAL_COS) -> dict[str, np.ndarray]:
    """tip_<finger>: the palmar pad of each distal segment: vertices skinned mostly to the
    distal joint, within `span` of the way from the distal joint to the tip, whose normals
    face within acos(normal_cos) of the pad direction and which lie on that side of the axis."""
    normals = vertex_normals(vertices, faces)
    dom = dominant_joint(weights)
    out = {}
    for k, name in enumerate(TIP_ORDER):
        distal = FINGER_JOINTS[name][2]
        ids = np.flatnonzero(dom == distal)
        axis = vertices[tips[k]] - joints[distal]
        length = np.linalg.norm(axis)
        u = axis / length
        rel = vertices[ids] - joints[distal]
        t = rel @ u / length
        side = rel @ directions[k]
        keep = (t >= span[0]) & (t <= span[1]) & (normals[ids] @ directions[k] >= normal_cos) & (side > 0)
        out[f"tip_{name}"] = ids[keep]
    return out


def palm(vertices, faces, weights, joints) -> np.ndarray:
    """Palm contact candidates: vertices skinned mostly to the wrist joint whose normals face
    the palmar side, between the wrist and the knuckles."""
    frame = hand_frame(joints)
    normals = vertex_normals(vertices, faces)
    dom = dominant_joint(weights)
    length = (joints[4] - joints[0]) @ frame[0]
    s = (vertices - joints[0]) @ frame[0] / length
    keep = (dom == 0) & (normals @ frame[1] >= PALM_NORMAL_COS) & (s >= PALM_SPAN[0]) & (s <= PALM_SPAN[1])
    return np.flatnonzero(keep)


def boundary_loops(faces: np.ndarray) -> list[np.ndarray]:
    """Closed boundary loops, each ordered along its faces' winding (half-edge a -> b), largest first."""
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = {tuple(e) for e in half.tolist()}
    boundary = [(a, b) for a, b in half.tolist() if (b, a) not in key]
    nxt = {}
    for a, b in boundary:
        if a in nxt:
            raise InputError("the hand mesh's boundary is not a set of simple loops (non-manifold)")
        nxt[a] = b
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        loops.append(np.asarray(loop, dtype=np.int64))
    return sorted(loops, key=len, reverse=True)


def seal_faces(faces: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """Close one boundary loop with a fan from its first vertex (no vertex added), wound to
    match the mesh: faces (F, 3) -> (F + n - 2, 3). The wrist loop is a near-planar convex
    ring, which such a fan triangulates without overlaps."""
    if len(loop) < 3:
        return faces.copy()
    cap = np.stack([np.full(len(loop) - 2, loop[0]), loop[2:], loop[1:-1]], axis=1)
    return np.concatenate([faces, cap]).astype(np.int64)


def joint_axes(joints: np.ndarray, tip_points: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(15, 3, 3) per joint 1-15, rows (flexion axis, abduction axis, twist axis).

    twist t = the bone direction (joint -> next joint, or -> the tip vertex); abduction a = the
    finger's pad direction made perpendicular to t; flexion f = t x a, so a positive rotation
    about f bends the bone towards its palmar side. Positive abduction (about a) turns the
    bone towards -f.
    """
    out = np.zeros((15, 3, 3))
    for k, name in enumerate(TIP_ORDER):
        chain = FINGER_JOINTS[name]
        for i, j in enumerate(chain):
            end = joints[chain[i + 1]] if i < 2 else tip_points[k]
            t = _unit(end - joints[j])
            a = _unit(directions[k] - (directions[k] @ t) * t)
            out[j - 1] = np.stack([np.cross(t, a), a, t])
    return out


def derive_fields(core: dict, rest_pose: np.ndarray | None = None) -> dict:
    """Every derived array of an asset, from its core arrays (v_template, faces, weights,
    j_regressor, shapedirs, parents). rest_pose: (45,) the relaxed pose, else a gentle curl."""
    from regiongrasp_cli.hand import limits, poses, self_contact

    v = np.asarray(core["v_template"], dtype=np.float64)
    faces = np.asarray(core["faces"], dtype=np.int64)
    weights = np.asarray(core["weights"], dtype=np.float64)
    joints = np.asarray(core["j_regressor"], dtype=np.float64) @ v
    tips = tip_vertices(v, weights, joints)
    directions = pad_directions(v, weights, joints, tips)
    sets = {}
    sets.update(pads(v, faces, weights, joints, tips, directions))
    # The thumb pulp: the same rule over more of the distal segment and a wider cone.
    sets["thumb_pulp"] = pads(v, faces, weights, joints, tips, directions, PULP_SPAN, PULP_NORMAL_COS)["tip_thumb"]
    sets["palm"] = palm(v, faces, weights, joints)
    loops = boundary_loops(faces)
    sets["wrist_loop"] = loops[0] if loops else np.zeros(0, dtype=np.int64)
    sets.update(finger_groups(weights))
    sealed = seal_faces(faces, sets["wrist_loop"]) if loops else faces.copy()
    axes = joint_axes(joints, v[tips], directions)
    radii = self_contact.capsule_radii(v, weights, np.concatenate([joints, v[tips]]))
    out = dict(core)
    out.update(
        sealed_faces=sealed,
        tip_vertex_ids=tips,
        joint_axes=axes.astype(np.float32),
        joint_limits=limits.anatomical_limits().astype(np.float32),
        capsule_radii=radii.astype(np.float32),
    )
    for name, ids in sets.items():
        out[f"vs__{name}"] = np.asarray(ids, dtype=np.int64)
    named = poses.build_named_poses(out, rest_pose=rest_pose)
    for name, pose in named.items():
        out[f"pose__{name}"] = np.asarray(pose, dtype=np.float32)
    return out
