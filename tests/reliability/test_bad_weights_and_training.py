"""Bad weights, hand files and training inputs (`generate --weights`, `hand`, `train`,
`pretrain`): one `error:` line, a non-zero exit, no traceback, nothing new on disk
(tests/reliability/bad_inputs.py)."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from tests.reliability.bad_inputs import cases, evil_pickle, ids, npz_bomb, run_case, train_args, with_weights

pytestmark = pytest.mark.filterwarnings("ignore")
MODULE = __name__.rpartition(".")[2]


def _tensors(path: Path) -> tuple[dict, dict]:
    from safetensors import safe_open

    with safe_open(str(path), framework="pt") as f:
        return {k: f.get_tensor(k) for k in f.keys()}, dict(f.metadata())


def _save(path: Path, tensors: dict, meta: dict) -> Path:
    from safetensors.torch import save_file

    save_file({k: v.contiguous() for k, v in tensors.items()}, str(path), metadata=meta)
    return path


def first_matrix(tensors: dict) -> str:
    return next(k for k, v in tensors.items() if v.ndim == 2)


def pickle_weights_pt(env):
    return with_weights(env, env.file("weights.pt", evil_pickle()))


def truncated_weights(env):
    raw = env.weights.read_bytes()
    return with_weights(env, env.file("cut.safetensors", raw[: len(raw) // 2]))


def weights_other_hand(env):
    tensors, meta = _tensors(env.weights)
    meta["hand_id"] = "mano-0123abcd"
    return with_weights(env, _save(env.inputs / "mano.safetensors", tensors, meta))


def weights_not_a_model(env):
    import torch

    return with_weights(env, _save(env.inputs / "other.safetensors", {"w": torch.zeros(3)}, {"holds": "PointMAE"}))


def _weights_edited(how):
    """The tiny weights with the first matrix changed by `how` (name, tensor) -> tensors."""
    def setup(env):
        tensors, meta = _tensors(env.weights)
        name = first_matrix(tensors)
        return with_weights(env, _save(env.inputs / "edited.safetensors", how(tensors, name), meta))
    return setup


def _as(dtype):
    import torch

    def how(tensors, name):
        return {**tensors, name: tensors[name].to(getattr(torch, dtype))}
    return how


def _narrower(tensors, name):
    return {**tensors, name: tensors[name][:, :-1]}


def _without(tensors, name):
    return {k: v for k, v in tensors.items() if k != name}


def _with_nan(tensors, name):
    t = tensors[name].clone()
    t.view(-1)[0] = float("nan")
    return {**tensors, name: t}


def hand_params_huge(env):
    path = env.file("params.json", json.dumps({"global_orient": [0, 0, 0], "hand_pose": [0] * 45, "transl": [1e300, 0, 0]}))
    return ["hand", "--params", str(path), "--export", str(env.outs / "h.obj")]


def hand_params_fifo(env):
    import os

    path = env.inputs / "params.json"
    os.mkfifo(path)
    return ["hand", "--params", str(path), "--export", str(env.outs / "h.obj")]


def weights_directory(env):
    path = env.inputs / "dir.safetensors"
    path.mkdir()
    return with_weights(env, path)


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


def _resume_weights_edited(how):
    """--resume from a checkpoint whose weights were changed by `how` (name, tensor) -> tensors."""
    def setup(env):
        run = env.copy_train_run()
        path = _ckpt(run) / "weights.safetensors"
        tensors, meta = _tensors(path)
        _save(path, how(tensors, first_matrix(tensors)), meta)
        return train_args(env, run) + ["--resume"]
    return setup


def resume_other_data(env):
    """A checkpoint that says it was trained on another dataset."""
    import torch

    run = env.copy_train_run()
    state_path = _ckpt(run) / "trainer.pt"
    state = torch.load(state_path, weights_only=True)
    state["dataset_hash"] = "0" * 16  # the checkpoint says it was trained on other data
    torch.save(state, state_path)
    return train_args(env, run) + ["--resume"]


def _resume_truncated(name):
    def setup(env):
        run = env.copy_train_run()
        path = _ckpt(run) / name
        raw = path.read_bytes()
        path.write_bytes(raw[: len(raw) // 3])
        return train_args(env, run) + ["--resume"]
    return setup


def resume_malicious_trainer(env):
    run = env.copy_train_run()
    (_ckpt(run) / "trainer.pt").write_bytes(evil_pickle())
    return train_args(env, run) + ["--resume"]


def train_init_pickle(env):
    path = env.file("o_enc.pt", evil_pickle())
    return train_args(env) + ["--set", f"train.o_enc_init={path}"]


def train_shard_bomb(env):
    """A dataset shard of 1.3 MB whose hand_pose inflates to 1.25 GiB."""
    import shutil

    from regiongrasp_cli.dataset.format import read_npz

    root = env.inputs / "dataset"
    shutil.copytree(env.dataset, root)
    shard = sorted(root.glob("shard-*.npz"))[0]
    npz_bomb(shard, read_npz(shard), "hand_pose", 5 * 2**28)
    args = train_args(env)
    args[args.index("--dataset") + 1] = str(root)
    return args


def pretrain_empty(env):
    (env.inputs / "empty").mkdir()
    return ["pretrain", "--objects", str(env.inputs / "empty"), "--out", str(env.outs / "p"), "--config", str(env.tiny_toml)]


NAMES_TENSOR = r"\(tensor '[\w.]+' is "
CASES = cases(MODULE, [
    ("--weights is a malicious .pt pickle", "generate", pickle_weights_pt),
    ("truncated safetensors --weights", "generate", truncated_weights),
    ("--weights trained for another hand", "generate", weights_other_hand),
    ("--weights of another model kind", "generate", weights_not_a_model),
    ("--weights with an int32 tensor", "generate", _weights_edited(_as("int32")), NAMES_TENSOR + "int32, the model's is float32"),
    ("--weights with a bool tensor", "generate", _weights_edited(_as("bool")), NAMES_TENSOR + "bool, the model's is float32"),
    ("--weights with a tensor of another shape", "generate", _weights_edited(_narrower), NAMES_TENSOR + r"\(\d+, \d+\), the model's is"),
    ("--weights lacking a tensor", "generate", _weights_edited(_without), r"tensor '[\w.]+' is missing\)$"),
    ("--weights with a NaN value", "generate", _weights_edited(_with_nan), r"tensor '[\w.]+' has NaN or infinite values\)$"),
    ("--weights names a directory", "generate", weights_directory, r"weights path is a directory"),
    ("--params names a FIFO", "hand", hand_params_fifo, r"parameters path is a FIFO, not a regular file"),
    ("--params with transl 1e300 (past float32)", "hand", hand_params_huge, r"transl must be finite numbers of at most"),
    ("malicious MANO pickle", "hand", malicious_mano),
    ("truncated MANO pickle", "hand", truncated_mano),
    ("--params JSON with a string in hand_pose", "hand", hand_params_bad_json),
    ("--params JSON with NaN", "hand", hand_params_nan),
    ("unknown --pose", "hand", hand_bad_pose),
    ("unknown --set key", "train", train_unknown_key),
    ("--set value of the wrong type", "train", train_bad_type),
    ("config file with an unknown section", "train", config_file_unknown_key),
    ("config file that is not TOML", "train", config_file_broken_toml),
    ("--resume: checkpoint from another config", "train", _resume_weights_edited(_narrower), r": tensor '[\w.]+' is \("),
    ("--resume: int32 tensor in weights.safetensors", "train", _resume_weights_edited(_as("int32")), r"is int32, the model's is float32"),
    ("--resume: checkpoint from other data", "train", resume_other_data),
    ("--resume: truncated trainer.pt", "train", _resume_truncated("trainer.pt")),
    ("--resume: truncated weights.safetensors", "train", _resume_truncated("weights.safetensors")),
    ("--resume: malicious trainer.pt", "train", resume_malicious_trainer),
    ("train.o_enc_init is a malicious pickle", "train", train_init_pickle),
    ("dataset shard zip bomb (1.3 MB -> 1.25 GiB)", "train", train_shard_bomb, r"would inflate to \d+ MiB; the limit"),
    ("--objects folder without meshes", "pretrain", pretrain_empty),
])


@pytest.mark.parametrize("kind,command,setup,expect", CASES, ids=ids(CASES))
def test_bad_input_gives_one_line(kind, command, setup, expect, env, capsys):
    run_case(MODULE, kind, command, setup, expect, env, capsys)


def test_weight_checks_name_the_tensor_for_every_loader(tmp_path):
    """The O-Enc loader and the whole-model loader refuse as `load_trained` does: the first
    tensor at fault by name, never torch's 'Error(s) in loading state_dict for ...:'."""
    import torch

    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.model.weights import load_model_into, load_o_enc_into, save_weights, state_mismatch

    net = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.Linear(4, 2))
    state = net.state_dict()
    assert state_mismatch(net, state) is None
    assert state_mismatch(net, {k: v.half() for k, v in state.items()}) is None  # float16 bundles cast up
    assert state_mismatch(net, {**state, "0.weight": state["0.weight"].int()}) == "tensor '0.weight' is int32, the model's is float32"
    assert state_mismatch(net, {**state, "9.bias": torch.zeros(1)}) == "tensor '9.bias' is not in the model"
    two = state_mismatch(net, {**state, "0.bias": torch.zeros(5, dtype=torch.bool), "1.bias": torch.zeros(2).int()})
    assert two == "tensor '0.bias' is (5,), the model's is (4,); 1 more"
    bad = {**state, "1.weight": state["1.weight"].bool()}
    save_weights(tmp_path / "w.safetensors", bad, {})
    with pytest.raises(InputError, match=r"weights do not match this config's model \(tensor '1.weight' is bool"):
        load_model_into(net, tmp_path / "w.safetensors")
    save_weights(tmp_path / "e.safetensors", {f"encoder.{k}": v[..., :1] for k, v in state.items()}, {})
    with pytest.raises(InputError, match=r"O-Enc weights do not match model.o_enc \(tensor '0.weight' is \(4, 1\)") as info:
        load_o_enc_into(net, tmp_path / "e.safetensors")
    assert "Error(s)" not in str(info.value)
