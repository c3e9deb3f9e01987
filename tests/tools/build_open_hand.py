"""Build the bundled open hand (`assets/open_hand.npz`) from the CC0 MakeHuman hand in `anny`.

Run once, by a developer, with the optional extra installed:

    pip install 'regiongrasp[build-hand]'          # anny (Apache-2.0 code, CC0 data)
    ANNY_CACHE_DIR=~/.cache/anny PYTHONPATH=src python tests/tools/build_open_hand.py

What it does, step by step (every random draw comes from a fixed seed, so the same anny
version gives the same file):
1. anny's right hand (`rig='anny-hand.R', topology='hand.R'`: 1609 vertices, 21 bones)
   for N_SHAPES phenotypes drawn uniformly from adult ranges, in anny's relaxed rest pose.
2. For every shape: a canonical frame (origin at the wrist bone's head; x from the wrist to
   the middle finger's knuckle; y palmar; z = x cross y, towards the thumb), then the
   relaxed fingers straightened ("un-posed") by rotating each phalanx about its head with
   anny's own skinning weights, so that every finger points straight along its proximal
   phalanx's direction projected onto the palm plane. The thumb keeps its joint in place; its metacarpal and phalanges are aligned with the
   metacarpal's direction brought most of the way into the palm plane (`_thumb_target`).
3. The 21 bones fold into MANO's 16 joints: root, wrist and the four metacarpals -> joint 0;
   finger1 (thumb) 1-3 -> 13-15; finger2 (index) -> 1-3; finger3 (middle) -> 4-6;
   finger5 (little) -> 7-9; finger4 (ring) -> 10-12.
4. v_template = the mean flat mesh; shapedirs = the 10 leading principal components of the
   flat meshes, scaled by their standard deviation (betas ~ N(0, 1) over the sampled
   phenotypes); J_regressor = for each joint, non-negative weights (summing to 1) on its 24
   nearest template vertices that best reproduce the flat bone heads over all shapes.
5. The derived fields (vertex sets, sealed faces, joint axes and limits, named poses) come
   from the same rules as any other asset (`regiongrasp_cli.hand.derive`), except the rest
   pose, which is the relaxed anny pose expressed in this model's parameters.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

from regiongrasp_cli.hand.asset import OPEN_HAND as ASSET  # the bundled asset this script writes

N_SHAPES = 256
SEED = 0
NUM_BETAS = 10
REGRESSOR_SUPPORT = 24
# Adult phenotype ranges (anny's inputs are in [0, 1]; age 0.5 is a young adult, 1.0 old).
PHENOTYPE_RANGES = {
    "gender": (0.0, 1.0),
    "age": (0.5, 1.0),
    "muscle": (0.1, 0.9),
    "weight": (0.1, 0.9),
    "height": (0.1, 0.9),
    "proportions": (0.0, 1.0),
}
# anny bone name -> MANO joint (fold targets).
BONE_TO_JOINT = {
    "root": 0, "wrist.R": 0,
    "metacarpal1.R": 0, "metacarpal2.R": 0, "metacarpal3.R": 0, "metacarpal4.R": 0,
    "finger1-1.R": 13, "finger1-2.R": 14, "finger1-3.R": 15,
    "finger2-1.R": 1, "finger2-2.R": 2, "finger2-3.R": 3,
    "finger3-1.R": 4, "finger3-2.R": 5, "finger3-3.R": 6,
    "finger5-1.R": 7, "finger5-2.R": 8, "finger5-3.R": 9,
    "finger4-1.R": 10, "finger4-2.R": 11, "finger4-3.R": 12,
}
# anny finger number -> its three phalanx bones (thumb = 1).
FINGER_BONES = {k: tuple(f"finger{k}-{i}.R" for i in (1, 2, 3)) for k in range(1, 6)}


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a to unit vector b: (3,), (3,) -> (3, 3)."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    s = np.linalg.norm(v)
    if s < 1e-12:
        return np.eye(3)
    k = v / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    angle = np.arctan2(s, c)
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def canonical_frame(heads: np.ndarray, labels: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Origin and rows (x, y, z) of the hand frame from anny bone heads (21, 3)."""
    wrist = heads[labels.index("wrist.R")]
    x = _unit(heads[labels.index("finger3-1.R")] - wrist)
    radial = heads[labels.index("finger2-1.R")] - heads[labels.index("finger5-1.R")]
    y = _unit(np.cross(radial, x))  # palmar for a right hand
    z = np.cross(x, y)
    return wrist, np.stack([x, y, z])


