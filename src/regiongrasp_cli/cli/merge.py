"""`regiongrasp merge`: several grasp datasets written as one, to train on them together."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from regiongrasp_cli.cli._common import err_console, guarded


@guarded
def merge(
    datasets: Annotated[list[Path], typer.Argument(help="Two or more grasp dataset folders (manifest.json + shards).", show_default=False)],
    *,
    out: Annotated[Path, typer.Option("--out", "-o", help="Dataset folder to write (must not exist).", show_default=False)],
) -> None:
    """Write every grasp of the given datasets as one dataset, with the columns they all have
    (the others are dropped and listed in its manifest). The datasets must hold the same hand;
    their own meshes and object clouds are copied along."""
    from regiongrasp_cli.dataset.merge import merge_datasets

    s = merge_datasets(datasets, out)
    dropped = sorted(set().union(*s.dropped_columns.values())) if s.dropped_columns else []
    err_console().print(f"{sum(s.rows)} grasps on {s.objects} objects ({' + '.join(map(str, s.rows))})"
                        + (f"; dropped columns not in every dataset: {', '.join(dropped)}" if dropped else ""))
    typer.echo(str(out))
