"""`regiongrasp train`: train RegionGrasp-CVAE on a grasp dataset folder, ObMan or GRAB."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import (
    config_overrides, exit_if_stopped, guarded, print_json, require_positive, set_torch_threads,
)
from regiongrasp_cli.cli._progress import Quiet, progress_bars


@guarded
def train(
    *,
    dataset: Annotated[str, typer.Option("--dataset", help="Grasp dataset folder (manifest.json + shards), or `obman` (with --obman-root) or `grab` (with --grab-root); these two need --hand mano.")],
    out: Annotated[Path, typer.Option("--out", help="Run folder: checkpoints, log.csv, config.toml, model.safetensors.")],
    config: Annotated[str, typer.Option("--config", help="Bundled config name (cpu, paper) or a TOML file.")] = "cpu",
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="Override a config key, e.g. --set model.o_enc.width=192 (repeatable).")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out from its latest checkpoint, exactly (with --max-steps N: extend it to N steps, finished or not).")] = False,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Seed (same as --set train.seed=N).")] = None,
    max_steps: Annotated[Optional[int], typer.Option("--max-steps", help="Stop after this many steps in total (positive).")] = None,
    hand: Annotated[Optional[str], typer.Option("--hand", help="Hand model: open (bundled) or mano.")] = None,
    mano_model: Annotated[Optional[Path], typer.Option("--mano-model", help="Path to MANO_RIGHT.pkl (with --hand mano).")] = None,
    obman_root: Annotated[Optional[Path], typer.Option("--obman-root", help="With --dataset obman: the folder holding train/ val/ test/ (each with meta/*.pkl).")] = None,
    obman_split: Annotated[str, typer.Option("--obman-split", help="With --dataset obman: train, val or test.")] = "train",
    shapenet_root: Annotated[Optional[Path], typer.Option("--shapenet-root", help="With --dataset obman: ShapeNetCore.v2 (CLASS/MODEL/models/model_normalized.obj); default: each meta file's obj_path.")] = None,
    grab_root: Annotated[Optional[Path], typer.Option("--grab-root", help="With --dataset grab: the folder holding grab/s1..s10/*.npz and tools/.")] = None,
    grab_frame_step: Annotated[int, typer.Option("--grab-frame-step", help="With --dataset grab: take every n-th frame of each sequence.")] = 10,
    device: Annotated[str, typer.Option("--device", help="auto, cpu or cuda.")] = "auto",
    threads: Annotated[Optional[int], typer.Option("--threads", help="CPU threads for torch (1 is often fastest on a busy shared machine).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")] = False,
    quiet: Quiet = False,
) -> None:
    """Train the model; checkpoints every train.checkpoint_every steps and on Ctrl-C / SIGTERM
    (then exits 130 / 143). A frozen O-Enc (cpu config) is the bundled pretrained one unless
    train.o_enc_init or train.init names another."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.limits import check_seed
    from regiongrasp_cli.train.config import load_config
    from regiongrasp_cli.train.handspec import load_hand_spec
    from regiongrasp_cli.train.loop import run_training

    set_torch_threads(threads)
    require_positive(max_steps, "--max-steps")
    if seed is not None:
        check_seed(seed)
    sets = config_overrides("train", overrides, seed, None if resume else max_steps)
    if hand is not None:
        sets.append(f'train.hand="{hand}"')
    if resume and sets:
        raise InputError("--resume continues with the run's own config; drop --set/--seed/--hand (--max-steps N extends it)")
    cfg = load_config(config, sets)
    if resume:
        from regiongrasp_cli.train.config import config_from_text, with_max_steps

        saved = out / "config.toml"
        if not saved.is_file():
            raise InputError(f"nothing to resume in {out} (no config.toml)")
        cfg = config_from_text(saved.read_text())
        if max_steps is not None:
            cfg = with_max_steps(cfg, "train", max_steps)
    from regiongrasp_cli.devices import resolve_device

    dev = resolve_device(device)
    if cfg.train.hand == "mano" and mano_model is None:
        raise InputError("--hand mano needs --mano-model PATH")
    folder = _dataset_folder(dataset, cfg, mano_model, obman_root=obman_root, obman_split=obman_split,
                             shapenet_root=shapenet_root, grab_root=grab_root, grab_frame_step=grab_frame_step)
    hand_spec = load_hand_spec(cfg.train.hand, cfg.model.h_enc.num_points, str(mano_model) if mano_model else None)
    with progress_bars(quiet) as bars:
        result = run_training(cfg, folder, out, resume=resume, hand=hand_spec, device=dev,
                              progress=bars.stage("train"), max_steps=max_steps if resume else None)
    facts = {"run_dir": str(result.run_dir), "step": result.step, "interrupted": result.interrupted,
             "best_val_cr": round(result.best_val_cr, 4) if result.best_val_cr >= 0 else None,
             "model": str(result.run_dir / "model.safetensors") if (result.run_dir / "model.safetensors").is_file() else None}
    if json_out:
        print_json(facts)
    exit_if_stopped(result.run_dir, result.step, result.stop_signal)
    if not json_out:
        state = "interrupted, resume with --resume" if result.interrupted else "done"
        typer.echo(f"{result.run_dir}: step {result.step} ({state}); best validation CR rate {facts['best_val_cr']}")


def _dataset_folder(dataset: str, cfg, mano_model: Optional[Path], **opts) -> Path:
    """The grasp dataset folder to train on: `dataset` itself, or ObMan / GRAB imported into
    the user cache (reused when the sources and settings are unchanged)."""
    from regiongrasp_cli.errors import InputError

    kind = dataset.lower()
    if kind not in ("obman", "grab"):
        for name in ("obman_root", "shapenet_root", "grab_root"):
            if opts[name] is not None:
                raise InputError(f"--{name.replace('_', '-')} goes with --dataset {name.split('_')[0]}")
        return Path(dataset)
    root = opts[f"{kind}_root"]
    if root is None:
        raise InputError(f"--dataset {kind} needs --{kind}-root DIR")
    if cfg.train.hand != "mano":
        raise InputError(f"--dataset {kind} holds MANO hands: add --hand mano --mano-model PATH")
    from regiongrasp_cli.hand import load_hand

    asset = load_hand("mano", mano_model=mano_model)
    common = dict(num_points=cfg.model.num_points, region_size=cfg.model.region_size, seed=cfg.train.object_seed)
    if kind == "obman":
        from regiongrasp_cli.train.obman import import_obman

        report = import_obman(root, asset, split=opts["obman_split"], shapenet_root=opts["shapenet_root"], **common)
    else:
        from regiongrasp_cli.train.grab import import_grab

        report = import_grab(root, asset, frame_step=opts["grab_frame_step"], **common)
    how = "reused" if report.reused else "imported"
    typer.echo(f"{kind}: {report.kept} grasps on {report.objects} objects from {report.read} files "
               f"({how}: {report.folder})", err=True)
    return report.folder
