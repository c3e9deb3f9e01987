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
    """Show the version, torch build, devices, and which hand models and weights are found."""
    import numpy
    import torch
    import trimesh

    from regiongrasp_cli import __version__
    from regiongrasp_cli import resources

    facts = {
        "version": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "cuda_available": torch.cuda.is_available(),
        "device": "cuda" if torch.cuda.is_available() else "cpu",
        "numpy": numpy.__version__,
        "trimesh": trimesh.__version__,
        "hand_models": resources.hand_models(),
        "weights": resources.weights_files(),
    }
    if json_out:
        print_json(facts)
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(show_header=False, box=None)
    for key, value in facts.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k}: {v}" for k, v in value.items()) or "none found"
        elif isinstance(value, list):
            value = ", ".join(map(str, value)) or "none found"
        table.add_row(key, str(value))
    Console().print(table)
