"""`regiongrasp region` through Typer's CliRunner: results, and one line + exit 2 for bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from regiongrasp_cli.cli import app

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_region_writes_a_coloured_ply_and_prints_json(tmp_path, box_obj):
    out = tmp_path / "r.ply"
    result = invoke("region", box_obj, "--center", "0.14,0.2,0.3", "--out", out, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["region_size"] == 16 and len(data["patch_ids"]) == 16
    assert data["num_region_points"] > 16
    np.testing.assert_allclose(data["center"], (0.14, 0.2, 0.3), atol=0.01)
    cloud = trimesh.load(out)
    assert len(cloud.vertices) == 2048
    colours = np.asarray(cloud.colors)[:, :3]
    assert (colours == (230, 80, 30)).all(1).sum() == data["num_region_points"] - 1  # anchor is blue
    # The PLY is in the file's own frame: the box sits at (0.1, 0.2, 0.3).
    np.testing.assert_allclose(np.asarray(cloud.vertices).mean(0), (0.1, 0.2, 0.3), atol=0.005)


def test_region_in_centimetres_reports_file_units(tmp_path):
    path = tmp_path / "box_cm.obj"
    trimesh.creation.box(extents=(8, 6, 4)).export(path)
    result = invoke("region", path, "--units", "cm", "--center", "4,0,0", "--out", tmp_path / "r.ply", "--json")
    assert result.exit_code == 0, result.output
    np.testing.assert_allclose(json.loads(result.stdout)["center"], (4, 0, 0), atol=1.0)


def test_point_index_and_human_output(tmp_path, box_obj):
    result = invoke("region", box_obj, "--point-index", "0", "--region-size", "8", "--out", tmp_path / "r.ply")
    assert result.exit_code == 0, result.output
    assert "patch ids" in result.stdout


def _nan_obj(tmp_path):
    p = tmp_path / "nan.obj"
    p.write_text("v nan 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 2 3\n")
    return p


def _flat_obj(tmp_path):
    p = tmp_path / "flat.obj"
    p.write_text("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n")
    return p


def _existing(path):
    path.write_bytes(b"ply\n")
    return path


def _corrupt_glb(tmp_path):
    p = tmp_path / "bad.glb"
    p.write_bytes(b"glTF\x02\x00\x00\x00\xff\xff\x00")
    return p


def _empty(tmp_path):
    p = tmp_path / "empty.ply"
    p.write_bytes(b"")
    return p


def _unknown(tmp_path):
    p = tmp_path / "mesh.dae2"
    p.write_text("x")
    return p


CENTRE = ["--center", "0.14,0.2,0.3"]
BAD = {
    "missing file": (lambda t, b: [t / "missing.obj", *CENTRE], "not found"),
    "a directory": (lambda t, b: [t, *CENTRE], "directory"),
    "corrupt file": (lambda t, b: [_corrupt_glb(t), *CENTRE], "cannot read"),
    "unknown extension": (lambda t, b: [_unknown(t), *CENTRE], "unsupported mesh format"),
    "empty mesh": (lambda t, b: [_empty(t), *CENTRE], "empty"),
    "NaN vertices": (lambda t, b: [_nan_obj(t), *CENTRE], "NaN"),
    "degenerate faces": (lambda t, b: [_flat_obj(t), *CENTRE], "degenerate"),
    "centre of two values": (lambda t, b: [b, "--center", "0.1,0.2"], "needs 3"),
    "centre not numbers": (lambda t, b: [b, "--center", "a,b,c"], "must be numbers"),
    "centre nan": (lambda t, b: [b, "--center", "nan,0,0"], "finite"),
    "centre far off": (lambda t, b: [b, "--center", "1,1,1"], "from the surface"),
    "no centre": (lambda t, b: [b], "exactly one"),
    "both centre and index": (lambda t, b: [b, *CENTRE, "--point-index", "1"], "exactly one"),
    "point index out of range": (lambda t, b: [b, "--point-index", "99"], "out of range"),
    "zero num points": (lambda t, b: [b, *CENTRE, "--num-points", "0"], "--num-points must be 1..100000"),
    "negative num points": (lambda t, b: [b, *CENTRE, "--num-points", "-5"], "--num-points must be 1..100000"),
    "too few points": (lambda t, b: [b, *CENTRE, "--num-points", "100"], "too few"),
    "zero region size": (lambda t, b: [b, *CENTRE, "--region-size", "0"], "positive"),
    "region above patch count": (lambda t, b: [b, *CENTRE, "--region-size", "200"], "larger than"),
    "bad units": (lambda t, b: [b, *CENTRE, "--units", "ft"], "--units"),
    "output exists": (lambda t, b: [b, *CENTRE, "--out", _existing(t / "old.ply")], "already exists"),
    "output named .obj": (lambda t, b: [b, *CENTRE, "--out", t / "r.obj"], "writes a PLY point cloud, not .obj"),
    "output folder missing": (lambda t, b: [b, *CENTRE, "--out", t / "no" / "r.ply"], "does not exist"),
    "output is a folder": (lambda t, b: [b, *CENTRE, "--out", t], "is a directory"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_gives_one_line_exit_2_and_writes_nothing(tmp_path, box_obj, case):
    make_args, message = BAD[case]
    work = tmp_path / "work"
    work.mkdir()
    before = sorted(p.name for p in work.iterdir())
    args = make_args(work, box_obj)
    result = invoke("region", *args, *([] if "--out" in map(str, args) else ["--out", work / "r.ply"]))
    assert result.exit_code == 2, (case, result.output)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert message in lines[0]
    assert "Traceback" not in result.output
    leftovers = sorted(p.name for p in work.iterdir() if p.name not in before and not p.name.endswith((".obj", ".glb", ".ply", ".dae2")))
    assert leftovers == [] and not (work / "r.ply").exists()


def test_bad_option_types_are_one_line_usage_errors(box_obj):
    """Typer's own parsing errors go through main(): one line, exit 2, no help panel."""
    for args in (["region", str(box_obj), "--region-size", "many"], ["region", str(box_obj), "--bogus"]):
        proc = subprocess.run([sys.executable, "-m", "regiongrasp_cli", *args], capture_output=True, text=True)
        assert proc.returncode == 2
        lines = [line for line in proc.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr


def test_debug_shows_the_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "regiongrasp_cli", "--debug", "region", str(tmp_path / "missing.obj"), "--center", "0,0,0"],
        capture_output=True, text=True,
    )
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "InputError" in proc.stderr


