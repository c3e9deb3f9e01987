"""Writing a metrics report: report.json (everything), report.md (for people) and histograms.

Each file is written to a temporary name in the target folder and renamed into place.
matplotlib (a runtime dependency, imported only here) draws the histograms without a display.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import RegionGraspWarning
from regiongrasp_cli.metrics.run import report_json
from regiongrasp_cli.outputs import atomic_write_bytes

HISTOGRAMS = "report_histograms.png"

_HIST_KEYS = (
    ("cr", "CR (fraction)"),
    ("contact_area_cm2", "contact area (cm^2)"),
    ("iv_cm3", "interpenetration volume (cm^3)"),
    ("depth_cm", "penetration depth (cm)"),
    ("gd_cm", "grasp displacement (cm)"),
    ("num_fingers_in_contact", "fingers in contact"),
)


def _fmt(x, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}" if abs(x) < 1e4 else f"{x:.3e}"
    return str(x)


def headline(summary: dict) -> dict:
    """The paper's Table 1 columns plus this project's extra headline figures."""
    n = summary["numbers"]
    r = summary["rates"]
    return {
        "CR (%)": summary["cr_percent"],
        "CCA/IV (cm^-1)": summary["cca_iv"],
        "GDR": summary["gdr"],
        "DivDist (mm)": summary["divdist"]["rms_mm"],
        "region contact (%)": None if r["region_contact"]["rate"] is None else 100 * r["region_contact"]["rate"],
        "IV mean (cm^3)": n["iv_cm3"]["mean"],
        "GD median (cm)": n["gd_cm"]["median"],
    }


REFINE_KEYS = (("iv_cm3", "mean"), ("depth_cm", "mean"), ("contact_area_cm2", "mean"), ("gd_cm", "median"),
               ("joint_limit_violation", "mean"))


def refinement_lines(report: dict) -> list[str]:
    """report.md lines comparing the sampled hands with the refined ones (`generate --refine`)."""
    before, after = report["before_refine"]["summary"], report["summary"]
    info = report["before_refine"].get("refine", {})
    lines = ["", "## Before refinement and after", "",
             f"{info.get('steps', '?')} refinement steps ({_fmt(info.get('seconds'), 2)} s); mean refinement energy "
             f"{_fmt(info.get('energy_mean_before'))} before, {_fmt(info.get('energy_mean_after'))} after.", "",
             "| | " + " | ".join(headline(after)) + " |", "|---|" + "---|" * len(headline(after))]
    for label, s in (("sampled", before), ("refined", after)):
        lines.append(f"| {label} | " + " | ".join(_fmt(v) for v in headline(s).values()) + " |")
    lines += ["", "| value | sampled | refined |", "|---|---|---|"]
    for key, stat in REFINE_KEYS:
        b, a = before["numbers"].get(key, {}), after["numbers"].get(key, {})
        if a.get("n"):
            lines.append(f"| {key} ({stat}) | {_fmt(b.get(stat))} | {_fmt(a.get(stat))} |")
    return lines


def markdown(report: dict, histogram_file: str | None) -> str:
    """report.md: headline table, every figure with mean and median, finger rates, definitions."""
    s = report["summary"]
    lines = ["# regiongrasp metrics report", ""]
    lines.append(f"{s['num_grasps']} grasps from {len(report['inputs'])} run folder(s): "
                 + ", ".join(f"`{i['name']}` ({i['num_grasps']})" for i in report["inputs"]) + ".")
    lines += ["", "## Headline (the paper's Table 1 layout)", ""]
    head = headline(s)
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    lines.append("| " + " | ".join(_fmt(v) for v in head.values()) + " |")
    if "before_refine" in report:
        lines += refinement_lines(report)
    lines += ["", "## Per-grasp values", "", "| value | mean | median | min | max | grasps |", "|---|---|---|---|---|---|"]
    for key, st in s["numbers"].items():
        if st["n"]:
            lines.append(f"| {key} | {_fmt(st['mean'])} | {_fmt(st['median'])} | {_fmt(st['min'])} | "
                         f"{_fmt(st['max'])} | {st['n']} |")
    lines += ["", "| rate | share | grasps |", "|---|---|---|"]
    for key, st in s["rates"].items():
        if st["n"]:
            lines.append(f"| {key} | {_fmt(100 * st['rate'])} % | {st['n']} |")
    for key, st in s["finger_contact"].items():
        if st["n"]:
            lines.append(f"| contact: {key} | {_fmt(100 * st['rate'])} % | {st['n']} |")
    d, c = s["divdist"], s["cluster"]
    lines += ["", "## Diversity", "",
              f"- DivDist: {_fmt(d['rms_mm'])} mm (RMS vertex distance between paired samples; "
              f"mse {_fmt(d['mse_mm2'])} mm^2; paper scale {_fmt(d['paper_scale'])}) over {d['num_groups']} "
              f"group(s), {d['num_pairs']} pairs",
              f"- Cluster entropy: {_fmt(c['entropy'])} nats (normalised {_fmt(c['normalized_entropy'])}, k = {c['k']}), "
              f"mean distance to centre {_fmt(c['mean_centroid_distance_cm'])} cm"]
    t = s.get("seconds_per_grasp", {})
    if t:
        lines += ["", "## Time per grasp (median, s)", "", ", ".join(f"{k} {_fmt(v, 2)}" for k, v in t.items())]
    if histogram_file:
        lines += ["", "## Histograms", "", f"![histograms]({histogram_file})"]
    if report.get("notes"):
        lines += ["", "## Notes", ""] + [f"- {n}" for n in report["notes"]]
    lines += ["", "## Definitions", ""] + [f"- **{k}**: {v}" for k, v in report["definitions"].items()]
    return "\n".join(lines) + "\n"


def histogram_png(rows: list[dict]) -> bytes | None:
    """One PNG with a histogram per main per-grasp value; None if matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg", force=True)
        import matplotlib.pyplot as plt
    except ImportError:
        warnings.warn("matplotlib is not installed: report.md has no histograms", RegionGraspWarning)
        return None
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.5))
    for ax, (key, label) in zip(axes.ravel(), _HIST_KEYS):
        values = np.array([r[key] for r in rows if r.get(key) is not None], dtype=float)
        values = values[np.isfinite(values)]
        if key == "cr":
            bins = np.linspace(0.0, 1.0, 21)
        elif key == "num_fingers_in_contact":
            bins = np.arange(-0.5, 6.0)
        else:
            bins = min(30, max(5, values.size // 2))
        if values.size:
            ax.hist(values, bins=bins, color="#4c72b0", edgecolor="white")
            ax.axvline(np.median(values), color="#dd8452", linestyle="--", label=f"median {np.median(values):.3g}")
            ax.legend(fontsize=8)
        else:
            ax.text(0.5, 0.5, "not computed", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(label, fontsize=10)
        ax.set_ylabel("grasps")
    fig.suptitle(f"{len(rows)} grasps", fontsize=11)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def write_report(report: dict, out_dir: str | Path, histograms: bool = True) -> list[Path]:
    """Write report.json, report.md and (if possible) the histogram PNG into out_dir, atomically."""
    out_dir = Path(out_dir)
    written = []
    png = histogram_png(report["grasps"]) if histograms else None
    if png is not None:
        atomic_write_bytes(out_dir / HISTOGRAMS, png)
        written.append(out_dir / HISTOGRAMS)
    atomic_write_bytes(out_dir / "report.md", markdown(report, HISTOGRAMS if png else None).encode())
    atomic_write_bytes(out_dir / "report.json", report_json(report).encode())
    written[:0] = [out_dir / "report.json", out_dir / "report.md"]
    return written
