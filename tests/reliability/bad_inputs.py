"""The machinery of the bad-input tables (tests/reliability/test_bad_*.py): the environment
each case writes its bad files into, the shared fixtures' contents, and the check that a
case gives exactly one `error:` line, no traceback and nothing new on disk.

Each test module holds one theme's CASES: (kind, command, setup[, expect]). `setup(env)`
writes the bad files under env.inputs and returns the argv; the run's outputs would go under
env.outs. expect is "error" (the default: one error line), OK (accepted on purpose: a complete
run folder) or a regex the error line must match (the message names the problem).
tests/reliability/BAD_INPUTS.md lists what every row gave; regenerate it with
BAD_INPUTS_TABLE=tests/reliability/BAD_INPUTS.md python -m pytest tests/reliability -k bad_input
(conftest.py writes it at the end of the session).
"""

from __future__ import annotations

import errno
import os
import pickle
import re
import shutil
import struct
import subprocess
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.cli import main

OK = "ok"  # accepted on purpose: the run completes and its output is whole
GEN = ["generate", "--no-metrics", "-n", "2"]
RESULTS: dict[str, list[tuple[str, str, str]]] = {}  # module -> (kind, command, what it gave), in run order
ALL_CASES: dict[str, int] = {}  # module -> how many cases it has


@dataclass
class Env:
    inputs: Path
    outs: Path
    weights: Path  # tiny random CVAE weights (open hand)
    run: Path  # a complete generate output folder (2 grasps)
    train_run: Path  # a tiny training run with one checkpoint
    dataset: Path  # the tiny grasp dataset that run trained on
    tiny_toml: Path
    monkeypatch: pytest.MonkeyPatch
    cleanups: list

    def file(self, name: str, data: bytes | str) -> Path:
        path = self.inputs / name
        path.write_bytes(data.encode() if isinstance(data, str) else data)
        return path

    def copy_run(self, name: str = "run") -> Path:
        dst = self.inputs / name
        shutil.copytree(self.run, dst)
        return dst

    def copy_train_run(self) -> Path:
        dst = self.outs / "trainrun"
        shutil.copytree(self.train_run, dst)
        return dst


def box(extents=(0.06, 0.05, 0.04)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents)


def mesh_bytes(suffix: str) -> bytes:
    return box().export(file_type=suffix.lstrip("."))  # obj/off text (str) or bytes


def as_bytes(data) -> bytes:
    return data.encode() if isinstance(data, str) else data


def gen(env: Env, mesh: Path, *extra: str) -> list[str]:
    return [*GEN, str(mesh), "--center", "0.03,0,0", "--weights", str(env.weights), "--out", str(env.outs / "g"), *extra]


def gen_box(env: Env, *extra: str) -> list[str]:
    return gen(env, env.file("box.obj", mesh_bytes(".obj")), *extra)


def region(env: Env, mesh: Path, *extra: str) -> list[str]:
    return ["region", str(mesh), "--center", "0.03,0,0", "--out", str(env.outs / "r.ply"), *extra]


def with_weights(env: Env, path: Path) -> list[str]:
    args = gen_box(env)
    args[args.index("--weights") + 1] = str(path)
    return args


def train_args(env: Env, out: Path | None = None) -> list[str]:
    return ["train", "--dataset", str(env.dataset), "--out", str(out or env.outs / "t"), "--config", str(env.tiny_toml)]


class Boom:
    """Unpickling this runs a shell command that writes a marker file."""

    marker = "/tmp/regiongrasp-pwned"

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def evil_pickle() -> bytes:
    return pickle.dumps(Boom(), protocol=2)


def npy_bytes(array: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(array), allow_pickle=False)
    return buf.getvalue()


def write_zip(path: Path, members: list[tuple[str, bytes, int, int, int]]) -> Path:
    """A zip file of (name, stored data, method (0 stored, 8 deflated), crc, inflated size)
    members, written by hand so that a member may say what zipfile's writer never would."""
    local, central = b"", b""
    for name, data, method, crc, size in members:
        raw = name.encode()
        head = struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, method, 0, 0x21, crc, len(data), size, len(raw), 0)
        central += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, method, 0, 0x21, crc, len(data), size,
                               len(raw), 0, 0, 0, 0, 0, len(local)) + raw
        local += head + raw + data
    end = struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members), len(central), len(local), 0)
    path.write_bytes(local + central + end)
    return path