def _thumb_target(direction: np.ndarray) -> np.ndarray:
    """Where the straightened thumb phalanges point: the metacarpal's direction with half of
    its palmar (y) component scaled by 0.3, so the flat hand's thumb lies close to the palm
    plane like MANO's flat hand."""
    d = direction.copy()
    d[1] *= 0.3
    return _unit(d)


def flatten_pose(heads: np.ndarray, bone_y: np.ndarray, labels: list[str], parents: list[int]):
    """World rotations (21, 3, 3) that straighten the relaxed fingers, and the posed heads.

    heads: (21, 3) bone heads in the canonical frame; bone_y: (21, 3) bone directions.
    """
    n = len(labels)
    targets: dict[int, np.ndarray] = {}
    for finger, bones in FINGER_BONES.items():
        ids = [labels.index(b) for b in bones]
        if finger == 1:
            target = _thumb_target(bone_y[ids[0]])
            straighten = ids
        else:
            d = bone_y[ids[0]].copy()
            d[1] = 0.0  # project onto the palm plane (y is the palm normal)
            target = _unit(d)
            straighten = ids
        for j in straighten:
            targets[j] = target
    world = np.tile(np.eye(3), (n, 1, 1))
    new_heads = heads.copy()
    for j in range(n):  # tree order: parents come first
        p = parents[j]
        parent_world = world[p] if p >= 0 else np.eye(3)
        local = np.eye(3)
        if j in targets:  # the extra world-axis rotation that points this bone at its target
            local = _rotation_between(_unit(parent_world @ bone_y[j]), targets[j])
        world[j] = local @ parent_world
        if p >= 0:
            new_heads[j] = new_heads[p] + parent_world @ (heads[j] - heads[p])
    return world, new_heads


def skin(vertices: np.ndarray, weights: np.ndarray, world: np.ndarray, heads: np.ndarray, new_heads: np.ndarray) -> np.ndarray:
    """Numpy LBS for the un-posing: v' = sum_j w_j (W_j (v - h_j) + h'_j). (V, 3)."""
    moved = np.einsum("jab,vjb->vja", world, vertices[:, None, :] - heads[None]) + new_heads[None]
    return np.einsum("vj,vja->va", weights, moved)


def sample_phenotypes(n: int, labels: list[str], seed: int = SEED) -> np.ndarray:
    """(n, len(labels)) phenotype inputs: the default (all 0.5) first, then uniform draws."""
    rng = np.random.default_rng(seed)
    out = np.full((n, len(labels)), 0.5)
    for k, label in enumerate(labels):
        lo, hi = PHENOTYPE_RANGES.get(label, (0.5, 0.5))
        out[1:, k] = rng.uniform(lo, hi, size=n - 1)
    return out


