"""Writing a metrics report: report.json (everything), report.md (for people) and histograms.

Each file is written to a temporary name in the target folder and renamed into place.
Pillow draws the histograms (a plain raster: bars, axes, ticks, median; no matplotlib, whose
import and layout cost about a second of every default `generate`).
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np

from regiongrasp_cli.colors import HISTOGRAM_BAR_CSS, HISTOGRAM_MEAN_CSS, LEGEND_EDGE_CSS
from regiongrasp_cli.errors import RegionGraspWarning
from regiongrasp_cli.metrics.build import report_json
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
        "force closure (%)": _percent(r.get("force_closure")),
        "grip success (%)": _percent(r.get("grip_success")),
    }


def _percent(rate: dict | None) -> float | None:
    return None if not rate or rate["rate"] is None else 100 * rate["rate"]


REFINE_KEYS = (("iv_cm3", "mean"), ("depth_cm", "mean"), ("contact_area_cm2", "mean"), ("gd_cm", "median"),
               ("epsilon", "mean"), ("grip_held", "mean"), ("joint_limit_violation", "mean"))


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


VALUE_NAMES = {"in_contact": "in contact", "contact_area_cm2": "contact area", "finger_contact": "finger contact",
               "num_fingers_in_contact": "fingers in contact", "depth_cm": "penetration depth",
               "iv_cm3": "IV (interpenetration volume)", "cca_iv": "CCA/IV", "gd_cm": "GD (simulated displacement)",
               "sim_failed": "sim_failed", "gd_stable": "gd_stable",
               "epsilon": "epsilon (Ferrari-Canny)", "force_closure": "force closure", "grip_held": "grip directions held",
               "grip_success": "grip success", "grip_max_cm": "grip displacement"}


def left_out_lines(report: dict) -> list[str]:
    """report.md lines naming the values a report left out and the command that adds them."""
    missing = report.get("left_out")
    if not missing:
        return []
    names = ", ".join(VALUE_NAMES.get(k, k) for k in missing["values"])
    title = "Quick report" if report.get("tier") == "quick" else "Partial report"
    lines = ["", f"**{title}.** Left out (not computed, shown as -): {names}."]
    if missing.get("command"):
        lines.append(f"For the full report (it replaces this one): `{missing['command']}`")
    return lines


def markdown(report: dict, histogram_file: str | None) -> str:
    """report.md: headline table, every figure with mean and median, finger rates, definitions."""
    s = report["summary"]
    lines = ["# regiongrasp metrics report", ""]
    lines.append(f"{s['num_grasps']} grasps from {len(report['inputs'])} run folder(s): "
                 + ", ".join(f"`{i['name']}` ({i['num_grasps']})" for i in report["inputs"]) + ".")
    lines += left_out_lines(report)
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


def _nice_ticks(lo: float, hi: float, target: int = 5) -> np.ndarray:
    """Round tick values (1, 2 or 5 x 10^k apart) covering [lo, hi]."""
    span = hi - lo
    if not np.isfinite(span) or span <= 0:
        return np.array([lo])
    raw = span / max(1, target)
    mag = 10.0 ** np.floor(np.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw)
    ticks = np.arange(np.ceil(lo / step - 1e-9), np.floor(hi / step + 1e-9) + 1) * step
    return ticks[(ticks >= lo - 1e-9 * step) & (ticks <= hi + 1e-9 * step)]


def _tick_label(x: float) -> str:
    return f"{x:.4g}" if x != 0 else "0"


def _vertical_text(image, draw, font, text: str, centre: tuple[float, float]) -> None:
    """`text` turned 90 degrees (read bottom to top), centred on `centre`."""
    from PIL import Image, ImageDraw

    w, h = int(draw.textlength(text, font=font)) + 2, 16
    strip = Image.new("RGB", (w, h), "white")
    ImageDraw.Draw(strip).text((1, 0), text, fill="black", font=font)
    strip = strip.transpose(Image.Transpose.ROTATE_90)
    image.paste(strip, (int(centre[0] - h / 2), int(centre[1] - w / 2)))


def _panel(image, draw, font, box: tuple[int, int, int, int], label: str, values: np.ndarray, bins,
           empty: str = "not computed") -> None:
    """One histogram panel drawn into `box` (left, top, right, bottom pixels): title, axes,
    bars (numpy.histogram of `values` over `bins`), ticks, and the median as a dashed line."""
    left, top, right, bottom = box
    title_w = draw.textlength(label, font=font)
    draw.text(((left + right - title_w) / 2, top), label, fill="black", font=font)
    x0, y0, x1, y1 = left + 50, top + 22, right - 8, bottom - 30  # plot area
    _vertical_text(image, draw, font, "grasps", (left + 8, (y0 + y1) / 2))
    if values.size == 0:
        msg = empty
        draw.text(((x0 + x1 - draw.textlength(msg, font=font)) / 2, (y0 + y1) / 2 - 6), msg, fill="black", font=font)
        draw.rectangle((x0, y0, x1, y1), outline="black")
        return
    counts, edges = np.histogram(values, bins=bins)
    lo, hi = float(edges[0]), float(edges[-1])
    pad = 0.05 * (hi - lo)
    xlo, xhi = lo - pad, hi + pad
    top_count = max(1, int(counts.max()))
    ymax = top_count * 1.3  # headroom: the legend sits above the tallest bar

    def px(x):
        return x0 + (x - xlo) / (xhi - xlo) * (x1 - x0)

    def py(c):
        return y1 - c / ymax * (y1 - y0)

    for c, a, b in zip(counts, edges[:-1], edges[1:]):
        if c > 0:
            draw.rectangle((px(a), py(c), px(b), y1), fill=HISTOGRAM_BAR_CSS, outline="white")
    draw.rectangle((x0, y0, x1, y1), outline="black")
    for t in _nice_ticks(xlo, xhi):
        x = px(t)
        draw.line((x, y1, x, y1 + 4), fill="black")
        text = _tick_label(float(t))
        draw.text((x - draw.textlength(text, font=font) / 2, y1 + 6), text, fill="black", font=font)
    for t in _nice_ticks(0.0, ymax):
        if t != int(t):
            continue
        y = py(t)
        draw.line((x0 - 4, y, x0, y), fill="black")
        text = str(int(t))
        draw.text((x0 - 6 - draw.textlength(text, font=font), y - 7), text, fill="black", font=font)
    median = float(np.median(values))
    xm = px(median)
    for ya in range(int(y0), int(y1), 8):
        draw.line((xm, ya, xm, min(ya + 4, y1)), fill=HISTOGRAM_MEAN_CSS, width=2)
    legend = f"median {median:.3g}"
    lw = draw.textlength(legend, font=font)
    third = max(1, len(counts) // 3)  # the legend goes in the top corner over the lower bars
    lx = x1 - lw - 30 if counts[-third:].max() <= counts[:third].max() else x0 + 4
    draw.rectangle((lx, y0 + 4, lx + lw + 26, y0 + 22), fill="white", outline=LEGEND_EDGE_CSS)
    draw.line((lx + 4, y0 + 13, lx + 18, y0 + 13), fill=HISTOGRAM_MEAN_CSS, width=2)
    draw.text((lx + 22, y0 + 5), legend, fill="black", font=font)


def histogram_png(rows: list[dict], left_out: tuple[str, ...] | list[str] = ()) -> bytes | None:
    """One PNG with a histogram per main per-grasp value (2 x 3 panels, 990 x 585 pixels);
    None if Pillow is missing. Drawn with Pillow (about 0.05 s; matplotlib cost about 1 s).
    A panel of a value in `left_out` (a quick report's) says so instead of "not computed"."""
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError:
        warnings.warn("Pillow is not installed: report.md has no histograms", RegionGraspWarning)
        return None
    width, height, cols = 990, 585, 3
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    try:
        font = ImageFont.load_default(size=13)
        title_font = ImageFont.load_default(size=15)
    except TypeError:  # Pillow < 10.1: only the small bitmap font
        font = title_font = ImageFont.load_default()
    title = f"{len(rows)} grasps"
    draw.text(((width - draw.textlength(title, font=title_font)) / 2, 6), title, fill="black", font=title_font)
    cell_w, cell_h, top = width // cols, (height - 30) // 2, 30
    for n, (key, label) in enumerate(_HIST_KEYS):
        values = np.array([r[key] for r in rows if r.get(key) is not None], dtype=float)
        values = values[np.isfinite(values)]
        if key == "cr":
            bins = np.linspace(0.0, 1.0, 21)
        elif key == "num_fingers_in_contact":
            bins = np.arange(-0.5, 6.0)
        else:
            bins = min(30, max(5, values.size // 2))
        r, c = divmod(n, cols)
        box = (c * cell_w + 8, top + r * cell_h, (c + 1) * cell_w - 8, top + (r + 1) * cell_h - 6)
        _panel(image, draw, font, box, label, values, bins,
               empty="left out: see report.md" if key in left_out else "not computed")
    buf = io.BytesIO()
    image.save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def write_report(report: dict, out_dir: str | Path, histograms: bool = True, atomic: bool = True) -> list[Path]:
    """Write report.json, report.md and (if possible) the histogram PNG into out_dir, each
    atomically (report.json last); atomic False writes them plainly, for a folder that is
    itself temporary (generate's, published by one rename once complete)."""
    out_dir = Path(out_dir)
    written = []
    put = atomic_write_bytes if atomic else (lambda path, data: Path(path).write_bytes(data))
    left_out = (report.get("left_out") or {}).get("values", ())
    png = histogram_png(report["grasps"], left_out=left_out) if histograms else None
    if png is not None:
        put(out_dir / HISTOGRAMS, png)
        written.append(out_dir / HISTOGRAMS)
    put(out_dir / "report.md", markdown(report, HISTOGRAMS if png else None).encode())
    put(out_dir / "report.json", report_json(report).encode())
    written[:0] = [out_dir / "report.json", out_dir / "report.md"]
    return written