def test_version_and_info():
    from regiongrasp_cli import __version__

    result = invoke("--version")
    assert result.exit_code == 0 and __version__ in result.stdout
    result = invoke("info", "--json")
    assert result.exit_code == 0
    facts = json.loads(result.stdout)
    assert facts["version"] == __version__ and facts["torch"].startswith("2.")


def test_region_on_a_long_object_shows_the_cloud_generate_uses(tmp_path):
    """A 40 cm rod: the written cloud is the surface within the reach, as generate's."""
    rod = tmp_path / "rod.obj"
    trimesh.creation.box((0.4, 0.03, 0.03)).export(rod)
    for reach, within in ((None, 0.15), ("0", None)):
        out = tmp_path / f"r-{reach}.ply"
        result = invoke("region", rod, "--center", "0.2,0,0", "--out", out, "--json",
                        *([] if reach is None else ["--reach-cm", reach]))
        assert result.exit_code == 0, result.output
        data = json.loads(result.stdout)
        assert data["points_within_m"] == within
        x = np.asarray(trimesh.load(out).vertices)[:, 0]
        assert (x.min() > 0.2 - 0.151) if within else (x.min() < -0.19)
    result = invoke("region", rod, "--center", "0.2,0,0", "--out", tmp_path / "bad.ply", "--reach-cm", "2")
    assert result.exit_code == 2 and "--reach-cm must be 0" in result.output and not (tmp_path / "bad.ply").exists()
