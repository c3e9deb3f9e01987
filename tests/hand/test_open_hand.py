"""The bundled open hand: a plausible, watertight adult right hand whose sets sit where named."""

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.geometry.normals import vertex_normals
from regiongrasp_cli.hand import asset as asset_mod
from regiongrasp_cli.hand import derive, load_hand
from regiongrasp_cli.hand.asset import REQUIRED_SETS
from regiongrasp_cli.hand.skeleton import FINGER_JOINTS, TIP_ORDER


def test_file_is_small_and_has_the_agreed_fields(open_asset):
    assert asset_mod.OPEN_HAND.stat().st_size < 500_000
    assert open_asset.hand_id == "open-hand-v1"
    assert open_asset.num_betas == 10 and open_asset.num_vertices == 1609
    assert open_asset.weights.shape == (1609, 16) and open_asset.j_regressor.shape == (16, 1609)
    assert open_asset.shapedirs.shape == (1609, 3, 10) and open_asset.v_template.dtype == np.float32
    np.testing.assert_allclose(open_asset.weights.sum(1), 1.0, atol=1e-5)
    np.testing.assert_allclose(open_asset.j_regressor.sum(1), 1.0, atol=1e-5)
    for name in REQUIRED_SETS + tuple(f"finger_{f}" for f in TIP_ORDER):
        assert len(open_asset.vertex_sets[name]) > 0, name
    assert "CC0" in open_asset.source


