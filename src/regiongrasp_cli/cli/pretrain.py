"""`regiongrasp pretrain`: Point-MAE pretraining of the object encoder (O-Enc)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import (
    config_overrides, exit_if_stopped, guarded, print_json, require_positive, set_torch_threads,
)
from regiongrasp_cli.cli._progress import Quiet, progress_bars


@guarded
def pretrain(
    *,
    objects: Annotated[Path, typer.Option("--objects", help="A folder of object meshes, or a grasp dataset folder (its objects).")],
    out: Annotated[Path, typer.Option("--out", help="Run folder: checkpoints, log.csv, config.toml, o_enc.safetensors.")],
    config: Annotated[str, typer.Option("--config", help="Bundled config name (cpu, paper) or a TOML file.")] = "cpu",
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="Override a config key, e.g. --set pretrain.mask_ratio=0.4 (repeatable).")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out from its latest checkpoint (with --max-steps N: extend it to N steps).")] = False,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Seed (same as --set pretrain.seed=N).")] = None,
    max_steps: Annotated[Optional[int], typer.Option("--max-steps", help="Stop after this many steps in total (positive).")] = None,
    device: Annotated[str, typer.Option("--device", help="auto, cpu or cuda.")] = "auto",
    threads: Annotated[Optional[int], typer.Option("--threads", help="CPU threads for torch (1 is often fastest on a busy shared machine).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")] = False,
    quiet: Quiet = False,
) -> None:
    """Mask 60% of each object's patches (pretrain.mask_ratio) and learn to restore them."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.limits import check_seed
    from regiongrasp_cli.train.config import load_config
    from regiongrasp_cli.train.pretrain import run_pretraining

    set_torch_threads(threads)
    require_positive(max_steps, "--max-steps")
    if seed is not None:
        check_seed(seed)
    sets = config_overrides("pretrain", overrides, seed, None if resume else max_steps)
    if resume and sets:
        raise InputError("--resume continues with the run's own config; drop --set/--seed (--max-steps N extends it)")
    cfg = load_config(config, sets)
    from regiongrasp_cli.devices import resolve_device

    with progress_bars(quiet) as bars:
        result = run_pretraining(cfg, objects, out, resume=resume, device=resolve_device(device),
                                 progress=bars.stage("pretrain"), max_steps=max_steps if resume else None)
    weights = result.run_dir / "o_enc.safetensors"
    facts = {"run_dir": str(result.run_dir), "step": result.step, "interrupted": result.interrupted,
             "val_chamfer": round(result.val_loss, 6), "o_enc": str(weights) if weights.is_file() else None}
    if json_out:
        print_json(facts)
    exit_if_stopped(result.run_dir, result.step, result.stop_signal)
    if not json_out:
        state = "interrupted, resume with --resume" if result.interrupted else "done"
        typer.echo(f"{result.run_dir}: step {result.step} ({state}); held-out Chamfer-L2 {facts['val_chamfer']}")
