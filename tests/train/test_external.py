"""ObMan and GRAB importers on tiny files of the published layouts, with a synthetic MANO file."""

from __future__ import annotations

import hashlib
import json
import pickle
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial.transform import Rotation

from regiongrasp_cli.dataset.format import read_grasp_dataset
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand import HandModel
from regiongrasp_cli.train import external
from regiongrasp_cli.train.grab import import_grab
from regiongrasp_cli.train.obman import import_obman

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "hand"))
from synthetic_mano import malicious_bytes, synthetic_mano_bytes  # noqa: E402


@pytest.fixture(scope="module")
def mano(tmp_path_factory):
    """(path of a synthetic MANO_RIGHT.pkl, its HandAsset, HandModel)."""
    from regiongrasp_cli.hand.mano import convert_mano

    data, _ = synthetic_mano_bytes()
    path = tmp_path_factory.mktemp("mano") / "MANO_RIGHT.pkl"
    path.write_bytes(data)
    asset = convert_mano(data, f"mano-{hashlib.sha256(data).hexdigest()[:8]}", "synthetic")
    return path, asset, HandModel(asset)


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "cache"))


RADIUS = 0.4  # ShapeNet-normalised units; ObMan scales by obj_scale. A sphere: one contact region


def pose(model, go, hp, transl, betas=None):
    f = lambda x: torch.as_tensor(np.asarray(x, np.float32))[None]  # noqa: E731
    with torch.no_grad():
        b = None if betas is None else f(betas)
        return model(global_orient=f(go), hand_pose=f(hp), transl=f(transl), betas=b).vertices[0].double().numpy()


def touching(model, asset, mesh, rng, gap=0.0):
    """Hand parameters (object frame) whose first thumb-pulp vertex sits `gap` outside a face
    centre of `mesh` (on it by default: the pulp's nearest surface point), and that point."""
    go = Rotation.random(random_state=rng.integers(1 << 31)).as_rotvec()
    hp = asset.poses["pinch"][3:].astype(np.float64)
    face = int(rng.integers(len(mesh.faces)))
    q = mesh.triangles_center[face]
    v = pose(model, go, hp, np.zeros(3))
    transl = q + gap * mesh.face_normals[face] - v[asset.vertex_sets["thumb_pulp"][0]]
    return go, hp, transl, q


def random_rigid(rng):
    a = np.eye(4)
    a[:3, :3] = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    a[:3, 3] = rng.uniform(-0.3, 0.3, 3)
    return a


def make_obman(root: Path, model, asset, rng):
    """A 3-sample ObMan tree: two grasps touching the box (hand_pose stored absolute, then
    relative to MANO's mean), one hand far from it. Returns the object-frame truths."""
    mesh_dir = root / "ShapeNetCore.v2" / "02876657" / "abc123" / "models"
    mesh_dir.mkdir(parents=True)
    trimesh.creation.icosphere(subdivisions=3, radius=RADIUS).export(mesh_dir / "model_normalized.obj")
    meta_dir = root / "obman" / "train" / "meta"
    meta_dir.mkdir(parents=True)
    scale = 0.1
    obj = trimesh.creation.icosphere(subdivisions=3, radius=RADIUS)
    obj.apply_scale(scale)
    mean = asset.poses["rest"][3:].astype(np.float64)
    truths = []
    for i in range(3):
        go, hp, transl, q = touching(model, asset, obj, rng)
        if i == 2:
            transl = transl + np.array([0.0, 0.0, 0.3])
        v_obj = pose(model, go, hp, transl)
        a = random_rigid(rng)
        meta = {
            "verts_3d": (v_obj @ a[:3, :3].T + a[:3, 3]).astype(np.float32),
            "coords_3d": np.zeros((21, 3), np.float32),
            "hand_pose": (hp - mean if i == 1 else hp).astype(np.float32),
            "pca_pose": np.zeros(45, np.float32), "shape": np.zeros(10, np.float32),
            "pose": np.zeros(156, np.float32), "trans": np.zeros(3, np.float32),
            "affine_transform": a.astype(np.float32), "obj_scale": np.float64(scale),
            "class_id": "02876657", "sample_id": "abc123", "side": "right", "grasp_quality": 0.5,
            "obj_path": "/sequoia/data2/dataset/shapenet/ShapeNetCore.v2/02876657/abc123/models/model_normalized.pkl",
        }
        (meta_dir / f"{i:08d}.pkl").write_bytes(pickle.dumps(meta, protocol=2))
        truths.append((go, hp, transl, q, v_obj))
    return root / "obman", root / "ShapeNetCore.v2", truths


