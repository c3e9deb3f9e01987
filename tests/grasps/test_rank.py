"""--top-k: the K best of N by the documented score, in rank order, files consistent; bad
values refused with one line before anything is written."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app
from regiongrasp_cli.grasps.rank import rank_order
from regiongrasp_cli.metrics.score import quality_score

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
runner = CliRunner()


def _run(tmp_path, name, random_weights, *extra):
    out = tmp_path / name
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "4", "--seed", "2",
                                 "--no-simulate", "--weights", str(random_weights), "--out", str(out), *extra])
    assert result.exit_code == 0, result.output
    return out


def test_rank_order_is_best_first_and_stable():
    assert rank_order(np.array([0.5, 2.0, 0.5, 1.0])).tolist() == [1, 3, 0, 2]


def test_top_k_keeps_the_k_best_by_the_score(tmp_path, random_weights):
    every = _run(tmp_path, "all", random_weights, "--top-k", "4")
    best = _run(tmp_path, "best", random_weights, "--top-k", "2")
    all_doc = json.loads((every / "grasps.json").read_text())
    doc = json.loads((best / "grasps.json").read_text())
    scores = [g["score"] for g in all_doc["grasps"]]
    assert scores == sorted(scores, reverse=True)
    assert sorted(g["sample_index"] for g in all_doc["grasps"]) == [0, 1, 2, 3]
    # The two kept are the first two of the full ranking, renumbered 0..1.
    assert [g["sample_index"] for g in doc["grasps"]] == [g["sample_index"] for g in all_doc["grasps"][:2]]
    assert [g["index"] for g in doc["grasps"]] == [0, 1] and doc["top_k"]["k"] == 2 and doc["top_k"]["of"] == 4
    # Each stored score is the documented score of the grasp's row in the run's report.
    report = json.loads((best / "report.json").read_text())
    assert [quality_score(r) for r in report["grasps"]] == pytest.approx([g["score"] for g in doc["grasps"]], abs=1e-5)
    # Files hold K grasps, in the same order.
    data = np.load(best / "grasps.npz")
    for key in ("vertices", "global_orient", "hand_pose", "betas", "transl", "score", "sample_index"):
        assert len(data[key]) == 2, key
    assert data["sample_index"].tolist() == [g["sample_index"] for g in doc["grasps"]]
    assert sorted(p.name for p in (best / "hands").iterdir()) == ["grasp_000.obj", "grasp_001.obj"]
    full = np.load(every / "grasps.npz")
    np.testing.assert_allclose(data["vertices"], full["vertices"][:2], atol=1e-6)


def test_top_k_without_metrics_still_scores(tmp_path, random_weights):
    out = _run(tmp_path, "nometrics", random_weights, "--top-k", "1", "--no-metrics")
    doc = json.loads((out / "grasps.json").read_text())
    assert not (out / "report.json").exists()
    assert len(doc["grasps"]) == 1 and "score" in doc["grasps"][0] and "iv_cm3" in doc["grasps"][0]["metrics"]


@pytest.mark.parametrize(
    "args,message",
    [
        (["--top-k", "0"], "--top-k must be positive"),
        (["--top-k", "5"], "more than the 4 grasps"),
        (["--refine-steps", "-1"], "--refine-steps"),
        (["--refine", "--refine-steps", "-1"], "--refine-steps"),
        (["--threads", "0"], "--threads must be 1..256"),
    ],
)
def test_bad_values_are_one_line_exit_2_nothing_written(tmp_path, random_weights, args, message):
    out = tmp_path / "run"
    result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "4", *args,
                                 "--weights", str(random_weights), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert list(tmp_path.iterdir()) == []


def test_generate_runs_torch_on_one_thread_unless_told(tmp_path, random_weights):
    """One torch thread by default (more crawl on a busy machine), --threads N otherwise."""
    import torch

    before = torch.get_num_threads()
    try:
        for args, want in (([], 1), (["--threads", "2"], 2)):
            torch.set_num_threads(3)
            out = tmp_path / f"t{want}"
            result = runner.invoke(app, ["generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "2", "--no-metrics",
                                         "--weights", str(random_weights), "--out", str(out), *args])
            assert result.exit_code == 0, result.output
            assert torch.get_num_threads() == want
    finally:
        torch.set_num_threads(before)
