"""Bad input to every command: one `error:` line on stderr, a non-zero exit, no traceback,
nothing new (or half written) on disk.

Each row of CASES is one kind of bad input: (kind, command, setup). `setup(env)` writes the
bad files under env.inputs and returns the argv; the run's outputs would go under env.outs.
The table in tests/reliability/BAD_INPUTS.md lists what each row gives (regenerate it with
BAD_INPUTS_TABLE=tests/reliability/BAD_INPUTS.md python -m pytest tests/reliability/test_bad_inputs.py).
The million-face meshes are in tests/benchmarks/bench_bounds.py (too slow for a unit test).
"""

from __future__ import annotations

import errno
import json
import os
import pickle
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.cli import main
from tests.grasps.tiny import tiny_weights

pytestmark = pytest.mark.filterwarnings("ignore")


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


def corrupt(suffix: str) -> bytes:
    """Plausible first bytes of the format followed by junk."""
    good = as_bytes(mesh_bytes(suffix))
    rng = np.random.default_rng(0)
    return good[:16] + rng.integers(0, 256, 400, dtype=np.uint8).tobytes()


def truncated(suffix: str) -> bytes:
    good = as_bytes(mesh_bytes(suffix))
    return good[: int(len(good) * 0.6)]


GEN = ["generate", "--no-metrics", "-n", "2"]


def gen(env: Env, mesh: Path, *extra: str) -> list[str]:
    return [*GEN, str(mesh), "--center", "0.03,0,0", "--weights", str(env.weights), "--out", str(env.outs / "g"), *extra]


def region(env: Env, mesh: Path, *extra: str) -> list[str]:
    return ["region", str(mesh), "--center", "0.03,0,0", "--out", str(env.outs / "r.ply"), *extra]


# --- setups --------------------------------------------------------------------------------

def _corrupt(cmd, suffix):
    def setup(env):
        path = env.file(f"bad{suffix}", corrupt(suffix))
        return gen(env, path) if cmd == "generate" else region(env, path)
    return setup


def _truncated(cmd, suffix):
    def setup(env):
        path = env.file(f"cut{suffix}", truncated(suffix))
        return gen(env, path) if cmd == "generate" else region(env, path)
    return setup


def zero_area(env):
    v = np.array([[0, 0, 0], [0.05, 0, 0], [0.1, 0, 0], [0.02, 0, 0]], float)
    mesh = trimesh.Trimesh(v, [[0, 1, 2], [1, 2, 3], [0, 2, 3]], process=False)
    return region(env, env.file("flat.obj", mesh.export(file_type="obj")))


def non_manifold(env):
    """Two boxes sharing one edge, plus a fin: edges with 3+ faces. Not closed either:
    metrics need a solid, so generate with metrics must refuse it (or repair it)."""
    a = box()
    b = box()
    b.apply_translation((0.06, 0.05, 0))
    fin = trimesh.Trimesh([[0, 0, 0.02], [0.03, 0, 0.05], [0, 0.025, 0.02]], [[0, 1, 2]])
    mesh = trimesh.util.concatenate([a, b, fin])
    return [a for a in gen(env, env.file("nonmanifold.obj", mesh.export(file_type="obj"))) if a != "--no-metrics"] + ["--metrics", "full", "--no-simulate"]