def test_obman_import_recovers_grasps_in_the_object_frame(tmp_path, mano):
    _, asset, model = mano
    rng = np.random.default_rng(0)
    obman, shapenet, truths = make_obman(tmp_path, model, asset, rng)
    report = import_obman(obman, asset, num_points=512, region_size=16, shapenet_root=shapenet)
    assert (report.read, report.kept, report.objects, report.reused) == (3, 2, 1, False)
    data = read_grasp_dataset(report.folder)
    a = data.arrays
    assert data.manifest["hand_id"] == asset.hand_id and data.manifest["object_clouds"]
    for k, (go, hp, transl, q, v_obj) in enumerate(truths[:2]):
        got = pose(model, a["global_orient"][k], a["hand_pose"][k], a["transl"][k])
        assert np.abs(got - v_obj).max() < 1e-4  # the same hand, in the object frame
        np.testing.assert_allclose(a["hand_pose"][k], hp, atol=1e-5)  # both pose conventions resolved
        assert a["q_fit_mm"][k] < 0.05 and abs(a["q_thumb_sd_mm"][k]) < 1e-3  # the placed vertex, on the surface
        assert np.linalg.norm(a["region_center"][k] - q) < 0.008  # the contact point, snapped to the cloud
    clouds = np.load(report.folder / "object_clouds.npz")
    pts = clouds[f"{a['object_id'][0]}/points"]
    assert pts.shape == (512, 3) and np.allclose(np.linalg.norm(pts, axis=1), RADIUS * 0.1, atol=1e-3)
    again = import_obman(obman, asset, num_points=512, region_size=16, shapenet_root=shapenet)
    assert again.reused and again.folder == report.folder


def test_obman_bad_inputs_are_one_line_errors(tmp_path, mano):
    _, asset, model = mano
    with pytest.raises(InputError, match="not a folder"):
        import_obman(tmp_path / "nope", asset, num_points=64, region_size=4)
    with pytest.raises(InputError, match="train/meta"):
        import_obman(tmp_path, asset, num_points=64, region_size=4)
    obman, shapenet, _ = make_obman(tmp_path, model, asset, np.random.default_rng(1))
    with pytest.raises(InputError, match="object mesh not found.*--shapenet-root"):
        import_obman(obman, asset, num_points=64, region_size=4)
    (obman / "train" / "meta" / "00000001.pkl").write_bytes(malicious_bytes())
    with pytest.raises(InputError, match="refusing to load .*00000001.pkl.*posix.system|refusing to load .*system"):
        import_obman(obman, asset, num_points=64, region_size=4, shapenet_root=shapenet)


