"""`synth --more-regions`: grasps on new thumb regions, with the source folder's own settings."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.dataset.format import read_grasp_dataset
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.synth import library
from regiongrasp_cli.synth.regions import plan_new_regions, run_new_regions
from regiongrasp_cli.synth.run import run_synth
from regiongrasp_cli.synth.synthesise import SynthConfig, config_from_dict

from .test_synth import _small_config, geometry


@pytest.fixture
def source(tmp_path, monkeypatch):
    """A synth folder of a sphere and a box: 2 grasps each, over 4 targets."""
    from dataclasses import replace

    monkeypatch.setattr(library, "object_geometry", geometry)
    run_synth(tmp_path / "src", ["sphere", "box"], geometry, replace(_small_config(), grasps_per_object=2))
    for path in (tmp_path / "src" / "objects").glob("*.npz"):  # as if grip-tested: within the margin
        with np.load(path) as z:
            rows = {k: z[k] for k in z.files}
        rows["q_grip_max_cm"] = np.full_like(rows["q_grip_max_cm"], 0.5)
        np.savez(path, **rows)
    return tmp_path / "src"


def test_config_round_trips_through_settings():
    cfg = SynthConfig(grasps_per_object=7, seed=3)
    assert config_from_dict(json.loads(json.dumps(cfg.as_dict()))) == cfg
    with pytest.raises(InputError, match="unknown synth option optim.bogus"):
        config_from_dict({"optim": {"bogus": 1}})


def test_new_regions_are_new_distinct_and_resume(source, tmp_path):
    before = read_grasp_dataset(source).arrays
    have = {o: set(before["region_anchor"][before["object_id"] == o].tolist()) for o in ("sphere", "box")}
    regions = max(len(a) for a in have.values()) + 3
    config, _, plan = plan_new_regions(source, regions)
    assert config == SynthConfig(**{**_small_config().__dict__, "grasps_per_object": 2})
    assert {o: p.wanted for o, p in plan.items()} == {o: regions - len(a) for o, a in have.items()}
    assert list(plan) == sorted(plan, key=lambda o: (plan[o].wanted, o))  # fewest lacking first
    s = run_new_regions(source, tmp_path / "more", regions)
    new = read_grasp_dataset(tmp_path / "more").arrays
    assert s.accepted == len(new["object_id"]) >= 1
    for o in ("sphere", "box"):
        anchors = new["region_anchor"][new["object_id"] == o].tolist()
        assert len(anchors) == len(set(anchors)) <= plan[o].wanted  # one grasp a region
        assert not set(anchors) & have[o]  # none where the source already has one
    settings = json.loads((tmp_path / "more" / "settings.json").read_text())
    assert settings["config"] == json.loads((source / "settings.json").read_text())["config"]
    assert settings["regions"] == regions
    again = run_new_regions(source, tmp_path / "more", regions)
    assert again.done_before == 2 and again.accepted == s.accepted
    with pytest.raises(InputError, match="other settings"):
        run_new_regions(source, tmp_path / "more", regions + 1)
    with pytest.raises(InputError, match="new folder"):
        run_new_regions(source, source, regions)


def test_objects_with_enough_or_no_regions_are_left_alone(source):
    before = read_grasp_dataset(source).arrays
    fewest = min(len(set(before["region_anchor"][before["object_id"] == o].tolist())) for o in ("sphere", "box"))
    assert plan_new_regions(source, fewest)[2] == {}
    empty = source / "objects" / "box.npz"
    with np.load(empty) as z:
        rows = {k: (z[k][:0] if k in before else z[k]) for k in z.files}
    np.savez(empty, **rows)
    assert "box" not in plan_new_regions(source, 99)[2]


def test_cli_more_regions_runs_and_refuses_its_clashes(source, tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["synth", "--more-regions", str(source), "--regions", "8", "--out", str(tmp_path / "m"),
                              "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout[res.stdout.index("{"):])["objects"] == 2
    res = runner.invoke(app, ["synth", "--more-regions", str(source), "--seed", "4", "--out", str(tmp_path / "n")])
    assert res.exit_code != 0 and "--seed does not go with --more-regions" in res.output
    res = runner.invoke(app, ["synth", "--more-regions", str(tmp_path), "--out", str(tmp_path / "n")])
    assert res.exit_code != 0 and "not a synth folder" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "n").exists()