def anny_hands(n_shapes: int = N_SHAPES):
    """Relaxed rest meshes of anny's right hand over sampled phenotypes, as numpy."""
    import torch
    import anny

    torch.manual_seed(SEED)
    model = anny.Anny(rig="anny-hand.R", topology="hand.R")
    labels = list(model.bone_labels)
    parents = [int(p) for p in model.bone_parents]
    phen = sample_phenotypes(n_shapes, list(model.phenotype_labels))
    with torch.no_grad():
        out = model(phenotype_kwargs=torch.as_tensor(phen, dtype=model.dtype))
    faces = model.get_triangular_faces().cpu().numpy().astype(np.int64)
    num_vertices = int(model.template_vertices.shape[0])
    weights = np.zeros((num_vertices, len(labels)))
    rows = np.repeat(np.arange(num_vertices)[:, None], model.vertex_bone_indices.shape[1], axis=1)
    np.add.at(weights, (rows, model.vertex_bone_indices.cpu().numpy()), model.vertex_bone_weights.cpu().numpy())
    return dict(
        version=anny_version(),
        labels=labels,
        parents=parents,
        phenotype_labels=list(model.phenotype_labels),
        phenotypes=phen,
        faces=faces,
        weights=weights,
        rest_vertices=out["rest_vertices"].cpu().numpy(),  # (N, V, 3)
        rest_heads=out["rest_bone_heads"].cpu().numpy(),  # (N, 21, 3)
        rest_poses=out["rest_bone_poses"].cpu().numpy(),  # (N, 21, 4, 4)
    )


def anny_version() -> str:
    from importlib.metadata import version

    return version("anny")


def flat_hands(data: dict):
    """Canonical-frame flat meshes (N, V, 3), flat heads (N, 21, 3), and the relaxed-pose
    world rotations (N, 21, 3, 3) that take the flat hand back to anny's relaxed one."""
    labels, parents = data["labels"], data["parents"]
    flats, heads_out, relax = [], [], []
    for verts, heads, poses in zip(data["rest_vertices"], data["rest_heads"], data["rest_poses"]):
        origin, rows = canonical_frame(heads, labels)
        v = (verts - origin) @ rows.T
        h = (heads - origin) @ rows.T
        bone_y = _unit(np.einsum("ab,jb->ja", rows, poses[:, :3, 1]))
        world, new_heads = flatten_pose(h, bone_y, labels, parents)
        flats.append(skin(v, data["weights"], world, h, new_heads))
        heads_out.append(new_heads)
        relax.append(np.transpose(world, (0, 2, 1)))  # inverse rotations
    return np.stack(flats), np.stack(heads_out), np.stack(relax)


def fold_weights(weights: np.ndarray, labels: list[str]) -> np.ndarray:
    """(V, 21) anny bone weights -> (V, 16) MANO joint weights."""
    folded = np.zeros((weights.shape[0], 16))
    for b, label in enumerate(labels):
        folded[:, BONE_TO_JOINT[label]] += weights[:, b]
    return folded / folded.sum(1, keepdims=True)


def joint_heads(heads: np.ndarray, labels: list[str]) -> np.ndarray:
    """(N, 21, 3) bone heads -> (N, 16, 3) MANO joints (the wrist bone's head is joint 0)."""
    out = np.zeros(heads.shape[:-2] + (16, 3))
    out[..., 0, :] = heads[..., labels.index("wrist.R"), :]
    for label, j in BONE_TO_JOINT.items():
        if j > 0:
            out[..., j, :] = heads[..., labels.index(label), :]
    return out


def shape_space(flats: np.ndarray, num_betas: int = NUM_BETAS):
    """Mean (V, 3) and shapedirs (V, 3, K) scaled so betas ~ N(0, 1) over the samples."""
    n, v, _ = flats.shape
    x = flats.reshape(n, v * 3)
    mean = x.mean(0)
    u, s, vt = np.linalg.svd(x - mean, full_matrices=False)
    comps = vt[:num_betas]
    # Fix each component's sign (largest-magnitude entry positive) for a reproducible file.
    signs = np.sign(comps[np.arange(num_betas), np.abs(comps).argmax(1)])
    comps = comps * signs[:, None]
    std = s[:num_betas] / np.sqrt(n - 1)
    shapedirs = (comps * std[:, None]).T.reshape(v, 3, num_betas)
    explained = (s[:num_betas] ** 2).sum() / (s**2).sum()
    return mean.reshape(v, 3), shapedirs, float(explained)


