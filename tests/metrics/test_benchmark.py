"""`regiongrasp metrics --benchmark` and grasp datasets as metrics input, on tiny cases.

One test-split object (bottle-0004, the split's first), 1-2 regions, 2 samples, and a
two-grasp ground truth cut from the committed data/synth-test-v0. The object cache is built
once for the module (a few seconds) instead of once per test.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app, main

DATA = Path(__file__).resolve().parents[2] / "data" / "synth-test-v0"
OBJECT = "bottle-0004"


@pytest.fixture(scope="module")
def module_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(autouse=True)
def _private_cache(module_cache, monkeypatch):  # replaces the per-test cache of conftest.py
    monkeypatch.setenv("REGIONGRASP_CACHE", str(module_cache))


@pytest.fixture(scope="module")
def tiny_gt(tmp_path_factory):
    """The first two ground-truth grasps of bottle-0004 (regions at sample points 0 and 1)."""
    from regiongrasp_cli.grasps.dataset import read_grasp_dataset, write_grasp_dataset

    data = read_grasp_dataset(DATA)
    rows = np.flatnonzero(data.arrays["object_id"] == OBJECT)[:2]
    arrays = {k: v[rows] for k, v in data.arrays.items()}
    root = tmp_path_factory.mktemp("gt") / "tiny-gt"
    return write_grasp_dataset(root, arrays, hand_id=data.manifest["hand_id"], made={"from": str(DATA)})


def _finite(x) -> bool:
    return x is not None and math.isfinite(x)


def test_benchmark_rows_columns_and_ground_truth(tiny_gt, tmp_path, monkeypatch):
    # The per-row histograms are report.py's (tested there) and cost seconds of matplotlib here.
    monkeypatch.setattr("regiongrasp_cli.metrics.report.histogram_png", lambda rows: None)
    out = tmp_path / "bench"
    result = CliRunner().invoke(app, ["metrics", "--benchmark", "test", "--objects", "1", "--regions", "2",
                                      "--samples", "2", "--gt", str(tiny_gt), "--out", str(out), "--json",
                                      "--workers", "1"])
    assert result.exit_code == 0, result.output
    table = json.loads(result.stdout)
    assert table["objects"] == [OBJECT] and table["region_anchors"][OBJECT] == [0, 1]
    assert table["columns"] == ["CR (%)", "CCA/IV (cm^-1)", "IV (cm^3)", "GD (cm)", "GDR", "DivDist (mm)",
                                "region contact (%)", "CA (cm^2)"]
    kinds = [r["kind"] for r in table["rows"]]
    assert kinds == ["model", "baseline", "ground truth"]
    model, baseline, gt = table["rows"]
    assert model["grasps"] == baseline["grasps"] == 4 and gt["grasps"] == 2
    assert "region mask removed" in baseline["method"]
    for row in (model, baseline):
        for col in ("CR (%)", "IV (cm^3)", "GD (cm)", "GDR", "DivDist (mm)", "CA (cm^2)"):
            assert _finite(row[col]), (row["method"], col, row[col])
        assert 0.0 <= row["CR (%)"] <= 100.0 and row["DivDist (mm)"] > 0.0
        # CCA/IV is undefined (None) only when no grasp interpenetrates at all.
        assert _finite(row["CCA/IV (cm^-1)"]) or row["IV (cm^3)"] == 0.0
        # GDR is the row's mean GD over the ground truth's mean GD.
        assert row["GDR"] == pytest.approx(row["GD (cm)"] / gt["GD (cm)"])
    assert gt["GDR"] is None and gt["DivDist (mm)"] is None and _finite(gt["CR (%)"])
    # The per-run outputs: a generate folder per object and region, a report per row.
    assert (out / "table.md").is_file() and json.loads((out / "benchmark.json").read_text())["rows"]
    row_dirs = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert row_dirs == ["1-regiongrasp-open-cpu", "1-regiongrasp-open-cpu-no-region", "ground-truth"]
    report = json.loads((out / "1-regiongrasp-open-cpu" / "report.json").read_text())
    assert [i["name"] for i in report["inputs"]] == [f"{OBJECT}_r0", f"{OBJECT}_r1"]
    assert (out / "1-regiongrasp-open-cpu" / f"{OBJECT}_r0" / "grasps.npz").is_file()
    assert not list(tmp_path.glob(".benchmark.*"))


def test_benchmark_without_ground_truth_has_no_gdr(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["metrics", "--benchmark", "test", "--objects", "1", "--regions", "1", "--samples", "2", "--no-sim",
              "--workers", "1"])
    assert exc.value.code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header[:5] == ["method", "split", "grasps", "CR (%)", "CCA/IV (cm^-1)"] and "GDR" not in header
    assert "DivDist (mm)" in header and "IV (cm^3)" in header
    assert len(lines) == 4  # header, rule, the weights, the no-region baseline
    assert "(bundled)" in lines[2] and "region mask removed" in lines[3]
    for line in lines[2:]:
        cells = dict(zip(header, (c.strip() for c in line.strip("|").split("|"))))
        assert cells["split"] == "test" and cells["grasps"] == "2"
        assert math.isfinite(float(cells["CR (%)"])) and math.isfinite(float(cells["IV (cm^3)"]))
        assert cells["GD (cm)"] == "-"  # --no-sim


@pytest.mark.parametrize("args, needle", [
    (["--benchmark", "train"], "--benchmark must be one of test, val, ood"),
    (["--benchmark", "test", "--regions", "0"], "--regions must be at least 1"),
    (["--benchmark", "test", "--gt", "no/such/folder"], "--gt no/such/folder does not exist"),
    (["--benchmark", "test", "--gt", "."], "is not a grasp dataset"),
    (["--benchmark", "test", "--baseline", "random"], "--baseline must be one of"),
    (["--benchmark", "test", "--objects", "100000"], "the test split has"),
    (["--objects", "2"], "--objects goes with --benchmark"),
    (["--benchmark", "test", "some/outdir"], "give no OUTDIR"),
])
def test_bad_benchmark_options_exit_2_with_one_line(args, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["metrics", *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_dataset_folder_is_measured_on_its_library_objects(tiny_gt, tmp_path):
    from regiongrasp_cli.grasps.dataset import read_grasp_dataset

    result = CliRunner().invoke(app, ["metrics", str(tiny_gt), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads((tiny_gt / "report.json").read_text())
    assert (tiny_gt / "report.md").is_file()
    assert [i["folder"] for i in report["inputs"]] == [f"{tiny_gt}/{OBJECT}_a0000", f"{tiny_gt}/{OBJECT}_a0001"]
    # The synthesiser measured the same quantities when it made these grasps: the hand
    # rebuilt from the stored parameters on the library object gives the same IV and depth.
    q = read_grasp_dataset(tiny_gt).arrays
    rows = report["grasps"]
    assert [r["iv_cm3"] for r in rows] == pytest.approx(q["q_volume_cm3"].tolist(), abs=0.03)
    assert [r["depth_cm"] for r in rows] == pytest.approx(q["q_depth_cm"].tolist(), abs=1e-3)
    assert all(r["region_contact"] for r in rows)  # every accepted grasp had its thumb on its region
