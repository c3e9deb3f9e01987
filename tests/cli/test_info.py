"""`regiongrasp info`: each weights file with what its metadata and model card say."""

import hashlib
import json

import pytest
import torch
from typer.testing import CliRunner

from regiongrasp_cli import resources
from regiongrasp_cli.cli import app
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.model.weights import describe_weights, save_weights

runner = CliRunner()


def test_info_describes_the_bundled_weights():
    result = runner.invoke(app, ["info", "--json"])
    assert result.exit_code == 0, result.output
    weights = {w["file"]: w for w in json.loads(result.stdout)["weights"]}
    path = resources.default_weights_path()
    facts = weights[path.name]
    assert facts["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    card = (path.parent / "MODEL_CARD.md").read_text().splitlines()[0]
    assert facts["card"] and f"`{path.name}` ({facts['card']})" in card  # the card's own version
    assert facts["hand"] == "open-hand-v1" and facts["step"].isdigit() and len(facts["dataset_hash"]) == 16
    text = runner.invoke(app, ["info"]).stdout
    assert path.name in text and f"model card {facts['card']}" in text and f"step {facts['step']}" in text


def test_describe_weights_reads_only_what_the_file_records(tmp_path):
    state = {"w": torch.zeros(2)}
    save_weights(tmp_path / "a.safetensors", state, {"hand_id": "h1", "step": 7, "trained": "2026-12-20"})
    save_weights(tmp_path / "b.safetensors", state, {})
    (tmp_path / "MODEL_CARD.md").write_text("# Model card: `a.safetensors` (v3)\n\nabout a\n")
    a, b = describe_weights(tmp_path / "a.safetensors"), describe_weights(tmp_path / "b.safetensors")
    assert a["card"] == "v3" and a["hand"] == "h1" and a["step"] == "7" and a["trained"] == "2026-12-20"
    assert b["card"] is None and "hand" not in b and "step" not in b  # the card names another file
    assert a["written_by"].startswith("regiongrasp ")
    (tmp_path / "c.safetensors").write_bytes(b"not weights")
    with pytest.raises(InputError, match="c.safetensors"):
        describe_weights(tmp_path / "c.safetensors")
