"""Bad options, object ids, output names, cache settings and disks (`objects`, `synth`,
`generate`, `region`, `info`): one `error:` line, a non-zero exit, no traceback, nothing new
on disk (tests/reliability/bad_inputs.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.reliability.bad_inputs import (cases, enospc, gen_box, ids, mesh_bytes, region, run_case, small_fs)

pytestmark = pytest.mark.filterwarnings("ignore")
MODULE = __name__.rpartition(".")[2]


def _objects_export(object_id):
    def setup(env):
        return ["objects", "export", object_id, str(env.outs / "o.obj")]
    return setup


def objects_bad_split(env):
    return ["objects", "list", "--split", "training"]


def synth_bad_shard(env):
    return ["synth", "--out", str(env.outs / "s"), "--shard", "3/2", "-k", "1", "-m", "1"]


def synth_bad_split(env):
    return ["synth", "--out", str(env.outs / "s"), "--split", "nope", "-k", "1", "-m", "1"]


def _cache_is_a_file(variable, command):
    """The cache variable names a file (REGIONGRASP_CACHE unset for XDG_CACHE_HOME)."""
    def setup(env):
        target = env.file("cachefile", "not a folder")
        if variable != "REGIONGRASP_CACHE":
            env.monkeypatch.delenv("REGIONGRASP_CACHE", raising=False)
        env.monkeypatch.setenv(variable, str(target))
        if command == "objects":
            return ["objects", "cache", "--id", "mug-0001"]
        if command == "synth":
            return ["synth", "--out", str(env.outs / "s"), "-k", "1", "-m", "1", "--steps", "1"]
        return [a for a in gen_box(env) if a != "--no-metrics"] + ["--metrics", "full", "--no-simulate"]
    return setup


def gen_bad_int(env):
    args = gen_box(env)
    args[args.index("-n") + 1] = "many"
    return args


def gen_negative_n(env):
    args = gen_box(env)
    args[args.index("-n") + 1] = "-4"
    return args


def gen_bad_units(env):
    return gen_box(env, "--units", "inch")


def gen_bad_device(env):
    return gen_box(env, "--device", "tpu")


def region_bad_num_points(env):
    return region(env, env.file("box.obj", mesh_bytes(".obj")), "--num-points", "0")


def _gen_option(*extra):
    def setup(env):
        return gen_box(env, *extra)
    return setup


def region_huge_num_points(env):
    return region(env, env.file("box.obj", mesh_bytes(".obj")), "--num-points", "1000000000")


def region_negative_seed(env):
    return region(env, env.file("box.obj", mesh_bytes(".obj")), "--seed", "-1")


def benchmark_negative_seed(env):
    return ["metrics", "--benchmark", "val", "--seed", "-1", "--out", str(env.outs / "bench")]


def _region_out(name):
    def setup(env):
        args = region(env, env.file("box.obj", mesh_bytes(".obj")))
        args[args.index("--out") + 1] = str(env.outs / name)
        return args
    return setup


def gen_out_is_file(env):
    (env.outs / "g").write_text("i am a file")
    return gen_box(env)


def info_extra_arg(env):
    return ["info", "--bogus"]


def gen_full_disk(env):
    fs = small_fs(env, "192k")
    args = gen_box(env)
    args[args.index("--out") + 1] = str(fs / "g")
    return args


def region_full_disk(env):
    fs = small_fs(env, "8k")
    (fs / "filler").write_bytes(b"x" * 4096)  # leave less room than the PLY needs
    args = region(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--out") + 1] = str(fs / "r.ply")
    return args


def gen_read_only(env):
    fs = small_fs(env, "64k", read_only=True)
    args = gen_box(env)
    args[args.index("--out") + 1] = str(fs / "g")
    return args


def region_read_only(env):
    fs = small_fs(env, "64k", read_only=True)
    args = region(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--out") + 1] = str(fs / "r.ply")
    return args


def gen_enospc_in_process(env):
    """The disk fills while grasps.npz is written (the last big file before the rename)."""
    import regiongrasp_cli.rundir.write as write

    env.monkeypatch.setattr(write.np, "savez_compressed", enospc)
    return gen_box(env)


def render_enospc_in_process(env):
    import regiongrasp_cli.outputs as outputs

    env.monkeypatch.setattr(outputs.os, "fsync", enospc)
    return ["render", str(env.copy_run()), "--out", str(env.outs / "sheet.png")]


CACHE = r"^error: {}=\S+cachefile: is a file, not a folder"
CASES = cases(MODULE, [
    ("unknown object id", "objects", _objects_export("teapot-0001")),
    ("object number past 2^32 - 1", "objects", _objects_export("mug-99999999999999999999"), r"the number must be 0\.\.4294967295"),
    ("object number of non-ASCII digits", "objects", _objects_export("mug-²"), r"expected <family>-<number>"),
    ("pose number past 2^32 - 1", "objects", _objects_export("mug-0001@p99999999999"), r"the pose number must be 0\.\."),
    ("unknown --split", "objects", objects_bad_split),
    ("REGIONGRASP_CACHE is a file", "objects", _cache_is_a_file("REGIONGRASP_CACHE", "objects"), CACHE.format("REGIONGRASP_CACHE")),
    ("REGIONGRASP_CACHE is a file, with metrics", "generate", _cache_is_a_file("REGIONGRASP_CACHE", "generate"), CACHE.format("REGIONGRASP_CACHE")),
    ("REGIONGRASP_CACHE is a file", "synth", _cache_is_a_file("REGIONGRASP_CACHE", "synth"), CACHE.format("REGIONGRASP_CACHE")),
    ("XDG_CACHE_HOME is a file", "objects", _cache_is_a_file("XDG_CACHE_HOME", "objects"), r"XDG_CACHE_HOME=\S+cachefile: cannot hold a folder"),
    ("--shard 3/2", "synth", synth_bad_shard),
    ("unknown synth --split", "synth", synth_bad_split),
    ("-n many (not an int)", "generate", gen_bad_int),
    ("-n -4", "generate", gen_negative_n),
    ("--units inch", "generate", gen_bad_units),
    ("--device tpu", "generate", gen_bad_device),
    ("--num-points 0", "region", region_bad_num_points),
    ("--num-points 1e9", "region", region_huge_num_points, r"--num-points must be 1\.\.100000"),
    ("--threads 100000", "generate", _gen_option("--threads", "100000"), r"--threads must be 1\.\.256"),
    ("--seed 2**70", "generate", _gen_option("--seed", str(2**70)), r"--seed must be 0\.\.4294967295"),
    ("-n 2000000000", "generate", _gen_option("-n", "2000000000"), r"-n/--num-grasps must be 1\.\.10000"),
    ("--seed -1", "region", region_negative_seed, r"--seed must be 0\.\.4294967295"),
    ("--benchmark --seed -1", "metrics", benchmark_negative_seed, r"--seed must be 0\.\.4294967295"),
    ("--out r.obj (writes PLY only)", "region", _region_out("r.obj"), r"writes a PLY point cloud, not \.obj; give a \.ply"),
    ("--out is an existing file", "generate", gen_out_is_file),
    ("unknown option", "info", info_extra_arg),
    ("full disk (192 KiB tmpfs)", "generate", gen_full_disk),
    ("full disk (8 KiB tmpfs)", "region", region_full_disk),
    ("read-only output folder", "generate", gen_read_only),
    ("read-only output folder", "region", region_read_only),
    ("ENOSPC while writing grasps.npz", "generate", gen_enospc_in_process),
    ("ENOSPC while writing the PNG", "render", render_enospc_in_process),
])


@pytest.mark.parametrize("kind,command,setup,expect", CASES, ids=ids(CASES))
def test_bad_input_gives_one_line(kind, command, setup, expect, env, capsys):
    run_case(MODULE, kind, command, setup, expect, env, capsys)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_stdout_on_a_full_device_is_one_line_exit_2():
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "regiongrasp_cli", "info", "--json"], stdout=full,
                              stderr=subprocess.PIPE, text=True)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == ["error: cannot write the output: No space left on device"]