def make_grab(root: Path, model, asset, rng, frames=6, template=None):
    """One GRAB sequence: the object moves every frame; even frames hold the grasp, odd
    frames have the hand 30 cm away. Returns the object-frame truths of the even frames.
    `template`: the subject's hand template (default MANO's own); the sequence is then posed
    as GRAB poses it, with that template in place of MANO's."""
    import dataclasses

    if template is not None:
        model = HandModel(dataclasses.replace(asset, v_template=template.astype(np.float32)))
    else:
        template = asset.v_template
    (root / "grab" / "s1").mkdir(parents=True)
    mesh_dir = root / "tools" / "object_meshes" / "contact_meshes"
    mesh_dir.mkdir(parents=True)
    obj = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    obj.export(mesh_dir / "mug.ply")
    subj = root / "tools" / "subject_meshes" / "male"
    subj.mkdir(parents=True)
    trimesh.Trimesh(template, asset.faces, process=False).export(subj / "s1_rhand.ply")
    go, hp, transl, q = touching(model, asset, obj, rng)
    rows = {k: [] for k in ("go", "pose", "transl", "ogo", "otr")}
    truths = []
    for f in range(frames):
        r_o = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
        t_o = rng.uniform(-0.5, 0.5, 3)
        tr_obj = transl if f % 2 == 0 else transl + np.array([0.3, 0.0, 0.0])
        # world = R_o^T x_obj + t_o (GRAB's row convention v @ R + t), the hand moved rigidly with it
        g, t = external.change_frame(model, go[None], np.zeros((1, 10)), tr_obj[None], r_o.T, t_o)
        rows["go"].append(g[0]), rows["pose"].append(hp), rows["transl"].append(t[0])
        rows["ogo"].append(Rotation.from_matrix(r_o).as_rotvec()), rows["otr"].append(t_o)
        if f % 2 == 0:
            v_world = pose(model, g[0], hp, t[0])
            v_obj = pose(model, go, hp, tr_obj)
            assert np.abs(v_world - (v_obj @ r_o + t_o)).max() < 1e-5  # the frame change is rigid and right
            truths.append(v_obj)
    arr = {k: np.asarray(v, np.float64) for k, v in rows.items()}
    seq = {
        "rhand": {"params": {"global_orient": arr["go"], "fullpose": arr["pose"], "transl": arr["transl"],
                             "hand_pose": np.zeros((frames, 24))}, "vtemp": "tools/subject_meshes/male/s1_rhand.ply"},
        "object": {"params": {"global_orient": arr["ogo"], "transl": arr["otr"]},
                   "object_mesh": "tools/object_meshes/contact_meshes/mug.ply"},
        "n_frames": frames, "gender": "male", "framerate": 120.0,
    }
    np.savez(root / "grab" / "s1" / "mug_lift.npz", **seq)  # dict members are pickled, as in GRAB
    return root, truths, q


def test_grab_import_takes_contact_frames_into_the_object_frame(tmp_path, mano):
    _, asset, model = mano
    root, truths, q = make_grab(tmp_path, model, asset, np.random.default_rng(2))
    report = import_grab(root, asset, num_points=512, region_size=16, frame_step=1)
    assert (report.kept, report.objects) == (3, 1)
    a = read_grasp_dataset(report.folder).arrays
    assert set(a["object_id"].tolist()) == {"mug"}
    np.testing.assert_allclose(a["betas"], 0.0, atol=1e-5)  # the template is MANO's own
    for k, v_obj in enumerate(truths):
        got = pose(model, a["global_orient"][k], a["hand_pose"][k], a["transl"][k])
        assert np.abs(got - v_obj).max() < 1e-4
        assert np.linalg.norm(a["region_center"][k] - q) < 0.008
    step2 = import_grab(root, asset, num_points=512, region_size=16, frame_step=2)
    assert step2.kept == 3 and not step2.reused  # other settings: another import


def test_grab_subject_template_off_the_shape_space(tmp_path, mano):
    _, asset, model = mano
    rng = np.random.default_rng(5)
    true = rng.normal(0, 1.0, 10)
    template = (asset.v_template + np.einsum("vck,k->vc", asset.shapedirs.astype(np.float64), true)
                + rng.normal(0, 0.0003, asset.v_template.shape))  # 0.3 mm that no betas explain
    root, truths, _ = make_grab(tmp_path, model, asset, rng, template=template)
    report = import_grab(root, asset, num_points=256, region_size=4, frame_step=1)
    a = read_grasp_dataset(report.folder).arrays
    assert report.kept == 3
    # betas absorb the noise differently (the shape space is ill-conditioned); the hands must agree
    for k, v_obj in enumerate(truths):
        err = np.linalg.norm(pose(model, a["global_orient"][k], a["hand_pose"][k], a["transl"][k], a["betas"][k]) - v_obj, axis=1)
        assert err.mean() < 0.0006 and err.max() < 0.002, (err.mean(), err.max())


