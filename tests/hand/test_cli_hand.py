"""`regiongrasp hand`: facts, OBJ export from named poses and parameter files, one-line errors."""

import json

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app, main

runner = CliRunner()


def test_facts_json():
    result = runner.invoke(app, ["hand", "--json"])
    assert result.exit_code == 0, result.output
    facts = json.loads(result.stdout)
    assert facts["hand_id"] == "open-hand-v1" and facts["num_vertices"] == 1609
    assert facts["vertex_sets"]["thumb_pulp"] > 0 and set(facts["poses"]) == {"flat", "rest", "fist", "pinch"}


def test_facts_text():
    result = runner.invoke(app, ["hand"])
    assert result.exit_code == 0 and "open-hand-v1" in result.stdout


@pytest.mark.parametrize("pose", ["rest", "flat", "fist", "pinch"])
def test_export_named_pose(tmp_path, pose):
    out = tmp_path / f"{pose}.obj"
    result = runner.invoke(app, ["hand", "--export", str(out), "--pose", pose, "--sealed"])
    assert result.exit_code == 0, result.output
    mesh = trimesh.load(out, process=False)
    assert len(mesh.vertices) == 1609 and mesh.is_watertight


def test_export_from_params(tmp_path, open_asset):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"transl": [1.0, 2.0, 3.0], "betas": [0.5, -0.5]}))
    out = tmp_path / "p.obj"
    result = runner.invoke(app, ["hand", "--export", str(out), "--params", str(params), "--json"])
    assert result.exit_code == 0, result.output
    v = trimesh.load(out, process=False).vertices
    assert abs(v.mean(0) - open_asset.v_template.mean(0) - [1, 2, 3]).max() < 0.01


@pytest.mark.parametrize(
    "content, match",
    [
        ('{"hand_pose": [0, 0]}', "hand_pose needs 45"),
        ('{"global_orient": [0, 0, "x"]}', "list of numbers"),
        ('{"shape": [1]}', "unknown keys"),
        ("not json", "cannot read"),
        ('{"betas": [0,0,0,0,0,0,0,0,0,0,0]}', "betas needs 1 to 10"),
    ],
)
def test_bad_params_one_line_nothing_written(tmp_path, content, match):
    params = tmp_path / "p.json"
    params.write_text(content)
    out = tmp_path / "x.obj"
    result = runner.invoke(app, ["hand", "--export", str(out), "--params", str(params)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and lines[0].startswith("error:")
    assert not out.exists() and list(tmp_path.iterdir()) == [params]


@pytest.mark.parametrize(
    "args, match",
    [
        (["--pose", "fist"], "need --export"),
        (["--export", "OUT.obj", "--pose", "wave"], "unknown pose"),
        (["--export", "OUT.txt"], "must end in .obj"),
        (["--export", "nowhere/x.obj"], "does not exist"),
        (["--hand", "left"], "unknown hand"),
        (["--export", "OUT.obj", "--pose", "fist", "--params", "p.json"], "not both"),
    ],
)
def test_bad_options(tmp_path, args, match):
    args = [str(tmp_path / a) if a in ("OUT.obj", "OUT.txt", "nowhere/x.obj", "p.json") else a for a in args]
    (tmp_path / "p.json").write_text("{}")
    result = runner.invoke(app, ["hand", *args])
    assert result.exit_code == 2, result.output
    assert match in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_mano_through_main(mano_file, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "cache"))
    with pytest.raises(SystemExit) as exc:
        main(["hand", "--hand", "mano", "--mano-model", str(mano_file[0]), "--json"])
    assert exc.value.code == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["num_vertices"] == 778 and facts["hand_id"].startswith("mano-")


def test_missing_mano_through_main(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["hand", "--hand", "mano", "--mano-model", str(tmp_path / "MANO_RIGHT.pkl")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: MANO model file not found") and len(err.strip().splitlines()) == 1
