import json

import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app, main

runner = CliRunner()


def test_list_table_and_json():
    res = runner.invoke(app, ["objects", "list"])
    assert res.exit_code == 0, res.output
    assert "mug" in res.output and "pb-random" in res.output
    res = runner.invoke(app, ["objects", "list", "--json"])
    data = json.loads(res.stdout)
    fams = {row["family"]: row for row in data["families"]}
    assert fams["camera"]["split_counts"]["ood"] == 250 and fams["camera"]["split_counts"]["train"] == 0
    assert sum(data["counts"].values()) == sum(sum(r["split_counts"].values()) for r in data["families"])


def test_list_split_ids():
    res = runner.invoke(app, ["objects", "list", "--split", "test", "--family", "mug"])
    assert res.exit_code == 0
    ids = res.stdout.split()
    assert ids and all(i.startswith("mug-") for i in ids) and "mug-0004" in ids


def test_export_writes_a_closed_mesh(tmp_path):
    out = tmp_path / "bottle.obj"
    res = runner.invoke(app, ["objects", "export", "bottle-0001", str(out)])
    assert res.exit_code == 0, res.output
    mesh = trimesh.load(out, force="mesh")
    assert mesh.is_watertight and 0.14 < mesh.extents.max() < 0.32
    res = runner.invoke(app, ["objects", "export", "bottle-0001", str(out)])
    assert res.exit_code == 2 and "already exists" in res.output


@pytest.mark.parametrize("args,message", [
    (["objects", "export", "spoon-0001", "x.obj"], "unknown object family"),
    (["objects", "export", "mug-0001", "x.txt"], "OUT must end in"),
    (["objects", "cache"], "give either --split"),
    (["objects", "list", "--split", "nope"], "unknown split"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, args, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, args)
    assert res.exit_code == 2
    assert message in res.output and "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


def test_cache_by_id_through_main(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path))
    with pytest.raises(SystemExit) as exc:
        main(["objects", "cache", "--id", "box-0005", "--json"])
    assert exc.value.code == 0
    captured = capsys.readouterr()
    folder = json.loads(captured.out)["box-0005"]
    assert folder.startswith(str(tmp_path)) and "cached 1 objects" in captured.err
