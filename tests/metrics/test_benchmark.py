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
    from regiongrasp_cli.dataset.format import read_grasp_dataset, write_grasp_dataset

    data = read_grasp_dataset(DATA)
    rows = np.flatnonzero(data.arrays["object_id"] == OBJECT)[:2]
    arrays = {k: v[rows] for k, v in data.arrays.items()}
    root = tmp_path_factory.mktemp("gt") / "tiny-gt"
    return write_grasp_dataset(root, arrays, hand_id=data.manifest["hand_id"], made={"from": str(DATA)})


def _finite(x) -> bool:
    return x is not None and math.isfinite(x)


def test_benchmark_rows_columns_and_ground_truth(tiny_gt, tmp_path, monkeypatch):
    # The per-row histograms are report.py's (tested there) and cost seconds of matplotlib here.
    monkeypatch.setattr("regiongrasp_cli.metrics.report.histogram_png", lambda rows, left_out=(): None)
    out = tmp_path / "bench"
    result = CliRunner().invoke(app, ["metrics", "--benchmark", "test", "--objects", "1", "--regions", "2",
                                      "--samples", "2", "--gt", str(tiny_gt), "--out", str(out), "--json",
                                      "--workers", "1"])
    assert result.exit_code == 0, result.output
    table = json.loads(result.stdout)
    assert table["objects"] == [OBJECT] and table["region_anchors"][OBJECT] == [0, 1]
    assert table["columns"] == ["CR (%)", "CCA/IV (cm^-1)", "IV (cm^3)", "GD (cm)", "GDR", "DivDist (mm)",
                                "region contact (%)", "CA (cm^2)", "force closure (%)", "grip success (%)"]
    kinds = [r["kind"] for r in table["rows"]]
    assert kinds == ["model", "screened", "baseline", "ground truth"]  # screened: generate's default --oversample
    model, screened, baseline, gt = table["rows"]
    assert model["grasps"] == screened["grasps"] == baseline["grasps"] == 4 and gt["grasps"] == 2
    assert screened["method"] == f"{model['method']}, screened x8"
    assert "region mask removed" in baseline["method"]
    for row in (model, screened, baseline):
        for col in ("CR (%)", "IV (cm^3)", "GD (cm)", "GDR", "DivDist (mm)", "CA (cm^2)"):
            assert _finite(row[col]), (row["method"], col, row[col])
        assert 0.0 <= row["CR (%)"] <= 100.0 and row["DivDist (mm)"] > 0.0
        # CCA/IV is undefined (None) only when no grasp interpenetrates at all.
        assert _finite(row["CCA/IV (cm^-1)"]) or row["IV (cm^3)"] == 0.0
        # GDR is the row's mean GD over the ground truth's mean GD.
        assert row["GDR"] == pytest.approx(row["GD (cm)"] / gt["GD (cm)"])
    assert gt["GDR"] is None and gt["DivDist (mm)"] is None and _finite(gt["CR (%)"])
    for row in table["rows"]:  # the holding columns: shares of each row's grasps, the ground truth's too
        for col in ("force closure (%)", "grip success (%)"):
            assert _finite(row[col]) and 0.0 <= row[col] <= 100.0, (row["method"], col, row[col])
    # The per-run outputs: a generate folder per object and region, a report per row.
    assert (out / "table.md").is_file() and json.loads((out / "benchmark.json").read_text())["rows"]
    row_dirs = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert row_dirs == ["1-regiongrasp-open-cpu", "1-regiongrasp-open-cpu-no-region", "1-regiongrasp-open-cpu-screened",
                        "ground-truth"]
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
    assert len(lines) == 5  # header, rule, the weights, their screened grasps, the no-region baseline
    assert "(bundled)" in lines[2] and "screened x8" in lines[3] and "region mask removed" in lines[4]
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
    from regiongrasp_cli.dataset.format import read_grasp_dataset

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


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    from tests.grasps.tiny import tiny_weights

    return tiny_weights(tmp_path_factory.mktemp("weights") / "tiny.safetensors")


