"""Bad run folders and options of the commands that read them (`metrics`, `view`, `render`):
one `error:` line, a non-zero exit, no traceback, nothing new on disk
(tests/reliability/bad_inputs.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.reliability.bad_inputs import (Boom, cases, ids, npz_bomb, npz_lying_header, run_arrays, run_case)

pytestmark = pytest.mark.filterwarnings("ignore")
MODULE = __name__.rpartition(".")[2]
BOMB_BYTES = 5 * 2**28  # 1.25 GiB of zeros in a member, past limits.MAX_NPZ_ARRAY_BYTES


def reader_args(env, run, command):
    """argv of `command` reading the run folder `run` (outputs under env.outs)."""
    if command == "metrics":
        (env.outs / "m").mkdir(exist_ok=True)
        return ["metrics", str(run), "--no-sim", "--out", str(env.outs / "m")]
    if command == "render":
        return ["render", str(run), "--out", str(env.outs / "sheet.png")]
    return ["view", str(run)]


def _run_with(env, key, value, command):
    run = env.copy_run()
    data = run_arrays(run)
    data[key] = data[key].copy()
    data[key].reshape(-1)[:5] = value
    np.savez(run / "grasps.npz", **data)
    return reader_args(env, run, command)


def nan_vertices_metrics(env):
    return _run_with(env, "vertices", np.nan, "metrics")


def inf_params_view(env):
    return _run_with(env, "transl", np.inf, "view")


def nan_params_render(env):
    return _run_with(env, "vertices", np.nan, "render")


def nan_object_points_metrics(env):
    return _run_with(env, "object_points", np.nan, "metrics")


def _pickled(key, command):
    """grasps.npz holding an object array (a pickle): np.load must not unpickle it."""
    def setup(env):
        run = env.copy_run()
        data = run_arrays(run)
        data[key] = np.array([Boom()], dtype=object)
        np.savez(run / "grasps.npz", **data)
        return reader_args(env, run, command)
    return setup


def truncated_npz_view(env):
    run = env.copy_run()
    raw = (run / "grasps.npz").read_bytes()
    (run / "grasps.npz").write_bytes(raw[: len(raw) // 2])
    return ["view", str(run)]


def broken_json_render(env):
    run = env.copy_run()
    (run / "grasps.json").write_text('{"format": "regiongrasp-generate/1", "grasps": [')
    return ["render", str(run), "--out", str(env.outs / "sheet.png")]


def _bomb(command):
    """A grasps.npz of 1.3 MB whose vertices inflate to 1.25 GiB."""
    def setup(env):
        run = env.copy_run()
        npz_bomb(run / "grasps.npz", run_arrays(run), "vertices", BOMB_BYTES)
        return reader_args(env, run, command)
    return setup


def _lying_header(command):
    """A grasps.npz whose vertices' .npy header declares 1e6 hands of 1609 vertices (19 GB)."""
    def setup(env):
        run = env.copy_run()
        npz_lying_header(run / "grasps.npz", run_arrays(run), "vertices", (10**6, 1609, 3))
        return reader_args(env, run, command)
    return setup


def _count_mismatch(command):
    """grasps.json lists one grasp more than grasps.npz holds (files of two runs)."""
    def setup(env):
        run = env.copy_run()
        doc = json.loads((run / "grasps.json").read_text())
        doc["grasps"].append(dict(doc["grasps"][-1], index=len(doc["grasps"])))
        (run / "grasps.json").write_text(json.dumps(doc))
        return reader_args(env, run, command)
    return setup


def metrics_not_a_run(env):
    (env.inputs / "notrun").mkdir()
    (env.inputs / "notrun" / "x.txt").write_text("hi")
    (env.outs / "m").mkdir()
    return ["metrics", str(env.inputs / "notrun"), "--out", str(env.outs / "m")]


def metrics_bad_workers(env):
    (env.outs / "m").mkdir()
    return ["metrics", str(env.copy_run()), "--workers", "0", "--out", str(env.outs / "m")]


def metrics_bad_gravity(env):
    (env.outs / "m").mkdir()
    return ["metrics", str(env.copy_run()), "--gravity-axis", "up", "--out", str(env.outs / "m")]


def render_bad_tile(env):
    return ["render", str(env.copy_run()), "--tile-px", "-3", "--out", str(env.outs / "s.png")]


def render_out_is_dir(env):
    (env.outs / "adir").mkdir()
    return ["render", str(env.copy_run()), "--out", str(env.outs / "adir")]


def _render_suffix(name):
    def setup(env):
        return ["render", str(env.copy_run()), "--out", str(env.outs / name)]
    return setup


def view_bad_port(env):
    return ["view", str(env.copy_run()), "--serve", "--port", "70000", "--serve-seconds", "0.1"]


LIMIT = r"would inflate to \d+ MiB; the limit is 1024 MiB"
COUNTS = r"grasps.json lists 3 grasps, grasps.npz holds 2"
CASES = cases(MODULE, [
    ("NaN hand vertices in grasps.npz", "metrics", nan_vertices_metrics),
    ("NaN object points in grasps.npz", "metrics", nan_object_points_metrics),
    ("inf transl in grasps.npz", "view", inf_params_view),
    ("NaN hand vertices in grasps.npz", "render", nan_params_render),
    ("grasps.npz with a pickled object array", "metrics", _pickled("vertices", "metrics")),
    ("grasps.npz with a pickled object array", "view", _pickled("object_points", "view")),
    ("truncated grasps.npz", "view", truncated_npz_view),
    ("truncated grasps.json", "render", broken_json_render),
    ("grasps.npz zip bomb (1.3 MB -> 1.25 GiB)", "metrics", _bomb("metrics"), LIMIT),
    ("grasps.npz zip bomb (1.3 MB -> 1.25 GiB)", "view", _bomb("view"), LIMIT),
    ("grasps.npz zip bomb (1.3 MB -> 1.25 GiB)", "render", _bomb("render"), LIMIT),
    ("grasps.npz .npy header declaring 19 GB", "metrics", _lying_header("metrics"), LIMIT),
    ("grasps.json lists more grasps than grasps.npz", "metrics", _count_mismatch("metrics"), COUNTS),
    ("grasps.json lists more grasps than grasps.npz", "view", _count_mismatch("view"), COUNTS),
    ("grasps.json lists more grasps than grasps.npz", "render", _count_mismatch("render"), COUNTS),
    ("folder that is not a run", "metrics", metrics_not_a_run),
    ("--workers 0", "metrics", metrics_bad_workers),
    ("--gravity-axis up", "metrics", metrics_bad_gravity),
    ("--tile-px -3", "render", render_bad_tile),
    ("--out is a folder", "render", render_out_is_dir),
    ("--out sheet.jpg (writes PNG only)", "render", _render_suffix("sheet.jpg"), r"writes a PNG image, not \.jpg"),
    ("--out without a suffix", "render", _render_suffix("sheet"), r"not a file without a suffix"),
    ("--port 70000", "view", view_bad_port),
])


@pytest.mark.parametrize("kind,command,setup,expect", CASES, ids=ids(CASES))
def test_bad_input_gives_one_line(kind, command, setup, expect, env, capsys):
    run_case(MODULE, kind, command, setup, expect, env, capsys)
