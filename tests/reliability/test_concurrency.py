"""Two writers, one output folder: one complete result wins, the other says so in one line,
and no temporary folder is left behind (outputs.atomic_folder / publish_folder)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.outputs import FolderTaken, atomic_folder, atomic_path, atomic_savez
from tests.grasps.tiny import tiny_weights

SRC = Path(__file__).resolve().parents[2] / "src"


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def test_publish_refuses_a_folder_filled_meanwhile(tmp_path):
    target = tmp_path / "out"
    with pytest.raises(FolderTaken, match="another run"):
        with atomic_folder(target) as tmp:
            (tmp / "mine.txt").write_text("mine")
            target.mkdir()  # a concurrent run publishes first
            (target / "theirs.txt").write_text("theirs")
    assert [p.name for p in target.iterdir()] == ["theirs.txt"]
    assert leftovers(tmp_path) == []


def test_publish_with_overwrite_replaces_whole_folder(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with atomic_folder(target, overwrite=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert [p.name for p in target.iterdir()] == ["new.txt"]
    assert leftovers(tmp_path) == []


def test_failed_block_leaves_nothing(tmp_path):
    target = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with atomic_folder(target) as tmp:
            (tmp / "half.txt").write_text("half")
            raise RuntimeError("crash mid-write")
    with pytest.raises(InputError, match="No space left"):
        with atomic_path(tmp_path / "f.bin") as tmp:
            tmp.write_bytes(b"x")
            raise OSError(28, "No space left on device")
    assert list(tmp_path.iterdir()) == []


def test_savez_refuses_object_arrays(tmp_path):
    with pytest.raises(ValueError, match="pickled"):
        atomic_savez(tmp_path / "a.npz", {"x": np.array([{}], dtype=object)})
    assert list(tmp_path.iterdir()) == []


def test_generate_loses_the_race_with_one_line(tmp_path, monkeypatch):
    """In-process and deterministic: another run publishes the same --out while this one is
    writing (inside finalize, just before the rename)."""
    from tests.rundir.test_write import _grasp_set
    from regiongrasp_cli.rundir.write import write_run

    mesh = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.06, 0.05, 0.04)).export(mesh)
    grasps = _grasp_set(mesh)
    out = tmp_path / "run"

    def rival_publishes(folder):
        write_run(grasps.run_content(), out)

    with pytest.raises(InputError, match="written by another run meanwhile"):
        write_run(grasps.run_content(), out, finalize=rival_publishes)
    assert (out / "grasps.json").is_file() and len(json.loads((out / "grasps.json").read_text())["grasps"]) == 3
    assert leftovers(tmp_path) == []


def _generate(mesh, weights, out, seed):
    cmd = [sys.executable, "-m", "regiongrasp_cli", "generate", str(mesh), "--center", "0.03,0,0", "-n", "3",
           "--no-metrics", "--weights", str(weights), "--out", str(out), "--seed", str(seed)]
    env = {**os.environ, "PYTHONPATH": str(SRC), "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def _complete(out: Path) -> int:
    """The folder is one whole run: its seed (every file agrees on K = 3 grasps)."""
    doc = json.loads((out / "grasps.json").read_text())
    with np.load(out / "grasps.npz", allow_pickle=False) as z:
        assert z["vertices"].shape[0] == 3
    assert len(doc["grasps"]) == 3 and len(list((out / "hands").glob("*.obj"))) == 3
    assert {"object.obj", "region.ply", "scene.glb", "viewer.html"} <= {p.name for p in out.iterdir()}
    return int(doc["seed"])


def test_two_generate_processes_into_one_folder(tmp_path, capsys):
    """Both start together; each checks --out before its seconds of work, so both usually
    pass the check and race at the rename (else the later one stops at the check)."""
    mesh = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.06, 0.05, 0.04)).export(mesh)
    weights = tiny_weights(tmp_path / "tiny.safetensors")
    out = tmp_path / "same"
    procs = [_generate(mesh, weights, out, seed) for seed in (1, 2)]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    seed = _complete(out)
    assert leftovers(tmp_path) == []
    codes = [c for c, _ in results]
    assert sorted(codes) == [0, 2], results
    winner = codes.index(0)
    assert seed == (1, 2)[winner]
    # warnings (the tiny weights' draws fall short of the screen) may come first; one error line ends it
    loser_err = [l for l in results[1 - winner][1].splitlines() if l.strip() and not l.startswith("warning: ")]
    assert len(loser_err) == 1 and loser_err[0].startswith("error: "), loser_err
    assert "another run meanwhile" in loser_err[0] or "already exists" in loser_err[0], loser_err
    assert "Traceback" not in results[1 - winner][1]
    with capsys.disabled():
        print(f"\nloser: {loser_err[0]}")