def test_refined_row_is_paired_with_the_raw_row_and_lowers_iv(tiny, tmp_path, monkeypatch):
    monkeypatch.setattr("regiongrasp_cli.metrics.report.histogram_png", lambda rows, left_out=(): None)
    out = tmp_path / "bench"
    result = CliRunner().invoke(app, ["metrics", "--benchmark", "test", "--objects", "1", "--regions", "1",
                                      "--samples", "3", "--weights", str(tiny), "--refine", "--refine-steps", "5",
                                      "--oversample", "1",
                                      "--no-sim", "--workers", "1", "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = json.loads(result.stdout)
    assert [r["kind"] for r in table["rows"]] == ["model", "refined", "baseline"]
    raw, refined, _ = table["rows"]
    assert refined["method"] == f"{raw['method']}, refined" and refined["grasps"] == raw["grasps"] == 3
    assert table["settings"]["refine_steps"] == 5 and table["seconds"]["refine"] > 0
    for col in ("CR (%)", "IV (cm^3)", "DivDist (mm)", "CA (cm^2)"):
        assert _finite(refined[col]), col
    # Paired: the refined row refined the raw row's very hands (same seed, not a new sample).
    with np.load(out / "1-tiny" / f"{OBJECT}_r0" / "grasps.npz") as a, \
            np.load(out / "1-tiny-refined" / f"{OBJECT}_r0" / "grasps.npz") as b:
        np.testing.assert_array_equal(b["before_refine_vertices"], a["vertices"])
        assert not np.allclose(b["vertices"], a["vertices"])
    # The untrained tiny model puts its hands deep inside the bottle (measured: 77 cm^3 a
    # grasp); the push-out moves every such hand out, so IV must fall, grasp for grasp.
    iv = [[g["iv_cm3"] for g in json.loads((out / row / "report.json").read_text())["grasps"]]
          for row in ("1-tiny", "1-tiny-refined")]
    assert min(iv[0]) > 10.0 and all(after < before for before, after in zip(*iv)), iv
    assert refined["IV (cm^3)"] < raw["IV (cm^3)"]


def test_refine_options_need_benchmark_and_refine(capsys):
    for args, needle in ((["--refine"], "--refine goes with --benchmark"),
                         (["--benchmark", "test", "--refine-steps", "3"], "--refine-steps goes with --refine"),
                         (["--benchmark", "test", "--refine", "--refine-steps", "-1"], "--refine-steps must be 0")):
        with pytest.raises(SystemExit) as exc:
            main(["metrics", *args])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and needle in err, err


def test_screened_row_follows_the_model_row(tiny, tmp_path, monkeypatch):
    monkeypatch.setattr("regiongrasp_cli.metrics.report.histogram_png", lambda rows, left_out=(): None)
    result = CliRunner().invoke(app, ["metrics", "--benchmark", "test", "--objects", "1", "--regions", "1",
                                      "--samples", "2", "--weights", str(tiny), "--oversample", "3",
                                      "--no-sim", "--workers", "1", "--json", "--baseline", "none"])
    assert result.exit_code == 0, result.output
    table = json.loads(result.stdout)
    assert [r["kind"] for r in table["rows"]] == ["model", "screened"]
    raw, screened = table["rows"]
    assert screened["method"] == f"{raw['method']}, screened x3" and screened["grasps"] == 2
    assert table["settings"]["oversample"] == 3
    bad = CliRunner().invoke(app, ["metrics", "--benchmark", "test", "--oversample", "0"])
    assert bad.exit_code == 2 and "--oversample must be at least 1" in bad.output


def test_rotations_add_a_twin_row_on_turned_copies(tiny, tmp_path, monkeypatch):
    """--rotations K: each row's twin on K rigidly turned copies of the object, the regions
    turned with it; the copies are the same whatever K (per-object seeded stream)."""
    import trimesh

    from regiongrasp_cli.experiments.benchmark import BenchmarkOptions
    from regiongrasp_cli.experiments.benchmark_generate import object_rotations

    monkeypatch.setattr("regiongrasp_cli.metrics.report.histogram_png", lambda rows, left_out=(): None)
    out = tmp_path / "bench"
    result = CliRunner().invoke(app, ["metrics", "--benchmark", "test", "--objects", "1", "--regions", "1",
                                      "--samples", "2", "--weights", str(tiny), "--oversample", "1", "--rotations", "2",
                                      "--no-sim", "--no-grip", "--workers", "1", "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = json.loads(result.stdout)
    assert [r["kind"] for r in table["rows"]] == ["model", "model", "baseline", "baseline"]
    model, turned, baseline, baseline_turned = table["rows"]
    assert turned["method"] == f"{model['method']}, rotated x2" and baseline_turned["method"].endswith(", rotated x2")
    assert model["grasps"] == 2 and turned["grasps"] == baseline_turned["grasps"] == 4  # 2 copies x 1 region x 2
    assert table["settings"]["rotations"] == 2 and _finite(turned["CR (%)"])
    assert sorted(p.name for p in (out / "1-tiny-rotated").iterdir() if p.is_dir()) == [f"{OBJECT}_q1_r0", f"{OBJECT}_q2_r0"]

    def run(name):
        folder = out / name
        mesh = trimesh.load(folder / "object.obj", force="mesh", process=False)
        return np.asarray(mesh.vertices), json.loads((folder / "grasps.json").read_text())

    rots = object_rotations(BenchmarkOptions(split="test", rotations=2), 0)
    assert np.allclose(object_rotations(BenchmarkOptions(split="test", rotations=1), 0), rots[:1])
    assert np.allclose(rots @ rots.transpose(0, 2, 1), np.eye(3), atol=1e-6)
    v0, meta0 = run(f"1-tiny/{OBJECT}_r0")
    for q, rot in enumerate(rots, start=1):
        vq, meta = run(f"1-tiny-rotated/{OBJECT}_q{q}_r0")
        # a rigid turn of the upright mesh (about a fixed point), not the mesh itself
        assert np.allclose(vq - vq.mean(0), (v0 - v0.mean(0)) @ rot.T, atol=1e-6)
        assert not np.allclose(vq, v0, atol=1e-3)
        # the region asked for at the turned centre; it snaps to the copy's own sample (resampled,
        # so another even sample of the surface: its nearest point within the spacing, ~2 mm)
        # (the upright run's requested centre is the anchor itself; its `center` is the snap
        # on the cloud the model saw, which is the crop within reach on a long object)
        want = (np.asarray(meta0["region"]["requested_center"]) - v0.mean(0)) @ rot.T + vq.mean(0)
        assert np.allclose(meta["region"]["requested_center"], want, atol=1e-6)
        assert np.linalg.norm(np.asarray(meta["region"]["center"]) - want) < 5e-3
    bad = CliRunner().invoke(app, ["metrics", "--benchmark", "test", "--rotations", "-1"])
    assert bad.exit_code == 2 and "--rotations must be in 0..64" in bad.output
    alone = CliRunner().invoke(app, ["metrics", "--rotations", "2"])
    assert alone.exit_code == 2 and "--rotations goes with --benchmark" in alone.output
