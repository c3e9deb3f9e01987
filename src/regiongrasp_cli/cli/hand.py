"""`regiongrasp hand`: facts about a hand model, and a posed hand exported to OBJ."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, print_json


@guarded
def hand(
    *,
    hand_name: Annotated[str, typer.Option("--hand", help="Hand model: 'open' (bundled) or 'mano'.")] = "open",
    mano_model: Annotated[
        Optional[Path], typer.Option("--mano-model", help="Path to MANO_RIGHT.pkl (or set REGIONGRASP_MANO_MODEL).")
    ] = None,
    export: Annotated[Optional[Path], typer.Option("--export", help="Write the posed hand to this .obj file.")] = None,
    pose: Annotated[
        Optional[str], typer.Option("--pose", help="Named pose to export: rest, flat, fist or pinch (default rest).")
    ] = None,
    params: Annotated[
        Optional[Path],
        typer.Option("--params", help="JSON with global_orient (3), hand_pose (45), betas (<=10), transl (3)."),
    ] = None,
    sealed: Annotated[bool, typer.Option("--sealed", help="Export the watertight mesh (wrist closed).")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the facts as JSON on stdout.")] = False,
) -> None:
    """Show a hand model's facts; with --export, write a posed hand as OBJ (metres)."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.hand import load_hand

    if export is None and (pose is not None or params is not None or sealed):
        raise InputError("--pose, --params and --sealed need --export OUT.obj")
    asset = load_hand(hand_name, mano_model=mano_model)
    facts = asset.facts()
    if export is not None:
        from regiongrasp_cli.hand.export import export_hand

        facts["export"] = export_hand(asset, export, pose=pose, params_file=params, sealed=sealed)
    if json_out:
        print_json(facts)
        return
    for key, value in facts.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k}: {v}" for k, v in value.items())
        elif isinstance(value, list):
            value = ", ".join(map(str, value))
        typer.echo(f"{key}: {value}")
