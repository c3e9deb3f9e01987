"""`regiongrasp assemble`: a synth folder's grasps re-checked and written as a dataset."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import err_console, guarded
from regiongrasp_cli.cli._progress import Quiet, progress_bars


@guarded
def assemble(
    src: Annotated[Path, typer.Argument(help="A `regiongrasp synth` folder (library objects).", show_default=False)],
    *,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Dataset folder to write (must not exist).", show_default=False)] = None,
    recheck_only: Annotated[bool, typer.Option("--recheck-only", help="Only re-check objects not yet re-checked (results kept in SRC/recheck/); write no dataset.")] = False,
    minutes: Annotated[Optional[float], typer.Option("--minutes", help="With --recheck-only: start no new object after this many minutes.", show_default=False)] = None,
    shard: Annotated[Optional[str], typer.Option("--shard", help="With --recheck-only: re-check only object files i, i+n, ... ('i/n', in name order), so n processes can share the work.", show_default=False)] = None,
    quiet: Quiet = False,
) -> None:
    """Re-check every grasp of a synth folder from its stored parameters (force closure and
    the six-direction grip test, with the acceptance margin) and write those that pass as a
    dataset (manifest.json + shard-*.npz). Re-check results are kept in SRC/recheck/, so an
    interrupted call resumes."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.synth.assemble import assemble as run, recheck_folder

    if recheck_only == (out is not None):
        raise InputError("give either --out DIR (write the dataset) or --recheck-only")
    if minutes is not None and not (recheck_only and minutes > 0):
        raise InputError("--minutes goes with --recheck-only and must be positive")
    if shard is not None and not recheck_only:
        raise InputError("--shard goes with --recheck-only")
    from regiongrasp_cli.synth.run import parse_shard

    part = parse_shard(shard) if shard is not None else (0, 1)
    console = err_console()
    with progress_bars(quiet) as bars:
        cb = bars.stage("re-checking objects")
        progress = (lambda done, total, oid: cb(done, total, oid)) if cb else None
        if recheck_only:
            results, now, finished = recheck_folder(src, progress=progress,
                                                    budget_s=None if minutes is None else 60.0 * minutes, shard=part)
            console.print(f"{len(results)} objects re-checked ({now} grasps simulated now); "
                          + ("all done" if finished else "stopped at --minutes, rerun to go on"))
            return
        s = run(src, out, progress=progress)
    console.print(f"{s.kept} of {s.rows} grasps kept from {s.objects} objects: {s.dropped_margin} outside the grip "
                  f"margin, {s.dropped_recheck} failed the re-check ({s.rechecked_now} simulated now)")
    typer.echo(str(out))