def fit_regressor(flats: np.ndarray, joints: np.ndarray, template: np.ndarray, support: int = REGRESSOR_SUPPORT):
    """(16, V) convex vertex weights reproducing the joints over all shapes, and each joint's
    worst error over the shapes (16,) in metres."""
    from scipy.optimize import nnls

    n, v, _ = flats.shape
    reg = np.zeros((joints.shape[1], v))
    max_err = np.zeros(joints.shape[1])
    for j in range(joints.shape[1]):
        ref = joints.mean(0)[j]
        near = np.argsort(np.linalg.norm(template - ref, axis=1))[:support]
        a = flats[:, near, :].transpose(0, 2, 1).reshape(n * 3, support)  # rows: (shape, coord)
        b = joints[:, j, :].reshape(n * 3)
        lam = 10.0  # sum-to-one as a heavily weighted extra row
        a = np.vstack([a, lam * np.ones((1, support))])
        b = np.concatenate([b, [lam]])
        w, _ = nnls(a, b)
        w = w / w.sum()
        reg[j, near] = w
        pred = np.einsum("s,nsc->nc", w, flats[:, near, :])
        max_err[j] = float(np.linalg.norm(pred - joints[:, j], axis=-1).max())
    return reg, max_err


def build(n_shapes: int = N_SHAPES) -> tuple[dict, dict]:
    """All asset arrays and a report of the build's numbers."""
    from regiongrasp_cli.hand import derive
    from regiongrasp_cli.hand.asset import OPEN_HAND_ID
    from regiongrasp_cli.hand.skeleton import PARENTS

    data = anny_hands(n_shapes)
    flats, heads, relax = flat_hands(data)
    labels = data["labels"]
    joints = joint_heads(heads, labels)  # (N, 16, 3)
    template, shapedirs, explained = shape_space(flats)
    reg, reg_err = fit_regressor(flats, joints, template)
    weights = fold_weights(data["weights"], labels)
    core = dict(
        v_template=template.astype(np.float32),
        faces=data["faces"],
        weights=weights.astype(np.float32),
        j_regressor=reg.astype(np.float32),
        shapedirs=shapedirs.astype(np.float32),
        parents=np.asarray(PARENTS, dtype=np.int64),
    )
    rest = relaxed_pose(relax[0], labels, data["parents"])
    arrays = derive.derive_fields(core, rest_pose=rest)
    arrays["hand_id"] = np.asarray(OPEN_HAND_ID)
    arrays["source"] = np.asarray(
        f"open hand built from anny {data['version']} (MakeHuman data, CC0; anny code Apache-2.0); "
        "see open_hand.PROVENANCE.md"
    )
    report = dict(
        anny_version=data["version"],
        n_shapes=n_shapes,
        explained_variance=explained,
        regressor_max_error_mm_wrist=round(float(reg_err[0]) * 1000, 2),
        regressor_max_error_mm_fingers=round(float(reg_err[1:].max()) * 1000, 2),
    )
    return arrays, report


def relaxed_pose(relax: np.ndarray, labels: list[str], parents: list[int]) -> np.ndarray:
    """(45,) hand_pose axis-angle that bends the flat hand back into anny's relaxed pose.

    relax: (21, 3, 3) world rotations of the anny bones (identity where nothing was changed).
    MANO local rotations: R_local(j) = W(parent)^T W(j), with world rotations per MANO joint.
    """
    from scipy.spatial.transform import Rotation

    from regiongrasp_cli.hand.skeleton import PARENTS

    world = np.tile(np.eye(3), (16, 1, 1))
    for label, j in BONE_TO_JOINT.items():
        if j > 0:
            world[j] = relax[labels.index(label)]
    pose = np.zeros((15, 3))
    for j in range(1, 16):
        local = world[PARENTS[j]].T @ world[j]
        pose[j - 1] = Rotation.from_matrix(local).as_rotvec()
    return pose.reshape(45)


def write(arrays: dict, path: Path = ASSET) -> str:
    """Write the npz atomically; return its sha256."""
    from regiongrasp_cli.outputs import atomic_savez

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_savez(path, arrays, mode=0o644)
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    arrays, report = build()
    digest = write(arrays)
    report["sha256"] = digest
    report["bytes"] = ASSET.stat().st_size
    for k, v in report.items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
