"""Caught signals: one line, exit 128 + signum, no temporary folder left, none read as a result."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MUG = ROOT / "examples" / "mug.obj"


def _start(tmp_path, out):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    centres = ["0,-0.04,0.045", "0.04,0,0.05", "0,0.04,0.05", "-0.04,0,0.05", "0,-0.04,0.02", "0.04,0,0.02"]
    cmd = [sys.executable, "-m", "regiongrasp_cli", "generate", str(MUG), *[a for c in centres for a in ("--center", c)],
           "-n", "200", "-o", str(out)]  # long enough to be stopped while it samples and writes
    return subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_work(proc, out, timeout=120.0):
    """Until the batch has started writing (its root exists) or the process ended."""
    start = time.monotonic()
    while time.monotonic() - start < timeout and proc.poll() is None:
        if out.exists():
            return
        time.sleep(0.05)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_caught_signal_leaves_no_partial_folder(tmp_path, sig):
    out = tmp_path / "runs"
    proc = _start(tmp_path, out)
    _wait_for_work(proc, out)
    time.sleep(0.5)  # into the batch
    if proc.poll() is None:
        proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal arrived")
    assert proc.returncode == 128 + sig, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and signal.Signals(sig).name in errors[0], stderr
    assert "Traceback" not in stderr
    leftovers = [p.name for d in (tmp_path, out) if d.is_dir() for p in d.iterdir() if p.name.startswith(".")]
    assert leftovers == []
    for run in out.iterdir() if out.is_dir() else []:
        assert (run / "grasps.json").is_file() and (run / "report.json").is_file()  # complete or absent
    if out.is_dir() and not any(out.iterdir()):
        pytest.fail("an empty batch root was left behind")


def test_hidden_partial_folders_are_never_read_as_runs(tmp_path):
    from regiongrasp_cli.rundir.read import find_runs

    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "grasps.npz").write_bytes(b"")
    partial = tmp_path / ".b.x1.partial"
    partial.mkdir()
    (partial / "grasps.npz").write_bytes(b"")
    assert find_runs([tmp_path]) == [tmp_path / "a"]


def test_stale_partials_are_swept_fresh_ones_kept(tmp_path):
    from regiongrasp_cli.outputs import STALE_S, atomic_folder

    stale, fresh = tmp_path / ".out.old1.partial", tmp_path / ".out.new1.partial"
    stale.mkdir()
    fresh.mkdir()
    past = time.time() - STALE_S - 60
    os.utime(stale, (past, past))
    with atomic_folder(tmp_path / "out") as tmp:
        (tmp / "x").write_text("x")
    assert not stale.exists() and fresh.exists() and (tmp_path / "out" / "x").is_file()
