"""`regiongrasp render`: a PNG contact sheet of an output folder's grasps (offscreen)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, print_json
from regiongrasp_cli.limits import MAX_TILE_PX


@guarded
def render(
    outdir: Annotated[Path, typer.Argument(help="A `generate` output folder (with grasps.json).")],
    *,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="PNG file to write (default: OUTDIR/sheet.png, refreshed; also when --out names it).")] = None,
    cols: Annotated[Optional[int], typer.Option("--cols", help="Tiles per row (default: about a square sheet).")] = None,
    tile_px: Annotated[int, typer.Option("--tile-px", help=f"Width and height of one tile in pixels, 32..{MAX_TILE_PX}.")] = 320,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the sheet's path as JSON on stdout.")] = False,
) -> None:
    """Draw one tile per grasp (object grey, region orange, hand) from one fixed camera aimed
    at the region, into a PNG that reports can embed. Needs matplotlib."""
    from regiongrasp_cli.cli._common import require_positive
    from regiongrasp_cli.outputs import check_output_file
    from regiongrasp_cli.view.render import PNG, default_sheet, render_sheet

    require_positive(cols, "--cols")
    if out is not None:
        # the folder's own sheet is refreshed; any other existing file needs --overwrite
        check_output_file(out, overwrite or out.resolve() == default_sheet(outdir).resolve(), suffix=PNG)
    sheet = render_sheet(outdir, out, cols=cols, tile_px=tile_px)
    if json_out:
        print_json({"sheet": str(sheet)})
    else:
        typer.echo(str(sheet))
