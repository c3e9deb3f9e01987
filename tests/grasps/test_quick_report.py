"""generate's default quick report: the full report's values for what it holds, says what it
left out and how to add it; `regiongrasp metrics OUTDIR` turns it into the full report in place;
--metrics / --no-metrics / --simulate are checked before anything is written."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.metrics.options import LEFT_OUT

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
runner = CliRunner()
QUICK_LEFT_OUT = [*LEFT_OUT["contact"], *LEFT_OUT["iv"], *LEFT_OUT["simulate"], *LEFT_OUT["closure"], *LEFT_OUT["grip"]]


def _generate(out: Path, weights, *extra) -> Path:
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "4", "--seed", "1",
                                 "--weights", str(weights), "--out", str(out), *extra])
    assert result.exit_code == 0, result.output
    return out


def _rows(folder: Path) -> list[dict]:
    """report.json's per-grasp rows without what differs between two runs of the same grasps."""
    rows = json.loads((folder / "report.json").read_text())["grasps"]
    return [{k: v for k, v in r.items() if k not in ("timings", "run")} for r in rows]


def _summary(folder: Path) -> dict:
    s = json.loads((folder / "report.json").read_text())["summary"]
    return {k: v for k, v in s.items() if k != "seconds_per_grasp"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory, random_weights):
    root = tmp_path_factory.mktemp("quick")
    return {"quick": _generate(root / "quick", random_weights),
            "full": _generate(root / "full", random_weights, "--metrics", "full")}


def test_quick_report_values_are_the_full_reports(runs):
    quick, full = _rows(runs["quick"]), _rows(runs["full"])
    assert len(quick) == len(full) == 4
    for q, f in zip(quick, full):
        assert all(q[k] is None for k in QUICK_LEFT_OUT if k in q)
        assert all(f[k] is not None for k in QUICK_LEFT_OUT if k in f)
        held = {k: v for k, v in q.items() if k not in QUICK_LEFT_OUT}
        assert held == {k: f[k] for k in held}
        assert held["region_contact"] is not None and held["cr"] is not None
        assert held["joint_limit_violation"] is not None
    # (random weights miss the region; tests/metrics/test_fast_paths.py compares both outcomes)
    qs, fs = _summary(runs["quick"]), _summary(runs["full"])
    for key in ("divdist", "cluster", "cr_percent"):
        assert qs[key] == fs[key]
    for key in ("cr", "joint_limit_violation"):
        assert qs["numbers"][key] == fs["numbers"][key]
    assert qs["rates"]["region_contact"] == fs["rates"]["region_contact"]
    assert qs["cca_iv"] is None and qs["finger_contact"] == {}
    assert all(qs["numbers"][k]["n"] == 0 for k in ("contact_area_cm2", "depth_cm", "iv_cm3", "gd_cm"))


def test_quick_report_says_what_it_left_out_and_how_to_add_it(runs):
    folder = runs["quick"]
    report = json.loads((folder / "report.json").read_text())
    command = f"regiongrasp metrics {folder}"
    assert report["tier"] == "quick"
    assert report["left_out"] == {"values": QUICK_LEFT_OUT, "command": command}
    assert not report["settings"]["iv"] and not report["settings"]["simulate"]
    md = (folder / "report.md").read_text()
    assert "**Quick report.** Left out" in md and "IV (interpenetration volume)" in md and f"`{command}`" in md
    assert "contact area" in md and "penetration depth" in md
    metrics = json.loads((folder / "grasps.json").read_text())["grasps"][0]["metrics"]
    assert "cr" in metrics and "region_contact" in metrics
    assert not set(QUICK_LEFT_OUT) & set(metrics)  # absent, not null: the report says why
    doc = json.loads((folder / "grasps.json").read_text())
    assert doc["metrics_report"] == {"tier": "quick", "left_out": QUICK_LEFT_OUT, "command": command}
    viewer = (folder / "viewer.html").read_text()  # and so does the viewer, beside the metrics
    assert f"quick report, no contact, depth, IV, GD, force closure or grip test; {command} adds them" in viewer
    full = json.loads((runs["full"] / "report.json").read_text())
    assert full["tier"] == "full" and full["left_out"] is None
    assert "Left out" not in (runs["full"] / "report.md").read_text()


def test_metrics_outdir_upgrades_a_quick_run_to_full_in_place(runs, tmp_path):
    import shutil

    folder = tmp_path / "quick"
    shutil.copytree(runs["quick"], folder)
    before = {p.name for p in folder.iterdir()}
    result = runner.invoke(app, ["metrics", str(folder), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads((folder / "report.json").read_text())
    assert report["tier"] == "full" and report["left_out"] is None
    assert _rows(folder) == _rows(runs["full"]) and _summary(folder) == _summary(runs["full"])
    assert "Left out" not in (folder / "report.md").read_text()
    doc, full_doc = (json.loads((f / "grasps.json").read_text()) for f in (folder, runs["full"]))
    assert [g["metrics"] for g in doc["grasps"]] == [g["metrics"] for g in full_doc["grasps"]]
    assert '"iv_cm3"' in (folder / "viewer.html").read_text()  # the viewer shows the new metrics
    assert doc["metrics_report"] == {"tier": "full", "left_out": [], "command": None}
    assert "quick report" not in (folder / "viewer.html").read_text()
    assert {p.name for p in folder.iterdir()} == before  # replaced in place, no temporary files left


def test_metrics_outdir_upgrades_a_refined_quick_run_with_its_before_and_after(tmp_path, random_weights):
    folder = _generate(tmp_path / "refined", random_weights, "--refine", "--refine-steps", "2", "-n", "2")
    assert json.loads((folder / "report.json").read_text())["before_refine"]["grasps"][0]["iv_cm3"] is None
    result = runner.invoke(app, ["metrics", str(folder), "--no-sim"])
    assert result.exit_code == 0, result.output
    report = json.loads((folder / "report.json").read_text())
    assert report["tier"] == "partial" and report["left_out"]["values"] == list(LEFT_OUT["simulate"])
    assert report["left_out"]["command"] == f"regiongrasp metrics {folder}"
    assert all(r["iv_cm3"] is not None for r in report["before_refine"]["grasps"])
    doc = json.loads((folder / "grasps.json").read_text())
    assert all("iv_cm3" in g["metrics"] and "iv_cm3" in g["before_refine"]["metrics"] for g in doc["grasps"])
    assert "## Before refinement and after" in (folder / "report.md").read_text()


def test_no_metrics_is_metrics_none(tmp_path, random_weights):
    for name, flags in (("alias", ["--no-metrics"]), ("none", ["--metrics", "none"])):
        out = _generate(tmp_path / name, random_weights, *flags)
        assert not (out / "report.json").exists() and (out / "viewer.html").is_file()
        assert all(g["metrics"] == {} for g in json.loads((out / "grasps.json").read_text())["grasps"])


@pytest.mark.parametrize("flags, message", [
    (["--no-metrics", "--metrics", "full"], "--no-metrics is --metrics none"),
    (["--metrics", "fast"], "--metrics must be quick, full or none"),
    (["--simulate"], "--simulate goes with --metrics full or --top-k"),
    (["--metrics", "none", "--simulate"], "--simulate goes with --metrics full or --top-k"),
    (["--grip"], "--grip goes with --metrics full or --top-k"),
])
def test_contradictory_metrics_options_are_refused_before_writing(tmp_path, random_weights, flags, message):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "2",
                                 "--weights", str(random_weights), "--out", str(out), *flags])
    assert result.exit_code != 0 and message in result.output
    assert not out.exists()