def test_grab_restricted_reader_and_bad_roots(tmp_path, mano):
    _, asset, model = mano
    with pytest.raises(InputError, match="grab/s"):
        import_grab(tmp_path, asset, num_points=64, region_size=4)
    root, _, _ = make_grab(tmp_path / "g", model, asset, np.random.default_rng(3), frames=2)

    class Evil:
        def __reduce__(self):
            import os

            return (os.system, (f"touch {tmp_path / 'pwned'}",))

    np.savez(root / "grab" / "s1" / "mug_pass.npz", rhand=np.array(Evil(), dtype=object))
    with pytest.raises(InputError, match="refusing to load .*mug_pass.npz"):
        import_grab(root, asset, num_points=64, region_size=4)
    assert not (tmp_path / "pwned").exists()
    (root / "grab" / "s1" / "mug_pass.npz").unlink()
    (root / "tools" / "object_meshes" / "contact_meshes" / "mug.ply").unlink()
    with pytest.raises(InputError, match="mug.ply not found"):
        import_grab(root, asset, num_points=64, region_size=4)


def test_subject_template_becomes_betas(mano):
    from regiongrasp_cli.train.grab import fit_betas

    _, asset, _ = mano
    true = np.linspace(-1.5, 1.5, 10)
    template = asset.v_template + np.einsum("vck,k->vc", asset.shapedirs.astype(np.float64), true)
    betas, err = fit_betas(asset, template)
    np.testing.assert_allclose(betas, true, atol=1e-4)
    assert err < 1e-6


def test_open_hand_is_refused():
    from regiongrasp_cli.hand import load_hand

    with pytest.raises(InputError, match="--hand mano"):
        external.require_mano_layout(load_hand("open"), "ObMan")


def test_train_command_on_obman_and_its_errors(tmp_path, mano, tiny_config, capsys):
    from typer.testing import CliRunner

    from regiongrasp_cli.cli import app, main
    from regiongrasp_cli.configs import to_toml

    path, asset, model = mano
    obman, shapenet, _ = make_obman(tmp_path, model, asset, np.random.default_rng(4))
    toml = tmp_path / "tiny.toml"
    toml.write_text(to_toml(tiny_config))
    base = ["train", "--out", str(tmp_path / "run"), "--config", str(toml)]
    mano_args = ["--hand", "mano", "--mano-model", str(path)]
    r = CliRunner().invoke(app, base + ["--dataset", "obman", "--obman-root", str(obman), "--shapenet-root", str(shapenet)]
                           + mano_args + ["--max-steps", "1", "--set", "train.batch_size=2", "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["step"] == 1
    assert "obman: 2 grasps on 1 objects from 3 files (imported" in r.stderr
    for args, message in [
        (["--dataset", "obman"] + mano_args, "--dataset obman needs --obman-root DIR"),
        (["--dataset", "obman", "--obman-root", str(obman)], "--hand mano"),
        (["--dataset", "grab", "--grab-root", str(tmp_path / "missing")] + mano_args, "is not a folder"),
        (["--dataset", "grab", "--grab-root", str(obman)] + mano_args, "no grab/s*/*.npz"),
    ]:
        with pytest.raises(SystemExit) as exc:
            main(base[:2] + [str(tmp_path / "other")] + base[3:] + args)
        err = capsys.readouterr().err
        assert exc.value.code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "other").exists()
