"""More thumb regions for the objects of a synth folder that have too few (`synth --more-regions`).

A dataset wants every object grasped with the thumb on many distinct regions (anchors of the
object's 2048-point sample). An object whose run ended with fewer, because its targets were
hard or its grasps failed the re-check, gets more here: the objects of folder `src` with fewer
than R distinct anchors among their grasps (and at least one) get grasps on R - (that many) further anchors
(`synthesise.NewRegions`: farthest-point targets past the earlier ones first, one grasp per
anchor), with `src`'s own config (its settings.json), so every new grasp passed the same
acceptance. They are written to a folder of their own, a synth folder like any (resumable,
sharded, `regiongrasp assemble` makes a dataset of it; `regiongrasp merge` puts the two
datasets together).

An object's grasps count when they passed `assemble`'s re-check (`src/recheck/<id>.npz`) or,
not re-checked yet, when they are within the grip margin.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from regiongrasp_cli.errors import InputError


def covered_anchors(src: Path, config) -> dict[str, set[int]]:
    """{object id: anchors of its grasps that count} for every object file of synth folder src."""
    from regiongrasp_cli.dataset.format import read_npz
    from regiongrasp_cli.synth.assemble import RECHECK_DIR, RECHECK_KEYS, kept_rows, within_margin

    out = {}
    for path in sorted((Path(src) / "objects").glob("*.npz")):
        rows = read_npz(path)
        oid = path.stem
        if "region_anchor" not in rows:
            raise InputError(f"{path}: no region_anchor column; this folder predates anchors")
        m = len(rows["object_id"])
        ok = within_margin(rows, config.filters) if m else np.zeros(0, bool)
        check = Path(src) / RECHECK_DIR / path.name
        if m and check.is_file():
            stored = read_npz(check)
            if all(k in stored and len(stored[k]) == m for k in RECHECK_KEYS):
                ok = kept_rows(rows, stored, config.filters)
        out[oid] = {int(a) for a in np.asarray(rows["region_anchor"])[ok]}
    return out


def plan_new_regions(src: Path, regions: int):
    """(src's SynthConfig, its hand id, {object id: NewRegions} for its objects with at least
    one grasp but fewer than `regions` distinct anchors, those lacking fewest first, then by
    id). Objects without any grasp are left out: their run already gave up on them.
    InputError for a folder that is not a library synth folder."""
    from regiongrasp_cli.synth.synthesise import NewRegions, config_from_dict

    src = Path(src)
    settings_path = src / "settings.json"
    if not settings_path.is_file() or not (src / "objects").is_dir():
        raise InputError(f"--more-regions {src}: not a synth folder (no settings.json and objects/)")
    if (src / "meshes").exists():
        raise InputError(f"--more-regions {src}: synthesised on --mesh-dir meshes; it works on library objects")
    if regions < 1:
        raise InputError(f"--regions must be positive, got {regions}")
    settings = json.loads(settings_path.read_text())
    config = config_from_dict(settings.get("config", {}))
    have = covered_anchors(src, config)
    short = sorted((regions - len(a), oid) for oid, a in have.items() if 0 < len(a) < regions)
    plan = {oid: NewRegions(frozenset(have[oid]), wanted) for wanted, oid in short}
    return config, settings.get("hand_id", ""), plan


def run_new_regions(src: Path, out: Path, regions: int, shard: tuple[int, int] = (0, 1), command: str = "",
                    progress: Callable | None = None):
    """Synthesise the new regions of `plan_new_regions` into synth folder `out` (resumable);
    `synth.run.RunSummary`."""
    import time

    from regiongrasp_cli import __version__
    from regiongrasp_cli.synth import library
    from regiongrasp_cli.synth.run import run_synth

    if Path(out).resolve() == Path(src).resolve():
        raise InputError("--out must be a new folder, not the --more-regions folder itself")
    config, _, plan = plan_new_regions(src, regions)
    made = {"command": command, "more_regions_of": str(src), "regions": regions, "objects": list(plan),
            "version": __version__, "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    return run_synth(Path(out), list(plan), library.object_geometry, config, shard=shard, made=made,
                     progress=progress, new_regions=plan,
                     settings_extra={"more_regions_of": str(Path(src).resolve()), "regions": regions})
