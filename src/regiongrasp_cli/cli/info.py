"""`regiongrasp info`: what this installation has (versions, device, hand models, weights)."""

from __future__ import annotations

import platform
from typing import Annotated

import typer

from regiongrasp_cli.cli._common import guarded, print_json


@guarded
def info(
    *,
    json_out: Annotated[bool, typer.Option("--json", help="Print the facts as JSON on stdout.")] = False,
) -> None:
    """Show the version, torch build, devices, the hand models found, and each weights file with
    what its metadata says (model card version, hand, training step and data)."""
    import numpy
    import torch
    import trimesh

    from regiongrasp_cli import __version__
    from regiongrasp_cli import resources
    from regiongrasp_cli.model.weights import describe_weights

    facts = {
        "version": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "cuda_available": torch.cuda.is_available(),
        "device": "cuda" if torch.cuda.is_available() else "cpu",
        "numpy": numpy.__version__,
        "trimesh": trimesh.__version__,
        "hand_models": resources.hand_models(),
        "weights": [describe_weights(p) for p in resources.weights_paths().values()],
    }
    if json_out:
        print_json(facts)
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(show_header=False, box=None)
    for key, value in facts.items():
        if key == "weights":
            value = "\n".join(_weights_line(w) for w in value) or "none found"
        elif isinstance(value, dict):
            value = ", ".join(f"{k}: {v}" for k, v in value.items()) or "none found"
        elif isinstance(value, list):
            value = ", ".join(map(str, value)) or "none found"
        table.add_row(key, str(value))
    Console().print(table)


def _weights_line(facts: dict) -> str:
    """One weights file for the table: its name, then what its metadata says."""
    parts = [f"model card {facts['card']}" if facts.get("card") else None, facts.get("holds"),
             f"hand {facts['hand']}" if "hand" in facts else None, f"step {facts['step']}" if "step" in facts else None,
             f"dataset hash {facts['dataset_hash']}" if "dataset_hash" in facts else None,
             f"trained {facts['trained']}" if "trained" in facts else None,
             f"written by {facts['written_by']}" if "written_by" in facts else None]
    shown = [p for p in parts if p]
    return facts["file"] + (f" ({', '.join(shown)})" if shown else "")
