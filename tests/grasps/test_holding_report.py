"""Force closure and the grip test in the metrics: per grasp in the full report, grasps.json and
the viewer; per run in the summary and report.md; `--no-grip` leaves the grip test out (a
partial report) and keeps force closure; `regiongrasp metrics OUTDIR` adds them to a quick run."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.metrics.options import LEFT_OUT

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
runner = CliRunner()
HOLD_KEYS = ("epsilon", "force_closure", "grip_held", "grip_success", "grip_max_cm")


def _generate(out: Path, weights, *extra) -> Path:
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "2", "--seed", "1",
                                 "--weights", str(weights), "--out", str(out), *extra])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def full_run(tmp_path_factory, random_weights):
    return _generate(tmp_path_factory.mktemp("hold") / "full", random_weights, "--metrics", "full")


def _check_rows(rows):
    for r in rows:
        assert r["epsilon"] >= 0.0 and r["force_closure"] == (r["epsilon"] > 1e-3)
        assert isinstance(r["grip_held"], int) and 0 <= r["grip_held"] <= 6
        assert r["grip_success"] == (r["grip_held"] == 6)
        assert r["grip_max_cm"] >= 0.0
        assert r["timings"]["closure"] > 0 and r["timings"]["grip"] > 0


def test_full_report_has_the_holding_values_per_grasp_and_per_run(full_run):
    report = json.loads((full_run / "report.json").read_text())
    assert report["tier"] == "full" and report["left_out"] is None
    assert report["settings"]["closure"] and report["settings"]["grip"]
    assert report["settings"]["grip_settings"]["hold_cm"] == 2.0
    rows = report["grasps"]
    _check_rows(rows)
    s = report["summary"]
    assert s["rates"]["force_closure"] == {"rate": np.mean([r["force_closure"] for r in rows]), "n": 2}
    assert s["rates"]["grip_success"]["n"] == 2
    assert s["numbers"]["epsilon"]["mean"] == pytest.approx(np.mean([r["epsilon"] for r in rows]))
    md = (full_run / "report.md").read_text()
    assert "force closure (%)" in md and "grip success (%)" in md and "**epsilon**" in md
    doc = json.loads((full_run / "grasps.json").read_text())
    for g, r in zip(doc["grasps"], rows):
        assert {k: g["metrics"][k] for k in HOLD_KEYS} == {k: r[k] for k in HOLD_KEYS}
    viewer = (full_run / "viewer.html").read_text()
    assert '"grip_held"' in viewer and "grip: directions held" in viewer


def test_no_grip_keeps_force_closure_and_names_what_it_left_out(tmp_path, random_weights):
    folder = _generate(tmp_path / "nogrip", random_weights, "--metrics", "full", "--no-grip")
    report = json.loads((folder / "report.json").read_text())
    assert report["tier"] == "partial" and report["left_out"]["values"] == list(LEFT_OUT["grip"])
    for r in report["grasps"]:
        assert r["epsilon"] is not None and r["grip_held"] is None and "grip" not in r["timings"]


def test_metrics_outdir_adds_them_to_a_quick_run(tmp_path, random_weights, full_run):
    folder = _generate(tmp_path / "quick", random_weights)
    quick = json.loads((folder / "report.json").read_text())
    assert all(k in quick["left_out"]["values"] for k in HOLD_KEYS)
    assert all(r[k] is None for r in quick["grasps"] for k in HOLD_KEYS)
    result = runner.invoke(app, ["metrics", str(folder), "--json"])
    assert result.exit_code == 0, result.output
    headline = json.loads(result.stdout)["headline"]
    assert "force closure (%)" in headline and "grip success (%)" in headline
    rows = json.loads((folder / "report.json").read_text())["grasps"]
    _check_rows(rows)
    full = json.loads((full_run / "report.json").read_text())["grasps"]
    for r, f in zip(rows, full):  # the same grasps (same seed): the same values as generate's full report
        assert {k: r[k] for k in HOLD_KEYS} == {k: f[k] for k in HOLD_KEYS}


def test_hand_parameters_give_the_stored_hands(full_run):
    from regiongrasp_cli.metrics.holding import hand_transforms
    from regiongrasp_cli.rundir.read import load_run

    run = load_run(full_run)
    transforms, source = hand_transforms(run)
    assert transforms.shape == (2, 16, 4, 4) and source.startswith("hand layer")
    from dataclasses import replace

    assert hand_transforms(replace(run, hand_id="mano"))[0] is None
    moved = replace(run, transl=run.transl + 0.01)
    none, why = hand_transforms(moved)
    assert none is None and "do not give the stored vertices" in why
