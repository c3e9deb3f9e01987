"""Progress bars of the long commands: when they show, how they look, the --quiet option.

The library never prints: its long functions take plain callbacks (`progress(done, total)`,
`progress(stage, done, total)`, ...) and a command turns them into one rich bar per stage
here, on stderr. A bar shows only when stderr is a terminal and --quiet is not given;
otherwise `progress_bars` yields bars whose `stage()` is None, so the library runs as if no
one asked (some of its quiet paths are faster, e.g. the metrics' one task per run).

    with progress_bars(quiet) as bars:
        result = score_folders(paths, progress=bars.stage("scoring"))
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Annotated, Callable, Iterator, Optional

import typer

QUIET_HELP = "No progress bar (one shows on stderr only when it is a terminal)."
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help=QUIET_HELP)]


def stderr_console():
    """The console the bars draw on: stderr, as rich sees it when the bar starts."""
    from rich.console import Console

    return Console(stderr=True, highlight=False)


class Bars:
    """One bar per stage name, created on its first report; a no-op when disabled."""

    def __init__(self, progress=None) -> None:
        self._progress = progress
        self._tasks: dict[str, int] = {}

    def __bool__(self) -> bool:
        return self._progress is not None

    def __call__(self, stage: str, done: int, total: Optional[int], note: str = "") -> None:
        """`done` of `total` (None: not known yet) of `stage`, with a short note after the bar."""
        if self._progress is None:
            return
        if stage not in self._tasks:  # starting at `done`: a resumed run's steps are no speed
            self._tasks[stage] = self._progress.add_task(stage, total=total, completed=done, note=note)
        else:
            self._progress.update(self._tasks[stage], completed=done, total=total, note=note)

    def stage(self, name: str) -> Optional[Callable[..., None]]:
        """A `progress(done, total[, note])` callback for one stage; None when disabled."""
        if self._progress is None:
            return None
        return lambda done, total, note="": self(name, done, total, note)


@contextmanager
def progress_bars(quiet: bool = False) -> Iterator[Bars]:
    """Bars on stderr for the `with` block (removed when it ends); disabled with `quiet` or
    when stderr is not a terminal."""
    console = stderr_console()
    if quiet or not console.is_terminal:
        yield Bars()
        return
    from rich.progress import (
        BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn,
    )

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TextColumn("eta"), TimeRemainingColumn(), TextColumn("{task.fields[note]}"))
    with Progress(*columns, console=console, transient=True) as progress:
        yield Bars(progress)
