"""The household families (tools, kitchen, produce, stationery) and resting poses.

The general family checks (closed, one body, in the size range, at least min_thickness,
placed on z = 0, deterministic) run for every family in test_families.py; this file adds the
household families' own promises and the posed ids."""

import hashlib

import numpy as np
import pytest

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.objects import library
from regiongrasp_cli.objects.families import FAMILIES, make_object
from regiongrasp_cli.objects.poses import rest_pose, stable_poses

# family -> the real-world range its largest side must keep (metres), from the issue
HOUSEHOLD = {
    "hammer": (0.25, 0.35), "screwdriver": (0.15, 0.25), "spatula": (0.25, 0.32), "wrench": (0.15, 0.25),
    "brush": (0.15, 0.25), "pan": (0.30, 0.45), "pot": (0.19, 0.43), "produce-round": (0.06, 0.10),
    "produce-long": (0.15, 0.25), "book": (0.15, 0.25), "flatbox": (0.15, 0.25), "bigbox": (0.20, 0.35),
    "pen": (0.12, 0.155),
}
SEEDS = range(5, 250, 40)  # 7 seeds, none of test_families.py's


def _digest(mesh) -> str:
    return hashlib.sha256(np.ascontiguousarray(mesh.vertices).tobytes() + np.ascontiguousarray(mesh.faces).tobytes()).hexdigest()


def test_household_families_are_registered_with_their_real_sizes():
    for name, (lo, hi) in HOUSEHOLD.items():
        assert name in FAMILIES, name
        got = FAMILIES[name].size_range
        assert lo - 1e-9 <= got[0] and got[1] <= hi + 1e-9, (name, got)


@pytest.mark.parametrize("name", sorted(HOUSEHOLD))
def test_household_family_is_a_small_closed_solid_of_real_size(name):
    lo, hi = HOUSEHOLD[name]
    fam = FAMILIES[name]
    for seed in SEEDS:
        mesh = make_object(name, seed)
        what = f"{name}-{seed:04d}"
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0, what
        ext = np.sort(mesh.extents)
        assert lo <= ext[2] <= hi, (what, ext)
        assert ext[0] >= fam.min_thickness, (what, ext)
        assert len(mesh.faces) <= 5000, (what, len(mesh.faces))  # a few thousand faces at most


@pytest.mark.parametrize("name", sorted(HOUSEHOLD))
def test_household_family_is_byte_deterministic(name):
    assert _digest(make_object(name, 11)) == _digest(make_object(name, 11))
    assert _digest(make_object(name, 11)) != _digest(make_object(name, 12))


def test_specific_shapes():
    # pen and marker: thin cylinders 0.8-2 cm across (a clip stands out a little more), 12-15 cm long
    for seed in SEEDS:
        ext = np.sort(make_object("pen", seed).extents)
        assert 0.0075 <= ext[0] and ext[1] <= 0.022 and 0.12 <= ext[2] <= 0.155, (seed, ext)
    # books and flat boxes: 15-25 x 10-18 x 1.5-5 cm
    for name in ("book", "flatbox"):
        for seed in SEEDS:
            ext = np.sort(make_object(name, seed).extents)
            assert 0.015 <= ext[0] <= 0.051 and 0.1 <= ext[1] <= 0.181, (name, seed, ext)
    # the wrench's ring end has a hole (genus >= 1) in most seeds; a hammer is long and flat
    assert any(make_object("wrench", s).euler_number <= 0 for s in range(6))
    ext = np.sort(make_object("hammer", 0).extents)
    assert ext[2] > 2 * ext[1] and ext[0] < 0.035


def test_wrench_is_held_out_and_the_other_new_families_are_split_by_hash():
    assert "wrench" in library.OOD_FAMILIES
    assert {r.split for r in library.list_objects(family="wrench")} == {"ood"}
    for name in set(HOUSEHOLD) - {"wrench"}:
        splits = {r.split for r in library.list_objects(family=name)}
        assert splits == {"train", "val", "test"}, (name, splits)


def test_existing_ids_keep_their_splits_and_parse():
    assert library.get_object("mug-0004").split == "test" and library.get_object("mug-0004").pose is None
    assert library.parse_id("produce-round-0007") == ("produce-round", 7)


def test_posed_ids_name_the_base_object_in_a_pose():
    rec = library.get_object("hammer-3@p2")
    assert rec.id == "hammer-0003@p2" and rec.base_id == "hammer-0003" and rec.pose == 2
    assert rec.split == library.get_object("hammer-0003").split and rec.family == "hammer"
    for oid in ("mug-0004@p0", "wrench-0001@p9", "pb-mug-0000@p1"):
        base, _ = library.split_pose(oid)
        assert library.get_object(oid).split == library.get_object(base).split
    for bad in ("hammer-0003@", "hammer-0003@x2", "hammer-0003@p", "hammer-0003@p-1", "hammer-0003@p2@p3"):
        with pytest.raises(InputError, match="pose suffix"):
            library.get_object(bad)
    with pytest.raises(InputError, match="0000..0999"):
        library.get_object("pb-random-1000@p1")


@pytest.mark.parametrize("object_id", ["hammer-0003", "pan-0001", "produce-long-0002", "mug-0000", "book-0004", "pen-0005"])
def test_posed_object_is_deterministic_resting_closed_and_keeps_its_volume(object_id):
    base = library.load_mesh(object_id)
    meshes = [library.load_mesh(f"{object_id}@p{k}") for k in range(4)]
    assert _digest(meshes[0]) == _digest(library.load_mesh(f"{object_id}@p0"))
    for mesh in meshes:
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert mesh.bounds[0][2] == pytest.approx(0.0, abs=1e-6)
        assert np.allclose((mesh.bounds[0][:2] + mesh.bounds[1][:2]) / 2, 0.0, atol=1e-6)
        assert mesh.volume == pytest.approx(base.volume, rel=1e-5)
        assert len(mesh.faces) == len(base.faces)
    assert len({_digest(m) for m in meshes}) == 4  # poses differ (at least by their turn about z)


def test_rest_pose_lies_on_a_stable_face():
    mesh = make_object("book", 3)
    _, probs = stable_poses(mesh)
    assert probs.sum() == pytest.approx(1.0) and np.all(np.diff(probs) <= 1e-12)
    lying = rest_pose(mesh, 0)
    # a book almost always lands on a cover: the posed book's height is its thickness
    heights = [rest_pose(mesh, s).extents[2] for s in range(12)]
    assert sum(h < np.sort(mesh.extents)[0] + 1e-6 for h in heights) >= 6
    # the centre of mass is over the support: the lowest vertices' hull contains its x/y
    low = lying.vertices[lying.vertices[:, 2] < 1e-6][:, :2]
    com = lying.center_mass[:2]
    assert low[:, 0].min() <= com[0] <= low[:, 0].max() and low[:, 1].min() <= com[1] <= low[:, 1].max()
    # long things lie down: a standing bottle mostly falls on its side
    bottle = make_object("bottle", 1)
    heights = [rest_pose(bottle, s).extents[2] for s in range(12)]
    assert sum(h < 0.5 * bottle.extents[2] for h in heights) >= 6


def test_posed_ids_build_their_own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path))
    from regiongrasp_cli.objects.cache import object_geometry

    posed, base = object_geometry("box-0005@p1"), object_geometry("box-0005")
    assert posed.key != base.key
    assert posed.info["mesh"]["volume_m3"] == pytest.approx(base.info["mesh"]["volume_m3"], rel=1e-5)