def deflate_bomb(head: bytes, zeros: int) -> tuple[bytes, int]:
    """A raw deflate stream of `head` then `zeros` zero bytes, built from one 16 MiB block
    repeated (each block ends in a full flush, so copies decode alike): about 1 KiB per
    16 MiB. Returns (stream, inflated size)."""
    chunk = 1 << 24

    def flushed(data: bytes) -> bytes:
        c = zlib.compressobj(9, zlib.DEFLATED, -15)
        return c.compress(data) + c.flush(zlib.Z_FULL_FLUSH)

    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    end = c.compress(b"") + c.flush()
    copies = -(-zeros // chunk)
    return flushed(head) + flushed(bytes(chunk)) * copies + end, len(head) + copies * chunk


def npy_header(shape: tuple[int, ...], descr: str = "<f4") -> bytes:
    """The .npy magic and header of an array of `shape`, without its data."""
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": tuple(shape)})
    return buf.getvalue()


def _stored(arrays: dict[str, np.ndarray], leave_out: str) -> list[tuple[str, bytes, int, int, int]]:
    members = []
    for k, v in arrays.items():
        if k != leave_out:
            data = npy_bytes(v)
            members.append((f"{k}.npy", data, 0, zlib.crc32(data), len(data)))
    return members


def npz_bomb(path: Path, arrays: dict[str, np.ndarray], key: str, inflated: int) -> Path:
    """The run's npz with `key` replaced by a member that really inflates to about `inflated`
    bytes (an .npy header of that many float32 zeros, then the zeros) from a file of a few KiB."""
    count = inflated // 4
    stream, size = deflate_bomb(npy_header((count,)), count * 4)
    return write_zip(path, _stored(arrays, key) + [(f"{key}.npy", stream, 8, 0, size)])  # no CRC: never read that far


def npz_lying_header(path: Path, arrays: dict[str, np.ndarray], key: str, shape: tuple[int, ...]) -> Path:
    """The run's npz whose `key` member declares `shape` float32 in its .npy header but holds
    16 bytes: np.load would allocate the declared shape before reading."""
    data = npy_header(shape) + bytes(16)
    return write_zip(path, _stored(arrays, key) + [(f"{key}.npy", data, 0, zlib.crc32(data), len(data))])


def run_arrays(run: Path) -> dict[str, np.ndarray]:
    with np.load(run / "grasps.npz", allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def small_fs(env: Env, size: str, read_only: bool = False) -> Path:
    """A real tiny filesystem under env.outs: a tmpfs of `size` when we may mount (root),
    else (read_only only) a folder without write permission; skip when neither works."""
    where = env.outs / "fs"
    where.mkdir()
    if os.geteuid() == 0 and shutil.which("mount"):
        opts = f"size={size}" + (",ro" if read_only else "")
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(where)], capture_output=True)
        if done.returncode == 0:
            env.cleanups.append(lambda: subprocess.run(["umount", "-l", str(where)], check=False))
            return where
    if read_only and os.geteuid() != 0:
        where.chmod(0o555)
        env.cleanups.append(lambda: where.chmod(0o755))
        return where
    pytest.skip("cannot make a small or read-only filesystem here (needs root for mount)")


def enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def run_cli(argv: list[str], expect_ok: bool = False) -> int:
    try:
        main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    else:
        code = 0
    if expect_ok:
        assert code == 0, argv
    return code


def snapshot(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_size for p in sorted(root.rglob("*")) if p.is_file()}


def check_one_line(code: int, err: str, out_before, out_after, kind: str) -> str:
    lines = [l for l in err.splitlines() if l.strip() and not l.startswith("warning:")]
    assert code != 0, f"{kind}: exit 0"
    assert "Traceback" not in err, f"{kind}: traceback\n{err}"
    assert len(lines) == 1 and lines[0].startswith("error: "), f"{kind}: stderr was\n{err}"
    assert "internal error" not in lines[0], f"{kind}: {lines[0]}"
    assert out_after == out_before, f"{kind}: output changed: {set(out_after) ^ set(out_before)}"
    return lines[0]


def cases(module: str, rows: list[tuple]) -> list[tuple]:
    """A module's rows as (kind, command, setup, expect), registered for the table."""
    rows = [r if len(r) == 4 else (*r, "error") for r in rows]
    ALL_CASES[module] = len(rows)
    return rows


def ids(rows: list[tuple]) -> list[str]:
    return [f"{c}:{k}" for k, c, _, _ in rows]


