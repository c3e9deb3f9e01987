"""Progress bars of the long commands: on stderr when it is a terminal, never otherwise, never
with --quiet. The commands run through `main` with sys.stderr replaced by a fake terminal
(a StringIO whose isatty() is True) or a plain StringIO; the library work behind the fast
ones is replaced by fakes that report progress as the real functions do."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pytest

from regiongrasp_cli.cli import main
from regiongrasp_cli.cli._progress import progress_bars

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture(autouse=True)
def _plain_terminal(monkeypatch):
    """rich decides by the stream alone: no FORCE_COLOR / TTY_COMPATIBLE from outside."""
    for name in ("FORCE_COLOR", "TTY_COMPATIBLE", "NO_COLOR"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("TERM", "xterm")
    monkeypatch.setenv("COLUMNS", "200")


def _run(monkeypatch, args: list[str], tty: bool) -> tuple[int, str]:
    """Exit code and stderr of `regiongrasp ARGS` with stderr a terminal or not."""
    stream = _Terminal() if tty else io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    monkeypatch.setattr(sys, "stderr", sys.__stderr__)
    return exc.value.code, stream.getvalue()


@pytest.mark.parametrize("tty, quiet, shown", [(True, False, True), (False, False, False), (True, True, False)])
def test_bars_show_on_a_terminal_unless_quiet(monkeypatch, tty, quiet, shown):
    stream = _Terminal() if tty else io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    with progress_bars(quiet) as bars:
        assert bool(bars) is shown and (bars.stage("x") is not None) is shown
        bars("scoring", 1, 4, "mug")
        bars("scoring", 3, 4, "box")
    text = stream.getvalue()
    if shown:
        assert "scoring" in text and "3/4" in text and "eta" in text and "box" in text, text
    else:
        assert text == ""


def _fake_training(seen: dict):
    def fake(*args, progress=None, **kwargs):
        seen["progress"] = progress
        if progress is not None:
            progress(0, 8, "")
            progress(3, 8, "loss 0.1234")
        raise KeyboardInterrupt

    return fake


@pytest.mark.parametrize("command", ["train", "pretrain"])
def test_train_and_pretrain_draw_the_steps(monkeypatch, tmp_path, command):
    from regiongrasp_cli.train import loop, pretrain

    seen: dict = {}
    monkeypatch.setattr(loop, "run_training", _fake_training(seen))
    monkeypatch.setattr(pretrain, "run_pretraining", _fake_training(seen))
    source = "--dataset" if command == "train" else "--objects"
    args = [command, source, tmp_path, "--out", tmp_path / "run"]
    if command == "train":
        tmp_path.joinpath("manifest.json").write_text("{}")
    for tty, quiet in ((True, False), (False, False), (True, True)):
        code, err = _run(monkeypatch, args + (["--quiet"] if quiet else []), tty)
        assert code == 130, err
        assert (seen.pop("progress") is not None) is (tty and not quiet)
        assert ("3/8" in err and "loss 0.1234" in err and command in err) is (tty and not quiet), err


def test_synth_draws_the_shard_objects_with_resumed_ones_out_of_the_total(monkeypatch, tmp_path):
    from regiongrasp_cli.synth import job
    from regiongrasp_cli.synth.run import RunSummary

    def fake_run_job(plan, progress=None):
        if progress is not None:
            progress("object_done", object_id="a", index=0, total=3, accepted=2, skipped=True)
            progress("object_start", object_id="b", index=1, total=3)
            progress("batch", object_id="b", accepted=1, tried=4)
            progress("object_done", object_id="b", index=1, total=3, accepted=1, skipped=False)
        return RunSummary(str(plan.job.out), 3, 1, 3, 4, {}, 1.0, 1.0)

    monkeypatch.setattr(job, "run_job", fake_run_job)
    args = ["synth", "--out", tmp_path / "ds", "--objects", "3"]
    code, err = _run(monkeypatch, args, tty=True)
    assert code == 0, err
    assert "synth shard 0/1" in err and "1/2" in err and "3 accepted, 1 done before" in err, err
    for extra, tty in ((["--quiet"], True), ([], False)):
        code, err = _run(monkeypatch, args + extra, tty)
        assert code == 0 and "synth shard" not in err, err


def test_metrics_draw_the_grasps_scored(monkeypatch, tmp_path):
    from regiongrasp_cli.experiments import score

    def fake_score_folders(outdirs, progress=None, **options):
        if progress is not None:
            progress(0, 5)
            progress(5, 5)
        return score.ScoreResult({"summary": {"num_grasps": 5}}, [])

    monkeypatch.setattr(score, "score_folders", fake_score_folders)
    monkeypatch.setattr("regiongrasp_cli.metrics.report.headline", lambda summary: {})
    for tty, quiet in ((True, False), (False, False), (True, True)):
        code, err = _run(monkeypatch, ["metrics", tmp_path] + (["-q"] if quiet else []), tty)
        assert code == 0, err
        assert ("scoring grasps" in err and "5/5" in err) is (tty and not quiet), err


def test_metrics_benchmark_draws_its_stages(monkeypatch):
    from regiongrasp_cli.experiments import benchmark_run

    def fake_run_benchmark(options, out=None, progress=None):
        if progress is not None:
            progress("generating", 1, 2)
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark_run, "run_benchmark", fake_run_benchmark)
    code, err = _run(monkeypatch, ["metrics", "--benchmark", "test", "--objects", "1"], tty=True)
    assert code == 130 and "generating" in err and "1/2" in err, err
    code, err = _run(monkeypatch, ["metrics", "--benchmark", "test", "--objects", "1", "--quiet"], tty=True)
    assert code == 130 and "generating" not in err, err


def test_generate_draws_runs_and_refinement_steps(monkeypatch, tmp_path):
    args = ["generate", EXAMPLES / "mug.obj", "--center", "0,-0.04,0.045", "--center", "0.04,0,0.05", "-n", "2",
            "--oversample", "1", "--refine", "--refine-steps", "3", "--metrics", "none", "--json"]
    code, err = _run(monkeypatch, args + ["--out", tmp_path / "a"], tty=True)
    assert code == 0, err
    assert "runs" in err and "2/2" in err and "refining" in err and "3/3" in err, err
    assert err.count("wrote ") == 2  # the folders' lines still come, above the bars
    code, err = _run(monkeypatch, args + ["--out", tmp_path / "b", "--quiet"], tty=True)
    assert code == 0 and "refining" not in err and err.count("wrote ") == 2, err
    assert json.loads((tmp_path / "a" / "mug_r00" / "grasps.json").read_text())["grasps"]
