import json
from pathlib import Path

import numpy as np
import pytest

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.objects import library
from regiongrasp_cli.objects.bundled import PYBULLET_SOURCES, load_pybullet_mesh, parse_urdf_mesh, pybullet_data_dir, urdf_path

MANIFEST = Path(library.__file__).with_name("manifest.json")


def test_splits_are_disjoint_and_cover_the_library():
    ids = {s: {r.id for r in library.list_objects(split=s)} for s in library.SPLITS}
    every = [r.id for r in library.list_objects()]
    assert len(every) == len(set(every))
    assert sum(len(v) for v in ids.values()) == len(every)
    for a in library.SPLITS:
        for b in library.SPLITS:
            if a < b:
                assert not ids[a] & ids[b], (a, b)
    assert len(ids["train"]) > 3000 and len(ids["val"]) > 300 and len(ids["test"]) > 300


def test_ood_is_whole_families_never_seen_in_training():
    ood_families = {r.family for r in library.list_objects(split="ood")}
    assert ood_families == set(library.OOD_FAMILIES)
    for split in ("train", "val", "test"):
        assert not {r.family for r in library.list_objects(split=split)} & ood_families


def test_split_of_an_id_is_stable():
    # fixed by the sha256 rule (values recorded when the rule was made); a change here means
    # every user's train/test split moved
    ids = ("mug-0000", "mug-0004", "bottle-0001", "pb-random-0123", "camera-0001", "pb-mug-0000", "mug-123456", "box-0005")
    assert [library.get_object(i).split for i in ids] == ["train", "test", "train", "train", "ood", "test", "train", "train"]


def test_committed_manifest_is_the_generated_one():
    assert MANIFEST.read_text() == library.manifest_json(), "regenerate with `regiongrasp objects manifest -o ...`"
    data = json.loads(MANIFEST.read_text())
    assert data["counts"] == {s: len(library.list_objects(split=s)) for s in library.SPLITS}


def test_ids_parse_and_bad_ids_are_input_errors():
    assert library.parse_id("pb-random-0042") == ("pb-random", 42)
    for bad in ("mug", "mug-", "mug-x1", "-0001"):
        with pytest.raises(InputError):
            library.get_object(bad)
    with pytest.raises(InputError, match="unknown object family"):
        library.get_object("spoon-0001")
    with pytest.raises(InputError, match="0000..0999"):
        library.get_object("pb-random-1000")
    with pytest.raises(InputError, match="unknown split"):
        library.list_objects(split="training")


def test_every_family_records_source_and_licence():
    for record in library.list_objects():
        assert record.licence
    for src in PYBULLET_SOURCES.values():
        assert src.source and src.licence


def test_pybullet_meshes_come_from_the_installed_package_at_urdf_scale():
    mesh_file, scale = parse_urdf_mesh(urdf_path("pb-random", 17))
    assert mesh_file.is_file() and str(mesh_file).startswith(str(pybullet_data_dir()))
    np.testing.assert_allclose(scale, [0.015] * 3)
    mesh = load_pybullet_mesh("pb-random", 17)
    assert 0.03 < mesh.extents.max() < 0.2  # hand-sized in metres
    mug = library.load_mesh("pb-mug-0000")
    assert 0.08 < mug.extents.max() < 0.15
    for family, src in PYBULLET_SOURCES.items():
        assert urdf_path(family, src.count - 1).is_file()