def run_case(module: str, kind: str, command: str, setup, expect: str, env: Env, capsys) -> None:
    """Run one row and check what it gave (see the module doc); record it for the table."""
    record = RESULTS.setdefault(module, [])
    try:
        argv = setup(env)
    except pytest.skip.Exception as exc:
        record.append((kind, command, f"skipped: {exc}"))
        raise
    assert argv[0] == command
    Path(Boom.marker).unlink(missing_ok=True)
    before = snapshot(env.outs)
    capsys.readouterr()
    code = run_cli(argv)
    err = capsys.readouterr().err
    assert not Path(Boom.marker).exists(), f"{kind}: the pickle ran code"
    if expect == OK:
        assert code == 0 and "Traceback" not in err, err
        assert "error:" not in err, err
        folder = Path(argv[argv.index("--out") + 1])
        assert {"grasps.json", "grasps.npz", "report.json", "viewer.html"} <= {p.name for p in folder.iterdir()}
        assert not [p for p in env.outs.iterdir() if p.name.startswith(".")], "a temporary folder was left"
        warned = [l[9:] for l in err.splitlines() if l.startswith("warning: ")]
        record.append((kind, command, "exit 0, complete folder" + (f"; warns `{warned[0][:90]}`" if warned else "")))
        return
    line = check_one_line(code, err, before, snapshot(env.outs), kind)
    if expect != "error":
        assert re.search(expect, line), f"{kind}: {line!r} does not match {expect!r}"
    short = line[7:].replace(str(env.inputs.parent) + "/", "")
    record.append((kind, command, f"exit {code}: `{short[:200]}`"))


def table() -> str | None:
    """BAD_INPUTS.md's text once every registered row has run (else None: a partial run)."""
    if not ALL_CASES or any(len(RESULTS.get(m, [])) < n for m, n in ALL_CASES.items()):
        return None
    rows = ["# Bad inputs tried, and what each gave", "",
            "Written by `BAD_INPUTS_TABLE=tests/reliability/BAD_INPUTS.md python -m pytest tests/reliability "
            "-k bad_input`. Every error row also checks: exactly one `error:` line on stderr, no traceback, "
            "nothing new under the output folder. Million-face meshes: tests/benchmarks/bench_bounds.py; "
            "meshes far from their origin: tests/reliability/test_far_meshes.py.", ""]
    for module in sorted(RESULTS):
        rows += [f"## {module.removeprefix('test_bad_').replace('_', ' ')}", "",
                 "| kind | command | what it gave |", "|---|---|---|"]
        rows += [f"| {k} | {c} | {g.replace('|', '/')} |" for k, c, g in RESULTS[module]]
        rows.append("")
    return "\n".join(rows)


def build_shared(root: Path) -> dict:
    """Built once a session: tiny weights, a generate run, a tiny dataset and a training
    checkpoint (trained with the tiny hand of tests/train, `tiny_hand_spec`)."""
    from regiongrasp_cli.configs import to_toml
    from regiongrasp_cli.train import handspec
    from regiongrasp_cli.train.config import load_config
    from tests.grasps.tiny import tiny_weights
    from tests.train.conftest import make_dataset, tiny_overrides

    saved_cache = os.environ.get("REGIONGRASP_CACHE")
    os.environ["REGIONGRASP_CACHE"] = str(root / "cache")  # keep caches out of the user's folder
    original = handspec.load_hand_spec
    handspec.load_hand_spec = tiny_hand_spec
    try:
        weights = tiny_weights(root / "tiny.safetensors")
        mesh = root / "box.obj"
        box().export(mesh)
        run = root / "run"
        run_cli(["generate", str(mesh), "--center", "0.03,0,0", "-n", "2", "--no-metrics", "--weights", str(weights),
                 "--out", str(run)], expect_ok=True)
        dataset = make_dataset(root / "dataset")
        tiny_toml = root / "tiny.toml"
        tiny_toml.write_text(to_toml(load_config("cpu", tiny_overrides())))
        run_cli(["train", "--dataset", str(dataset), "--out", str(root / "trainrun"), "--config", str(tiny_toml),
                 "--max-steps", "2", "--set", "train.checkpoint_every=2"], expect_ok=True)
    finally:
        handspec.load_hand_spec = original
        if saved_cache is None:
            os.environ.pop("REGIONGRASP_CACHE", None)
        else:
            os.environ["REGIONGRASP_CACHE"] = saved_cache
    return dict(weights=weights, run=run, train_run=root / "trainrun", dataset=dataset, tiny_toml=tiny_toml)


_SPEC: list = []


def tiny_hand_spec(name, num_points, mano_model=None):
    """The hand spec the shared training run used (the cases that resume it need it too)."""
    from regiongrasp_cli.train.handspec import make_hand_spec
    from tests.train.conftest import TinyHand

    if not _SPEC:
        _SPEC.append(make_hand_spec(TinyHand(), "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48))
    return _SPEC[0]