def far_center(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    args = gen(env, path)
    args[args.index("--center") + 1] = "5,5,5"
    return args


def point_index_out_of_range(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    args = gen(env, path)
    i = args.index("--center")
    args[i:i + 2] = ["--point-index", "999999"]
    return args


def bad_center_text(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    args = region(env, path)
    args[args.index("--center") + 1] = "1,nan,2"
    return args


def bad_centers_csv(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    csv = env.file("centres.csv", "x,y,z\n0.01,0.02\nfoo,bar,baz\n")
    args = gen(env, path)
    i = args.index("--center")
    args[i:i + 2] = ["--centers-csv", str(csv)]
    return args


def missing_mesh_in_list(env):
    lst = env.file("meshes.txt", "nothere.obj\n")
    args = gen(env, Path("x"))
    args.remove("x")
    return args + ["--mesh-list", str(lst)]


def _run_with(env, key, value, command):
    run = env.copy_run()
    path = run / "grasps.npz"
    with np.load(path, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    data[key] = data[key].copy()
    data[key].reshape(-1)[:5] = value
    np.savez(path, **data)
    (env.outs / "m").mkdir()
    extra = {"metrics": ["--no-sim", "--out", str(env.outs / "m")],
             "render": ["--out", str(env.outs / "sheet.png")],
             "view": []}[command]
    return [command, str(run), *extra]


def nan_vertices_metrics(env):
    return _run_with(env, "vertices", np.nan, "metrics")


def inf_params_view(env):
    return _run_with(env, "transl", np.inf, "view")


def nan_params_render(env):
    return _run_with(env, "vertices", np.nan, "render")


def nan_object_points_metrics(env):
    return _run_with(env, "object_points", np.nan, "metrics")


def pickled_npz_metrics(env):
    """grasps.npz holding an object array (a pickle): np.load must not unpickle it."""
    run = env.copy_run()
    with np.load(run / "grasps.npz", allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    data["vertices"] = np.array([Boom()], dtype=object)
    np.savez(run / "grasps.npz", **data)
    (env.outs / "m").mkdir()
    return ["metrics", str(run), "--no-sim", "--out", str(env.outs / "m")]


def pickled_npz_view(env):
    run = env.copy_run()
    with np.load(run / "grasps.npz", allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    data["object_points"] = np.array([Boom()], dtype=object)
    np.savez(run / "grasps.npz", **data)
    return ["view", str(run)]


def truncated_npz_view(env):
    run = env.copy_run()
    raw = (run / "grasps.npz").read_bytes()
    (run / "grasps.npz").write_bytes(raw[: len(raw) // 2])
    return ["view", str(run)]


def broken_json_render(env):
    run = env.copy_run()
    (run / "grasps.json").write_text('{"format": "regiongrasp-generate/1", "grasps": [')
    return ["render", str(run), "--out", str(env.outs / "sheet.png")]


class Boom:
    """Unpickling this runs a shell command that writes a marker file."""

    marker = "/tmp/regiongrasp-pwned"

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def evil_pickle() -> bytes:
    return pickle.dumps(Boom(), protocol=2)


def pickle_weights_pt(env):
    path = env.file("weights.pt", evil_pickle())
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--weights") + 1] = str(path)
    return args


def truncated_weights(env):
    raw = env.weights.read_bytes()
    path = env.file("cut.safetensors", raw[: len(raw) // 2])
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--weights") + 1] = str(path)
    return args


def weights_other_hand(env):
    from safetensors import safe_open
    from safetensors.torch import save_file

    with safe_open(str(env.weights), framework="pt") as f:
        meta = dict(f.metadata())
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    meta["hand_id"] = "mano-0123abcd"
    path = env.inputs / "mano.safetensors"
    save_file(tensors, str(path), metadata=meta)
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--weights") + 1] = str(path)
    return args


def weights_not_a_model(env):
    from safetensors.torch import save_file
    import torch

    path = env.inputs / "other.safetensors"
    save_file({"w": torch.zeros(3)}, str(path), metadata={"holds": "PointMAE"})
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--weights") + 1] = str(path)
    return args


def malicious_mano(env):
    path = env.file("MANO_RIGHT.pkl", evil_pickle())
    return ["hand", "--hand", "mano", "--mano-model", str(path)]


def truncated_mano(env):
    path = env.file("MANO_RIGHT.pkl", pickle.dumps({"v_template": np.zeros((778, 3))}, protocol=2)[:40])
    return ["hand", "--hand", "mano", "--mano-model", str(path)]


def hand_params_bad_json(env):
    path = env.file("params.json", '{"hand_pose": [1, 2, "x"]}')
    return ["hand", "--export", str(env.outs / "h.obj"), "--params", str(path)]


def hand_params_nan(env):
    path = env.file("params.json", json.dumps({"global_orient": [0, 0, 0], "hand_pose": [0] * 44 + ["NaN"]}).replace('"NaN"', "NaN"))
    return ["hand", "--export", str(env.outs / "h.obj"), "--params", str(path)]


def hand_bad_pose(env):
    return ["hand", "--export", str(env.outs / "h.obj"), "--pose", "wave"]


def objects_bad_id(env):
    return ["objects", "export", "teapot-0001", str(env.outs / "o.obj")]


def objects_bad_split(env):
    return ["objects", "list", "--split", "training"]


def synth_bad_shard(env):
    return ["synth", "--out", str(env.outs / "s"), "--shard", "3/2", "-k", "1", "-m", "1"]


def synth_bad_split(env):
    return ["synth", "--out", str(env.outs / "s"), "--split", "nope", "-k", "1", "-m", "1"]


def train_args(env, out=None):
    return ["train", "--dataset", str(env.dataset), "--out", str(out or env.outs / "t"), "--config", str(env.tiny_toml)]


def train_unknown_key(env):
    return train_args(env) + ["--set", "train.epochz=3"]


def train_bad_type(env):
    return train_args(env) + ["--set", "optim.lr=fast"]


def config_file_unknown_key(env):
    path = env.file("bad.toml", env.tiny_toml.read_text() + "\n[extra]\nfoo = 1\n")
    args = train_args(env)
    args[args.index("--config") + 1] = str(path)
    return args


def config_file_broken_toml(env):
    path = env.file("broken.toml", "[train\nepochs = = 3\n")
    args = train_args(env)
    args[args.index("--config") + 1] = str(path)
    return args


def _ckpt(run: Path) -> Path:
    return run / "checkpoints" / (run / "checkpoints" / "latest").read_text().strip()


def resume_other_config(env):
    """A checkpoint whose weights come from a differently sized model."""
    from safetensors import safe_open
    from safetensors.torch import save_file

    run = env.copy_train_run()
    path = _ckpt(run) / "weights.safetensors"
    with safe_open(str(path), framework="pt") as f:
        meta = dict(f.metadata())
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    name = next(k for k, v in tensors.items() if v.ndim == 2)
    tensors[name] = tensors[name][:, :-1].contiguous()
    save_file(tensors, str(path), metadata=meta)
    return train_args(env, run) + ["--resume"]


def resume_other_data(env):
    """A checkpoint that says it was trained on another dataset."""
    run = env.copy_train_run()
    import torch

    state_path = _ckpt(run) / "trainer.pt"
    state = torch.load(state_path, weights_only=True)
    state["dataset_hash"] = "0" * 16  # the checkpoint says it was trained on other data
    torch.save(state, state_path)
    return train_args(env, run) + ["--resume"]


def resume_truncated_trainer(env):
    run = env.copy_train_run()
    path = _ckpt(run) / "trainer.pt"
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 3])
    return train_args(env, run) + ["--resume"]


def resume_truncated_weights(env):
    run = env.copy_train_run()
    path = _ckpt(run) / "weights.safetensors"
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 3])
    return train_args(env, run) + ["--resume"]


def resume_malicious_trainer(env):
    run = env.copy_train_run()
    (_ckpt(run) / "trainer.pt").write_bytes(evil_pickle())
    return train_args(env, run) + ["--resume"]


def train_init_pickle(env):
    path = env.file("o_enc.pt", evil_pickle())
    return train_args(env) + ["--set", f"train.o_enc_init={path}"]


def pretrain_empty(env):
    (env.inputs / "empty").mkdir()
    return ["pretrain", "--objects", str(env.inputs / "empty"), "--out", str(env.outs / "p"), "--config", str(env.tiny_toml)]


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


def view_bad_port(env):
    return ["view", str(env.copy_run()), "--serve", "--port", "70000", "--serve-seconds", "0.1"]


def gen_bad_int(env):
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("-n") + 1] = "many"
    return args


def gen_negative_n(env):
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("-n") + 1] = "-4"
    return args


def gen_bad_units(env):
    return gen(env, env.file("box.obj", mesh_bytes(".obj")), "--units", "inch")


def gen_bad_device(env):
    return gen(env, env.file("box.obj", mesh_bytes(".obj")), "--device", "tpu")


def region_bad_num_points(env):
    return region(env, env.file("box.obj", mesh_bytes(".obj")), "--num-points", "0")


def gen_out_is_file(env):
    target = env.outs / "g"
    target.write_text("i am a file")
    return gen(env, env.file("box.obj", mesh_bytes(".obj")))


def info_extra_arg(env):
    return ["info", "--bogus"]


def unsupported_format(env):
    return region(env, env.file("box.3ds", b"\x4d\x4d\x00\x00"))


def nan_vertices_mesh(env):
    return region(env, env.file("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"))


def empty_mesh(env):
    return region(env, env.file("empty.obj", b""))


def face_index_out_of_range(env):
    return region(env, env.file("faces.off", "OFF\n3 1 0\n0 0 0\n0.05 0 0\n0 0.05 0\n3 0 1 7\n"))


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


def gen_full_disk(env):
    fs = small_fs(env, "192k")
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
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
    args = gen(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--out") + 1] = str(fs / "g")
    return args


def region_read_only(env):
    fs = small_fs(env, "64k", read_only=True)
    args = region(env, env.file("box.obj", mesh_bytes(".obj")))
    args[args.index("--out") + 1] = str(fs / "r.ply")
    return args


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def gen_enospc_in_process(env):
    """The disk fills while grasps.npz is written (the last big file before the rename)."""
    import regiongrasp_cli.rundir.write as write

    env.monkeypatch.setattr(write.np, "savez_compressed", _enospc)
    return gen(env, env.file("box.obj", mesh_bytes(".obj")))


def render_enospc_in_process(env):
    import regiongrasp_cli.outputs as outputs

    env.monkeypatch.setattr(outputs.os, "fsync", _enospc)
    return ["render", str(env.copy_run()), "--out", str(env.outs / "sheet.png")]


# (kind, command, setup); the kind is the row's name in the table.
OK = "ok"  # accepted on purpose: the run completes and its output is whole
CASES: list[tuple] = [
    *[(f"corrupt {s[1:].upper()}", "generate" if i % 2 else "region", _corrupt("generate" if i % 2 else "region", s))
      for i, s in enumerate((".obj", ".ply", ".stl", ".off", ".glb"))],
    *[(f"truncated {s[1:].upper()}", "region" if i % 2 else "generate", _truncated("region" if i % 2 else "generate", s))
      for i, s in enumerate((".obj", ".ply", ".stl", ".off", ".glb"))],
    ("empty mesh file", "region", empty_mesh),
    ("unsupported format (.3ds)", "region", unsupported_format),
    ("NaN vertex in mesh", "region", nan_vertices_mesh),
    ("face indexes a missing vertex", "region", face_index_out_of_range),
    ("zero-area mesh", "region", zero_area),
    ("non-manifold open mesh, with metrics", "generate", non_manifold, OK),
    ("--center 5 m off the surface", "generate", far_center),
    ("--point-index out of range", "generate", point_index_out_of_range),
    ("--center with NaN", "region", bad_center_text),
    ("malformed --centers-csv", "generate", bad_centers_csv),
    ("--mesh-list names a missing file", "generate", missing_mesh_in_list),
    ("NaN hand vertices in grasps.npz", "metrics", nan_vertices_metrics),
    ("NaN object points in grasps.npz", "metrics", nan_object_points_metrics),
    ("inf transl in grasps.npz", "view", inf_params_view),
    ("NaN hand vertices in grasps.npz", "render", nan_params_render),
    ("grasps.npz with a pickled object array", "metrics", pickled_npz_metrics),
    ("grasps.npz with a pickled object array", "view", pickled_npz_view),
    ("truncated grasps.npz", "view", truncated_npz_view),
    ("truncated grasps.json", "render", broken_json_render),
    ("--weights is a malicious .pt pickle", "generate", pickle_weights_pt),
    ("truncated safetensors --weights", "generate", truncated_weights),
    ("--weights trained for another hand", "generate", weights_other_hand),
    ("--weights of another model kind", "generate", weights_not_a_model),
    ("malicious MANO pickle", "hand", malicious_mano),
    ("truncated MANO pickle", "hand", truncated_mano),
    ("--params JSON with a string in hand_pose", "hand", hand_params_bad_json),
    ("--params JSON with NaN", "hand", hand_params_nan),
    ("unknown --pose", "hand", hand_bad_pose),
    ("unknown object id", "objects", objects_bad_id),
    ("unknown --split", "objects", objects_bad_split),
    ("--shard 3/2", "synth", synth_bad_shard),
    ("unknown synth --split", "synth", synth_bad_split),
    ("unknown --set key", "train", train_unknown_key),
    ("--set value of the wrong type", "train", train_bad_type),
    ("config file with an unknown section", "train", config_file_unknown_key),
    ("config file that is not TOML", "train", config_file_broken_toml),
    ("--resume: checkpoint from another config", "train", resume_other_config),
    ("--resume: checkpoint from other data", "train", resume_other_data),
    ("--resume: truncated trainer.pt", "train", resume_truncated_trainer),
    ("--resume: truncated weights.safetensors", "train", resume_truncated_weights),
    ("--resume: malicious trainer.pt", "train", resume_malicious_trainer),
    ("train.o_enc_init is a malicious pickle", "train", train_init_pickle),
    ("--objects folder without meshes", "pretrain", pretrain_empty),
    ("folder that is not a run", "metrics", metrics_not_a_run),
    ("--workers 0", "metrics", metrics_bad_workers),
    ("--gravity-axis up", "metrics", metrics_bad_gravity),
    ("--tile-px -3", "render", render_bad_tile),
    ("--out is a folder", "render", render_out_is_dir),
    ("--port 70000", "view", view_bad_port),
    ("-n many (not an int)", "generate", gen_bad_int),
    ("-n -4", "generate", gen_negative_n),
    ("--units inch", "generate", gen_bad_units),
    ("--device tpu", "generate", gen_bad_device),
    ("--num-points 0", "region", region_bad_num_points),
    ("--out is an existing file", "generate", gen_out_is_file),
    ("unknown option", "info", info_extra_arg),
    ("full disk (192 KiB tmpfs)", "generate", gen_full_disk),
    ("full disk (8 KiB tmpfs)", "region", region_full_disk),
    ("read-only output folder", "generate", gen_read_only),
    ("read-only output folder", "region", region_read_only),
    ("ENOSPC while writing grasps.npz", "generate", gen_enospc_in_process),
    ("ENOSPC while writing the PNG", "render", render_enospc_in_process),
]


# --- fixtures ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """Built once: tiny weights, a generate run, a tiny dataset and a training checkpoint."""
    from tests.train.conftest import make_dataset, tiny_overrides
    from regiongrasp_cli.configs import to_toml
    from regiongrasp_cli.train.config import load_config
    from regiongrasp_cli.train import handspec
    from tests.train.conftest import TinyHand
    from regiongrasp_cli.train.handspec import make_hand_spec

    root = tmp_path_factory.mktemp("shared")
    saved_cache = os.environ.get("REGIONGRASP_CACHE")
    os.environ["REGIONGRASP_CACHE"] = str(root / "cache")  # keep caches out of the user's folder
    weights = tiny_weights(root / "tiny.safetensors")
    mesh = root / "box.obj"
    box().export(mesh)
    run = root / "run"
    _run(["generate", str(mesh), "--center", "0.03,0,0", "-n", "2", "--no-metrics", "--weights", str(weights),
          "--out", str(run)], expect_ok=True)
    dataset = make_dataset(root / "dataset")
    tiny_toml = root / "tiny.toml"
    tiny_toml.write_text(to_toml(load_config("cpu", tiny_overrides())))
    spec = make_hand_spec(TinyHand(), "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48)
    original = handspec.load_hand_spec
    handspec.load_hand_spec = lambda name, num_points, mano_model=None: spec
    try:
        _run(["train", "--dataset", str(dataset), "--out", str(root / "trainrun"), "--config", str(tiny_toml),
              "--max-steps", "2", "--set", "train.checkpoint_every=2"], expect_ok=True)
        yield dict(weights=weights, run=run, train_run=root / "trainrun", dataset=dataset, tiny_toml=tiny_toml)
    finally:
        handspec.load_hand_spec = original
        if saved_cache is None:
            os.environ.pop("REGIONGRASP_CACHE", None)
        else:
            os.environ["REGIONGRASP_CACHE"] = saved_cache


def _run(argv: list[str], expect_ok: bool = False) -> int:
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


@pytest.fixture
def env(shared, tmp_path, monkeypatch):
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    e = Env(inputs=tmp_path / "in", outs=tmp_path / "out", monkeypatch=monkeypatch, cleanups=[], **shared)
    yield e
    for undo in reversed(e.cleanups):
        undo()


def check_one_line(code: int, err: str, out_before, out_after, kind: str) -> str:
    lines = [l for l in err.splitlines() if l.strip() and not l.startswith("warning:")]
    assert code != 0, f"{kind}: exit 0"
    assert "Traceback" not in err, f"{kind}: traceback\n{err}"
    assert len(lines) == 1 and lines[0].startswith("error: "), f"{kind}: stderr was\n{err}"
    assert "internal error" not in lines[0], f"{kind}: {lines[0]}"
    assert out_after == out_before, f"{kind}: output changed: {set(out_after) ^ set(out_before)}"
    return lines[0]


CASES = [c if len(c) == 4 else (*c, "error") for c in CASES]


@pytest.mark.parametrize("kind,command,setup,expect", CASES, ids=[f"{c}:{k}" for k, c, _, _ in CASES])
def test_bad_input_gives_one_line(kind, command, setup, expect, env, capsys):
    argv = setup(env)
    assert argv[0] == command
    Path(Boom.marker).unlink(missing_ok=True)
    before = snapshot(env.outs)
    capsys.readouterr()
    code = _run(argv)
    err = capsys.readouterr().err
    assert not Path(Boom.marker).exists(), f"{kind}: the pickle ran code"
    if expect == OK:
        assert code == 0 and "Traceback" not in err, err
        assert "error:" not in err, err
        folder = Path(argv[argv.index("--out") + 1])
        assert {"grasps.json", "grasps.npz", "report.json", "viewer.html"} <= {p.name for p in folder.iterdir()}
        assert not [p for p in env.outs.iterdir() if p.name.startswith(".")], "a temporary folder was left"
        warned = [l[9:] for l in err.splitlines() if l.startswith("warning: ")]
        RESULTS.append((kind, command, "exit 0, complete folder" + (f"; warns `{warned[0][:90]}`" if warned else "")))
        return
    line = check_one_line(code, err, before, snapshot(env.outs), kind)
    short = line[7:].replace(str(env.inputs.parent) + "/", "")
    RESULTS.append((kind, command, f"exit {code}: `{short[:120]}`"))


RESULTS: list[tuple[str, str, str]] = []


@pytest.fixture(scope="module", autouse=True)
def write_table():
    """With BAD_INPUTS_TABLE=path, write what every row gave as a markdown table."""
    yield
    target = os.environ.get("BAD_INPUTS_TABLE")
    if target and RESULTS:
        rows = ["# Bad inputs tried, and what each gave", "",
                "Written by `BAD_INPUTS_TABLE=tests/reliability/BAD_INPUTS.md python -m pytest "
                "tests/reliability/test_bad_inputs.py`. Every error row also checks: exactly one "
                "`error:` line on stderr, no traceback, nothing new under the output folder. "
                "Million-face meshes: tests/benchmarks/bench_bounds.py.", "",
                "| kind | command | what it gave |", "|---|---|---|"]
        rows += [f"| {k} | {c} | {g.replace('|', '/')} |" for k, c, g in RESULTS]
        Path(target).write_text("\n".join(rows) + "\n")

