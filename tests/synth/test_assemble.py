"""`synth.assemble`: a synth folder's grasps re-checked from their stored parameters; rows
outside the grip margin or failing the re-check are dropped, results are kept and re-used."""

from __future__ import annotations

import json

import numpy as np
import pytest

from regiongrasp_cli.dataset.format import read_grasp_dataset
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.synth.assemble import assemble, recheck_folder
from regiongrasp_cli.synth.filters import FilterConfig
from regiongrasp_cli.synth.run import save_object_result
from regiongrasp_cli.synth.synthesise import ObjectResult

from .test_holding import _box, _tiny_run, box_scene, hand  # noqa: F401 (fixtures)


@pytest.fixture(scope="module")
def synth_folder(tmp_path_factory, hand, box_scene):  # noqa: F811
    """One accepted box grasp three times: as accepted, with a stored grip displacement past
    the margin, and moved 10 cm off the box (no contact: fails the re-check)."""
    res = _tiny_run(hand, box_scene)
    acc = {k: np.concatenate([v, v, v]) for k, v in res.accepted.items()}
    acc["q_grip_max_cm"][1] = FilterConfig().max_grip_cm + 0.2
    acc["transl"][2] += np.float32(0.1)
    src = tmp_path_factory.mktemp("synth")
    (src / "objects").mkdir()
    (src / "settings.json").write_text(json.dumps({"hand_id": hand.model.hand_id, "config": {"seed": 0}}))
    save_object_result(src / "objects" / f"{box_scene.object_id}.npz",
                       ObjectResult(acc, res.candidates, res.seconds, res.optim_seconds))
    mesh = _box()
    return src, (lambda oid: (box_scene.mesh, [mesh.convex_hull], box_scene.sdf))


def test_assemble_keeps_only_grasps_that_hold_when_rechecked(synth_folder, tmp_path):
    src, geometry = synth_folder
    s = assemble(src, tmp_path / "ds", geometry=geometry)
    assert (s.objects, s.rows, s.dropped_margin, s.dropped_recheck, s.kept) == (1, 3, 1, 1, 1)
    data = read_grasp_dataset(tmp_path / "ds")
    a = data.arrays
    assert len(a["object_id"]) == 1 and a["q_grip_held"][0] == 6 and a["q_grip_max_cm"][0] < FilterConfig().max_grip_cm
    assert data.manifest["made"]["assembly"]["kept"] == 1
    # re-check results were kept: a second assembly simulates nothing
    again = assemble(src, tmp_path / "ds2", geometry=geometry)
    assert again.rechecked_now == 0 and again.kept == 1
    with pytest.raises(InputError, match="already exists"):
        assemble(src, tmp_path / "ds", geometry=geometry)


def test_recheck_folder_refuses_what_is_not_a_synth_folder(tmp_path):
    with pytest.raises(InputError, match="not a synth folder"):
        recheck_folder(tmp_path)


def test_recheck_shards_split_the_object_files(synth_folder, tmp_path):
    import shutil

    src0, geometry = synth_folder
    src = tmp_path / "two"
    shutil.copytree(src0, src, ignore=shutil.ignore_patterns("recheck"))
    first = next((src / "objects").glob("*.npz"))
    shutil.copy(first, src / "objects" / "zz-second.npz")
    out, _, done = recheck_folder(src, geometry=geometry, shard=(1, 2))
    assert done and [oid for oid, *_ in out] == ["zz-second"]
    assert [p.stem for p in (src / "recheck").glob("*.npz")] == ["zz-second"]
    out, now, done = recheck_folder(src, geometry=geometry, shard=(0, 2))
    assert done and [oid for oid, *_ in out] == [first.stem] and now == 2
    assert sorted(p.stem for p in (src / "recheck").glob("*.npz")) == sorted([first.stem, "zz-second"])
