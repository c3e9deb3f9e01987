"""DDP on 2 CPU processes (torchrun, gloo): parameters stay in sync, data is split."""

import os
import subprocess
import sys
from pathlib import Path

import torch

from regiongrasp_cli.model.weights import load_weights


def test_torchrun_two_processes_keep_parameters_in_sync(tiny_dataset, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src")}
    worker = Path(__file__).with_name("ddp_worker.py")
    proc = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", str(worker),
         str(tiny_dataset), str(tmp_path / "run")],
        env=env, capture_output=True, text=True, timeout=180,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    w0, m0 = load_weights(tmp_path / "rank0.safetensors")
    w1, m1 = load_weights(tmp_path / "rank1.safetensors")
    init, _ = load_weights(tmp_path / "init0.safetensors")
    assert m0["rows"] != m1["rows"]  # each rank saw its own share of the data
    assert all(torch.equal(w0[k], w1[k]) for k in w0)
    assert any(not torch.equal(w0[k], init[k]) for k in w0)  # and they did train
    assert (tmp_path / "run" / "model.safetensors").is_file()  # rank 0 wrote the result
