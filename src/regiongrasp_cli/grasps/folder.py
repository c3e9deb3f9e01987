"""One generate run folder as `regiongrasp generate` writes it: the grasps (`rundir.write`),
then, inside the still temporary folder, the metrics report of the run's tier
(`grasps.measure.measure_folder`) or, with no report, viewer.html alone, and with `preview`
the contact sheet. `grasps.batch` (the CLI) and the Python API (`regiongrasp_cli.api`) both
write through `write_run_folder`, so their folders are the same."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

if TYPE_CHECKING:
    from regiongrasp_cli.grasps.result import GraspSet
    from regiongrasp_cli.metrics.options import MetricsOptions


def write_run_folder(grasps: "GraspSet", target: str | Path, metric_options: "MetricsOptions | None", *,
                     overwrite: bool = False, preview: bool = False,
                     rows: Sequence[dict] | None = None) -> dict | None:
    """Write the run folder of `grasps` at `target`, all at once or not at all; returns its
    metrics report (None without one).

    metric_options: what the report measures (`metrics.options.tier_options`), None for no
    report. rows: the grasps' metric rows if already measured with those options
    (`grasps.rank.measure_grasps`), so that they are not measured again."""
    from regiongrasp_cli.rundir.write import write_run

    target = Path(target)
    report: dict | None = None

    def finalize(folder: Path) -> None:
        nonlocal report
        # `folder` is temporary, renamed into place once complete: plain writes suffice.
        if metric_options is not None:  # viewer.html shows grasps.json's metrics, so it is written after them
            from regiongrasp_cli.grasps.measure import measure_folder

            report = measure_folder(folder, metric_options, name=target.name, viewer=True, atomic=False, rows=rows,
                                    full_command=shlex.join(["regiongrasp", "metrics", str(target)]))
        else:
            from regiongrasp_cli.view import write_viewer

            write_viewer(folder, atomic=False)
        if preview:
            from regiongrasp_cli.view.render import render_sheet

            sheet = render_sheet(folder)
            report_md = folder / "report.md"
            if report_md.is_file():  # the sheet goes into the report a person reads
                report_md.write_text(report_md.read_text() + f"\n## Grasps\n\n![contact sheet]({sheet.name})\n")

    write_run(grasps.run_content(), target, overwrite=overwrite, finalize=finalize)
    return report