def test_sealed_hand_is_watertight_with_an_adult_volume(open_asset):
    mesh = trimesh.Trimesh(open_asset.v_template, open_asset.sealed_faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert 300.0 < mesh.volume * 1e6 < 500.0  # cm^3
    open_mesh = trimesh.Trimesh(open_asset.v_template, open_asset.faces, process=False)
    assert not open_mesh.is_watertight  # the wrist is open before sealing


def test_wrist_loop_is_the_boundary(open_asset):
    loop = open_asset.vertex_sets["wrist_loop"]
    loops = derive.boundary_loops(open_asset.faces)
    assert len(loops) == 1 and set(loops[0]) == set(loop)
    j = open_asset.template_joints
    centre = open_asset.v_template[loop].mean(0)
    assert np.linalg.norm(centre - j[0]) < 0.02  # the loop rings the wrist joint


def test_frame_fingers_x_palm_y_thumb_z(open_asset):
    j = open_asset.template_joints
    np.testing.assert_allclose(j[0], 0.0, atol=0.005)
    assert j[4, 0] > 0.08 and abs(j[4, 1]) < 0.01 and abs(j[4, 2]) < 0.01  # middle knuckle on +x
    assert j[13:16, 2].min() > 0.02  # the thumb is on +z
    assert all(j[a, 2] > j[b, 2] for a, b in ((1, 4), (4, 10), (10, 7)))  # index..little from +z to -z
    palm = open_asset.vertex_sets["palm"]
    normals = vertex_normals(open_asset.v_template, open_asset.faces)
    assert normals[palm, 1].mean() > 0.8  # the palm faces +y


def test_tips_and_thumb_pulp_sit_on_distal_segments_palmar_side(open_asset):
    v, w = open_asset.v_template, open_asset.weights
    normals = vertex_normals(v, open_asset.faces)
    dom = w.argmax(1)
    for k, name in enumerate(TIP_ORDER):
        distal = FINGER_JOINTS[name][2]
        assert dom[open_asset.tip_vertex_ids[k]] == distal
        pad = open_asset.vertex_sets[f"tip_{name}"]
        assert (dom[pad] == distal).all()
        if name != "thumb":
            assert normals[pad, 1].mean() > 0.5, name  # palmar (+y)
    pulp = open_asset.vertex_sets["thumb_pulp"]
    assert (dom[pulp] == 15).all() and len(pulp) >= 15
    j = open_asset.template_joints
    thumb_axis = v[open_asset.tip_vertex_ids[0]] - j[15]
    centre = v[pulp].mean(0)
    # Palmar side: towards +y (the palm side) and towards the fingers (not the nail side).
    assert normals[pulp].mean(0)[1] > 0.3
    towards_fingers = j[1] - j[15]
    towards_fingers -= towards_fingers @ thumb_axis / (thumb_axis @ thumb_axis) * thumb_axis
    assert (centre - j[15]) @ towards_fingers > 0 or normals[pulp].mean(0) @ towards_fingers > 0


def test_flexion_bends_towards_the_palm(open_asset, open_model):
    axes = torch.as_tensor(open_asset.joint_axes)
    for name, (mcp, pip, dip) in FINGER_JOINTS.items():
        hp = torch.zeros(1, 15, 3)
        for j in (mcp, pip, dip):
            hp[0, j - 1] = axes[j - 1, 0] * np.radians(40)  # flexion
        out = open_model(hand_pose=hp.reshape(1, 45))
        k = TIP_ORDER.index(name)
        tip_rest = open_model.v_template[open_asset.tip_vertex_ids[k]]
        tip = out.vertices[0, open_asset.tip_vertex_ids[k]]
        pad_dir = open_asset.joint_axes[dip - 1, 1]
        assert float((tip - tip_rest) @ torch.as_tensor(pad_dir)) > 0.01, name
        if name != "thumb":
            assert float(tip[1] - tip_rest[1]) > 0.02, name  # towards +y, the palm side
    np.testing.assert_allclose(open_asset.joint_axes[:12, 0, 2], 1.0, atol=0.1)  # finger flexion ~ +z


def test_derived_fields_follow_from_the_core(open_asset):
    core = {k: getattr(open_asset, k) for k in ("v_template", "faces", "weights", "j_regressor", "shapedirs", "parents")}
    fresh = derive.derive_fields(core, rest_pose=open_asset.poses["rest"][3:])
    for name, ids in open_asset.vertex_sets.items():
        np.testing.assert_array_equal(fresh[f"vs__{name}"], ids, err_msg=name)
    np.testing.assert_array_equal(fresh["sealed_faces"], open_asset.sealed_faces)
    np.testing.assert_array_equal(fresh["tip_vertex_ids"], open_asset.tip_vertex_ids)


def test_finger_groups_partition_the_finger_vertices(open_asset):
    groups = [set(open_asset.vertex_sets[f"finger_{f}"]) for f in TIP_ORDER]
    assert sum(len(g) for g in groups) == len(set().union(*groups))
    palm_side = set(np.flatnonzero(open_asset.weights.argmax(1) == 0))
    assert palm_side.isdisjoint(set().union(*groups))


def test_unknown_hand_and_missing_file(tmp_path):
    from regiongrasp_cli.errors import InputError

    with pytest.raises(InputError, match="unknown hand"):
        load_hand("left")
    with pytest.raises(InputError, match="not found"):
        asset_mod.read_asset(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="cannot read"):
        asset_mod.read_asset(bad)


def test_wrist_cap_does_not_fold(open_asset):
    n_open = len(open_asset.faces)
    cap = open_asset.sealed_faces[n_open:]
    tri = open_asset.v_template[cap]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    mean = normals.sum(0)
    assert (normals @ mean > 0).all()  # every fan triangle faces the same way
    assert mean[0] < 0  # outwards: away from the fingers (-x)


def test_boundary_loops_of_known_meshes():
    from regiongrasp_cli.errors import InputError

    box = trimesh.creation.box()
    assert derive.boundary_loops(np.asarray(box.faces)) == []
    opened = np.asarray(box.faces)[2:]  # drop one side's two triangles: a 4-edge hole
    loops = derive.boundary_loops(opened)
    assert len(loops) == 1 and len(loops[0]) == 4
    sealed = derive.seal_faces(opened, loops[0])
    assert trimesh.Trimesh(box.vertices, sealed, process=False).is_watertight
    bowtie = np.array([[0, 1, 2], [0, 3, 4]])  # two triangles sharing one vertex
    with pytest.raises(InputError, match="simple loops"):
        derive.boundary_loops(bowtie)
