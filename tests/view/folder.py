"""Build a real generate output folder for the viewer tests (there is no model yet).

The mug from examples/, a real region, and the bundled open hand in its pinch pose, turned so
that the thumb pulp faces the surface and moved so that it sits on the region centre; each
grasp spins the hand about the surface normal by a different angle. Metrics are made up but
plausible (names as the metrics issue uses them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
MUG = REPO / "examples" / "mug.obj"


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking unit vector a onto unit vector b."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(a @ b)
    if c < -1 + 1e-9:  # opposite: any perpendicular axis, 180 degrees
        axis = np.cross(a, [1.0, 0, 0]) if abs(a[0]) < 0.9 else np.cross(a, [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _spin(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


# On the mug's side wall, a quarter turn from the handle, at mid height (file frame, metres).
MUG_SIDE = (0.0, -0.042, 0.05)


def make_grasp_set(mesh_path: str | Path = MUG, k: int = 4, center=MUG_SIDE, gap_m: float = 0.002):
    """A GraspSet of k pinch grasps with the thumb pulp on the region centre (model frame)."""
    import torch

    from regiongrasp_cli.grasps.result import GraspSet
    from regiongrasp_cli.hand import HandModel, load_hand
    from regiongrasp_cli.hand.poses import named_pose
    from regiongrasp_cli.ops.rotations import matrix_to_axis_angle
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region

    obj = prepare_object(mesh_path)
    region = select_region(obj, center=center)
    centre = obj.frame.to_model(region.center / obj.frame.scale)  # (3,) model frame
    normal = obj.sample.normals[region.point_ids].mean(axis=0)
    normal = normal / np.linalg.norm(normal)

    asset = load_hand("open")
    model = HandModel(asset)
    pulp = np.asarray(asset.vertex_sets["thumb_pulp"])
    _, hand_pose = named_pose(asset, "pinch")
    with torch.no_grad():
        rest = model(hand_pose=torch.from_numpy(hand_pose)[None].double()).vertices[0].numpy()
    # The pulp's outward direction: from the hand's centre of mass to the pulp.
    pulp_out = rest[pulp].mean(axis=0) - rest.mean(axis=0)
    face_surface = _rotation_between(pulp_out, -normal)

    rots = np.stack([_spin(normal, 2 * np.pi * i / k) @ face_surface for i in range(k)])
    go = matrix_to_axis_angle(torch.from_numpy(rots)).numpy()
    hp = np.tile(hand_pose.astype(np.float64), (k, 1))
    with torch.no_grad():
        posed = model(global_orient=torch.from_numpy(go), hand_pose=torch.from_numpy(hp)).vertices.numpy()
    transl = (centre + gap_m * normal)[None] - posed[:, pulp].mean(axis=1)  # (k, 3)
    vertices = posed + transl[:, None, :]

    rng = np.random.default_rng(0)
    metrics = [
        {"contact_ratio": round(float(rng.uniform(0.05, 0.3)), 4),
         "penetration_depth_mm": round(float(rng.uniform(0.0, 6.0)), 3),
         "thumb_region_mm": round(float(rng.uniform(0.5, 4.0)), 3),
         "sim_displacement_cm": round(float(rng.uniform(0.1, 3.0)), 3),
         "stable": bool(rng.uniform() < 0.6)}
        for _ in range(k)
    ]
    return GraspSet(
        obj=obj, region=region, hand_id=asset.hand_id,
        global_orient=go.astype(np.float32), hand_pose=hp.astype(np.float32),
        betas=np.zeros((k, 10), np.float32), transl=transl.astype(np.float32),
        vertices=vertices.astype(np.float32),
        faces=model.faces.numpy(), sealed_faces=model.sealed_faces.numpy(),
        vertex_sets={n: np.asarray(v) for n, v in asset.vertex_sets.items()},
        metrics=metrics, meta={"version": "test", "command": "tests/view/folder.py", "seed": 0},
    )


def make_output_folder(out_dir: str | Path, k: int = 4, **kwargs) -> Path:
    """Write a real output folder of k grasps to out_dir (which must not exist)."""
    from regiongrasp_cli.rundir.write import write_run

    return write_run(make_grasp_set(k=k, **kwargs).run_content(), out_dir)
