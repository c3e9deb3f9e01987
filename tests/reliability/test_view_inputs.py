"""Bad run folders and size options of `view`, `render` and `metrics`: exit 2, one `error:`
line naming the file or option, no traceback, nothing written (tests/reliability/bad_inputs.py).

- an object.obj that grasps.json says is a mesh but is garbage, missing or a folder
  (`rundir.read.read_object`), never shown or measured as a point cloud;
- --tile-px and the sheet's size (`view.render.check_sheet`), --port and --serve-seconds
  checked before viewer.html is written;
- grasps.json and report.json nested too deeply or not JSON (`rundir.read.read_json`).
"""

from __future__ import annotations

import json
import re

import pytest

from tests.reliability.bad_inputs import check_one_line, run_cli, snapshot

pytestmark = pytest.mark.filterwarnings("ignore")
DEEP = "[" * 100_000 + "]" * 100_000


def fails(argv, capsys, watched) -> str:
    """Run argv; assert exit 2, one error line, nothing changed under `watched`; the line."""
    before = snapshot(watched)
    capsys.readouterr()
    code = run_cli([str(a) for a in argv])
    err = capsys.readouterr().err
    line = check_one_line(code, err, before, snapshot(watched), " ".join(map(str, argv)))
    assert code == 2, line
    return line


def reader(command, run, env):
    """argv of `command` reading the run folder `run` (metrics in place, as a user runs it)."""
    if command == "render":
        return ["render", run, "--out", env.outs / "sheet.png"]
    if command == "metrics":
        return ["metrics", run, "--no-sim"]
    return ["view", run]


def _garbage(obj):
    obj.write_text("garbage\n")


def _missing(obj):
    obj.unlink()


def _folder(obj):
    obj.unlink()
    obj.mkdir()


@pytest.mark.parametrize("command", ["view", "render", "metrics"])
@pytest.mark.parametrize("breakage, says", [
    (_garbage, r"object\.obj holds no triangle faces"),
    (_missing, r"object\.obj does not exist"),
    (_folder, r"object\.obj is a directory, not a regular file"),
])
def test_broken_object_mesh_is_named_not_drawn_as_a_cloud(breakage, says, command, env, capsys):
    run = env.copy_run()
    breakage(run / "object.obj")
    line = fails(reader(command, run, env), capsys, env.inputs.parent)
    assert re.search(says + r".*; grasps\.json says the object is a mesh$", line), line
    assert "point cloud" not in line


def test_a_declared_point_cloud_still_views_and_says_why_metrics_refuse(env, capsys):
    run = env.copy_run()
    doc = json.loads((run / "grasps.json").read_text())
    doc["mesh"]["is_point_cloud"] = True
    (run / "grasps.json").write_text(json.dumps(doc))
    (run / "object.obj").unlink()
    assert run_cli(["view", str(run)]) == 0
    line = fails(reader("metrics", run, env), capsys, env.inputs.parent)
    assert "the object is a point cloud (grasps.json says so)" in line and "--cloud-only" in line


def test_is_point_cloud_must_be_a_boolean(env, capsys):
    run = env.copy_run()
    doc = json.loads((run / "grasps.json").read_text())
    doc["mesh"]["is_point_cloud"] = "no"
    (run / "grasps.json").write_text(json.dumps(doc))
    line = fails(reader("view", run, env), capsys, env.inputs.parent)
    assert "grasps.json: mesh.is_point_cloud must be true or false" in line


@pytest.mark.parametrize("tile", ["100000", "2001", "31", "-3"])
def test_tile_px_is_bounded_before_any_work(tile, env, capsys):
    line = fails(["render", env.copy_run(), "--tile-px", tile, "--out", env.outs / "t.png"], capsys, env.inputs.parent)
    assert line == f"error: --tile-px must be 32..2000, got {tile}"


def test_tile_px_help_states_the_bounds():
    import typer.main

    from regiongrasp_cli.cli import app
    from regiongrasp_cli.limits import MAX_TILE_PX

    render = typer.main.get_command(app).commands["render"]
    (option,) = [p for p in render.params if p.name == "tile_px"]
    assert f"32..{MAX_TILE_PX}" in option.help


def test_a_sheet_too_large_is_refused_before_drawing():
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.view.render import check_sheet

    assert check_sheet(2, None, 2000) == (1, 2)
    with pytest.raises(InputError, match=r"sheet of 10000 tiles of 320 px .* pass a smaller --tile-px"):
        check_sheet(10_000, None, 320)


@pytest.mark.parametrize("options, says", [
    (["--port", "70000"], "--port must be 0..65535, got 70000"),
    (["--serve-seconds", "-1"], "--serve-seconds must be a positive number, got -1.0"),
    (["--serve-seconds", "nan"], "--serve-seconds must be a positive number, got nan"),
])
def test_serve_options_are_checked_before_the_page_is_written(options, says, env, capsys):
    run = env.copy_run()
    (run / "viewer.html").unlink()
    line = fails(["view", run, "--serve", *options], capsys, env.inputs.parent)
    assert line == f"error: {says}"
    assert not (run / "viewer.html").exists()


@pytest.mark.parametrize("command", ["view", "render", "metrics"])
def test_deep_grasps_json_is_named(command, env, capsys):
    run = env.copy_run()
    (run / "grasps.json").write_text(DEEP)
    line = fails(reader(command, run, env), capsys, env.inputs.parent)
    assert re.search(r"grasps\.json is nested deeper than 64 levels", line), line


@pytest.mark.parametrize("content, says", [
    (DEEP, r"report\.json is nested deeper than 64 levels"),
    ("[" * 70 + "]" * 70, r"report\.json is nested deeper than 64 levels"),
    ('{"settings": ', r"report\.json is not readable JSON"),
    ("[1, 2]", r"report\.json: expected a JSON object, got list"),
])
def test_bad_report_json_is_named_by_metrics(content, says, env, capsys):
    run = env.copy_run()
    (run / "report.json").write_text(content)
    line = fails(reader("metrics", run, env), capsys, env.inputs.parent)
    assert re.search(says, line), line
