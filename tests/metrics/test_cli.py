"""`regiongrasp metrics` on small generate-format folders written here (a box and a slab clamp)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app, main
from tests.metrics.shapes import box, clamp_hand, write_run


@pytest.fixture
def run_dir(tmp_path):
    held, faces, sets = clamp_hand(0.001)
    away, _, _ = clamp_hand(0.001, shift=(0.0, 0.0, 0.5))
    sunk, _, _ = clamp_hand(0.004)
    return write_run(tmp_path / "run", np.stack([held, away, sunk, held]), faces, sets)


def test_metrics_writes_report_and_prints_summary(run_dir):
    result = CliRunner().invoke(app, ["metrics", str(run_dir), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["headline"]["grasps"] == 4
    report = json.loads((run_dir / "report.json").read_text())
    rows = report["grasps"]
    assert [r["index"] for r in rows] == [0, 1, 2, 3]
    held, away, sunk = rows[0], rows[1], rows[2]
    assert held["cr"] == 1.0 and held["region_contact"] and held["in_contact"]
    assert held["gd_cm"] < 0.5 and away["gd_cm"] > 10.0
    assert not away["in_contact"] and away["contact_area_cm2"] == 0.0 and away["iv_cm3"] == 0.0
    # Each slab sinks 4 mm into the cube over 4 x 4 cm of it: 2 x 0.4 x 4 x 4 = 12.8 cm^3.
    assert sunk["iv_cm3"] == pytest.approx(12.8, rel=0.01)
    # Depth is measured at hand vertices (the peers' definition); this coarse slab has none
    # inside the cube (its corners overhang the cube), so 0 although it overlaps 12.8 cm^3.
    assert sunk["depth_cm"] == 0.0
    assert held["finger_contact"] == {"thumb": True, "index": True, "palm": False}
    summary = report["summary"]
    assert summary["divdist"]["num_groups"] == 1 and summary["divdist"]["num_pairs"] == 2
    assert summary["rates"]["gd_stable"]["rate"] == pytest.approx(0.75)
    assert "cr" in report["definitions"]
    md = (run_dir / "report.md").read_text()
    assert "CR (%)" in md and "report_histograms.png" in md
    assert (run_dir / "report_histograms.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(run_dir.glob(".*.tmp"))


def test_metrics_units_are_converted(tmp_path):
    held, faces, sets = clamp_hand(0.001)
    obj = box((0.04, 0.04, 0.04))
    obj.apply_scale(100.0)  # the file in cm
    pts = np.asarray(obj.sample(512, seed=0))
    folder = write_run(tmp_path / "cm", held[None] * 100.0, faces, sets, obj=obj, points=pts,
                       region_ids=np.flatnonzero(pts[:, 0] < 0.0), unit_scale=0.01)
    result = CliRunner().invoke(app, ["metrics", str(folder), "--json", "--no-sim"])
    assert result.exit_code == 0, result.output
    row = json.loads((folder / "report.json").read_text())["grasps"][0]
    # 1 mm of each slab inside the cube over 4 x 4 cm: 3.2 cm^3, only if cm became metres.
    assert row["iv_cm3"] == pytest.approx(3.2, rel=0.01) and row["gd_cm"] is None


def test_point_cloud_object_is_refused_unless_cloud_only(tmp_path):
    held, faces, sets = clamp_hand(0.001)
    folder = write_run(tmp_path / "cloud", held[None], faces, sets, point_cloud=True)
    result = CliRunner().invoke(app, ["metrics", str(folder)])
    assert result.exit_code == 2
    assert "point cloud" in result.output and "Traceback" not in result.output
    assert not (folder / "report.json").exists()
    result = CliRunner().invoke(app, ["metrics", str(folder), "--cloud-only", "--json"])
    assert result.exit_code == 0, result.output
    row = json.loads((folder / "report.json").read_text())["grasps"][0]
    assert row["cr"] == 1.0 and row["iv_cm3"] is None


def test_bad_inputs_exit_2_with_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit) as exc:
        main(["metrics", str(tmp_path / "empty")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "grasps.npz" in err
    result = CliRunner().invoke(app, ["metrics", str(tmp_path / "empty"), "--workers", "0"])
    assert result.exit_code == 2 and "--workers" in result.output


def test_workers_give_the_same_values(tmp_path, monkeypatch):
    import regiongrasp_cli.metrics.evaluate as run_module

    # One task per worker before its pool is replaced: with max_tasks_per_child this hung
    # on Python 3.11 once a worker retired with tasks queued (CPython gh-115634).
    monkeypatch.setattr(run_module, "TASKS_PER_WORKER", 1)
    held, faces, sets = clamp_hand(0.001)
    run_dir = write_run(tmp_path / "ten", np.stack([held + [0.0, 0.0, 0.002 * i] for i in range(10)]), faces, sets)
    one = CliRunner().invoke(app, ["metrics", str(run_dir), "--json", "--out", str(run_dir)])
    assert one.exit_code == 0, one.output
    rows1 = json.loads((run_dir / "report.json").read_text())["grasps"]
    (tmp_path / "par").mkdir()
    two = CliRunner().invoke(app, ["metrics", str(run_dir), "--workers", "2", "--out", str(tmp_path / "par")])
    assert two.exit_code == 0, two.output
    rows2 = json.loads((tmp_path / "par" / "report.json").read_text())["grasps"]
    assert len(rows1) == len(rows2) == 10  # three chunks of at most 4 grasps, over two processes
    for a, b in zip(rows1, rows2):
        assert a["gd_cm"] == pytest.approx(b["gd_cm"], abs=1e-9)
        assert a["iv_cm3"] == b["iv_cm3"] and a["cr"] == b["cr"]


def test_ground_truth_gives_gdr(run_dir, tmp_path):
    held, faces, sets = clamp_hand(0.001)
    gt = write_run(tmp_path / "gt", np.stack([held, held]), faces, sets)
    result = CliRunner().invoke(app, ["metrics", str(run_dir), "--ground-truth", str(gt), "--json"])
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)["summary"]
    assert s["gdr"] == pytest.approx(s["numbers"]["gd_cm"]["mean"] / s["gd_ground_truth_mean_cm"])
    assert s["gdr"] > 5  # one of four grasps drops the cube; the ground truth holds it


def test_strict_simulation_in_the_report(tmp_path):
    held, faces, sets = clamp_hand(0.001)
    folder = write_run(tmp_path / "strict", held[None], faces, sets)
    result = CliRunner().invoke(app, ["metrics", str(folder), "--strict", "--gravity-axis", "+y", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads((folder / "report.json").read_text())
    row = report["grasps"][0]
    assert row["strict_stable"] is True and row["strict_gd_cm"] < 3.0
    assert report["settings"]["sim"]["gravity_axis"] == "+y"
    bad = CliRunner().invoke(app, ["metrics", str(folder), "--gravity-axis", "down"])
    assert bad.exit_code == 2 and "--gravity-axis" in bad.output


def test_out_may_be_a_new_folder_and_is_removed_on_failure(run_dir, tmp_path):
    new = tmp_path / "new-report"
    result = CliRunner().invoke(app, ["metrics", str(run_dir), "--no-sim", "--no-grip", "--out", str(new)])
    assert result.exit_code == 0, result.output
    assert (new / "report.json").is_file()
    bad = tmp_path / "never"
    failed = CliRunner().invoke(app, ["metrics", str(tmp_path / "missing-run"), "--out", str(bad)])
    assert failed.exit_code == 2 and not bad.exists()
