"""`regiongrasp pretrain`: Point-MAE pretraining of O-Enc on object point clouds.

Each step takes a batch of objects, augments them (random rotation, per-axis scale, optional
translation; all from one seeded generator), groups patches, masks `mask_ratio` of them at
random and regresses the masked patches (Chamfer-L2). Checkpoints and resume work as in
`regiongrasp train`; the result is `o_enc.safetensors` (the whole Point-MAE, O-Enc under
`encoder.`), which `train.o_enc_init` loads.

Shapes: K objects, B batch, N points, G patches, S patch size.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.configs import to_toml
from regiongrasp_cli.model.mae import PointMAE, random_patch_mask
from regiongrasp_cli.model.weights import save_weights
from regiongrasp_cli.ops.rotations import random_rotations
from regiongrasp_cli.points.patches import group_patches
from regiongrasp_cli.train.checkpoint import load_checkpoint, restore_model_and_optimizer, save_checkpoint
from regiongrasp_cli.train.config import RunConfig
from regiongrasp_cli.train.run import (
    CsvLog, StepCallback, Stopper, check_diverged, check_extension, dist_info, lr_factor, open_run, step_note,
)

FIELDS = ["step", "epoch", "lr", "loss", "val_loss", "seconds"]
MESH_SUFFIXES = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf"}


@dataclass(frozen=True)
class PretrainResult:
    run_dir: Path
    step: int
    interrupted: bool
    last_losses: list[float]
    val_loss: float
    stop_signal: int = 0  # the signal (SIGINT / SIGTERM) that stopped the run, 0: none


def augment(points: torch.Tensor, generator: torch.Generator, scale: tuple[float, float], rotate: bool,
            translate: float) -> torch.Tensor:
    """points (B, N, 3) centred -> rotated, per-axis scaled, translated copies (B, N, 3)."""
    b = points.shape[0]
    if rotate:
        points = points @ random_rotations(b, generator).transpose(1, 2)
    s = scale[0] + (scale[1] - scale[0]) * torch.rand(b, 1, 3, generator=generator)
    points = points * s
    if translate > 0:
        points = points + translate * (2 * torch.rand(b, 1, 3, generator=generator) - 1)
    return points


def load_clouds(source: str | os.PathLike, num_points: int, seed: int = 0) -> tuple[list[str], np.ndarray]:
    """Object clouds (K, N, 3), centred, from a grasp dataset folder (its objects) or a folder
    of mesh files (resampled with `points.sample.sample_surface`)."""
    source = Path(source)
    if (source / "manifest.json").is_file():
        from regiongrasp_cli.dataset.format import read_grasp_dataset
        from regiongrasp_cli.train.dataset import object_clouds_loader

        data = read_grasp_dataset(source)
        loader = object_clouds_loader(source, data.manifest, num_points, seed)
        ids = sorted(set(data.arrays["object_id"].tolist()))
        clouds = np.stack([loader(i)[0] for i in ids])
    elif source.is_dir():
        import trimesh

        from regiongrasp_cli.points.sample import sample_surface

        files = sorted(p for p in source.rglob("*") if p.suffix.lower() in MESH_SUFFIXES)
        if not files:
            raise InputError(f"{source} holds no mesh files ({', '.join(sorted(MESH_SUFFIXES))})")
        ids = [str(p.relative_to(source)) for p in files]
        clouds = []
        for p in files:
            mesh = trimesh.load(p, force="mesh")
            if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
                raise InputError(f"{p} is not a triangle mesh")
            clouds.append(sample_surface(mesh, num_points=num_points, seed=seed).points)
        clouds = np.stack(clouds)
    else:
        raise InputError(f"{source} is neither a grasp dataset nor a folder of meshes")
    clouds = clouds - clouds.mean(axis=1, keepdims=True)
    return ids, clouds.astype(np.float32)


class Pretrainer:
    def __init__(self, config: RunConfig, clouds: np.ndarray, run_dir: str | os.PathLike, *,
                 progress: StepCallback | None = None,
                 source_hash: str = "", device: str | torch.device = "cpu"):
        self.config = config
        self.device = torch.device(device)
        pc = config.pretrain
        self.run_dir = Path(run_dir)
        self.rank, self.world = dist_info()
        self.progress = progress if self.rank == 0 else None
        k = len(clouds)
        rng = np.random.default_rng(pc.seed)
        order = rng.permutation(k)
        n_val = max(1, k // 20) if k >= 4 else 0
        self.val = torch.as_tensor(clouds[order[:n_val]]) if n_val else torch.as_tensor(clouds[order[:1]])
        self.train = torch.as_tensor(clouds[order[n_val:]])
        if len(self.train) < pc.batch_size * self.world:
            raise InputError(f"{len(self.train)} training objects are fewer than one batch of {pc.batch_size} x {self.world}")
        torch.manual_seed(pc.seed + self.rank)
        m = config.model
        self.model = PointMAE(m.o_enc.build(), m.o_enc.patch_size, pc.decoder_depth, pc.decoder_heads).to(self.device)
        self.net: nn.Module = self.model
        if self.world > 1:
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.net = nn.parallel.DistributedDataParallel(self.model, device_ids=ids)
        self.optimizer = torch.optim.AdamW(
            [{"params": list(self.model.parameters()), "lr": pc.lr, "base_lr": pc.lr}], weight_decay=pc.weight_decay)
        self.steps_per_epoch = len(self.train) // (pc.batch_size * self.world)
        self.total_steps = pc.max_steps or pc.epochs * self.steps_per_epoch
        self.gen = torch.Generator().manual_seed(pc.seed * 1000 + self.rank + 5)
        self.step = 0
        self.source_hash = source_hash

    def _step_loss(self, points: torch.Tensor, generator: torch.Generator, net: nn.Module) -> torch.Tensor:
        pc = self.config.pretrain
        # random draws on the CPU generator (reproducible anywhere), the maths on the device
        pts = augment(points, generator, (pc.scale_min, pc.scale_max), pc.rotate, pc.translate).to(self.device)
        patches = group_patches(pts, pc.num_patches, self.config.model.o_enc.patch_size)
        mask = random_patch_mask(len(pts), pc.num_patches, pc.mask_ratio, generator).to(self.device)
        return net(patches.neighborhoods, patches.centers, mask).loss

    def epoch_batches(self, epoch: int) -> list[torch.Tensor]:
        from torch.utils.data import DistributedSampler

        pc = self.config.pretrain
        sampler = DistributedSampler(range(len(self.train)), num_replicas=self.world, rank=self.rank,
                                     shuffle=True, seed=pc.seed, drop_last=True)
        sampler.set_epoch(epoch)
        order = torch.tensor(list(sampler), dtype=torch.long)
        bs = pc.batch_size
        return [order[i : i + bs] for i in range(0, len(order) - bs + 1, bs)]

    def train_step(self, rows: torch.Tensor) -> float:
        pc = self.config.pretrain
        self.model.train()
        f = lr_factor(self.step, pc.warmup_steps, self.total_steps, 0.01)
        for g in self.optimizer.param_groups:
            g["lr"] = g["base_lr"] * f
        loss = self._step_loss(self.train[rows], self.gen, self.net)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.model.parameters(), 1.0)
        self.optimizer.step()
        self.step += 1
        return float(loss.detach())

    @torch.no_grad()
    def validate(self) -> float:
        """Chamfer loss on the held-out objects with fixed augmentation and masks."""
        self.model.eval()
        g = torch.Generator().manual_seed(4321)
        return float(self._step_loss(self.val, g, self.model))

    def metadata(self) -> dict[str, str]:
        return {"config": to_toml(self.config), "holds": "PointMAE", "step": str(self.step),
                "objects_hash": self.source_hash, "mask_ratio": str(self.config.pretrain.mask_ratio)}

    def state(self) -> dict:
        return {"step": self.step, "optimizer": self.optimizer.state_dict(), "torch_rng": torch.get_rng_state(),
                "gen_rng": self.gen.get_state(), "config": to_toml(self.config), "world_size": self.world,
                "objects_hash": self.source_hash}

    def save(self) -> None:
        if self.rank == 0:
            save_checkpoint(self.run_dir, self.step, self.model.state_dict(), self.metadata(), self.state())

    def restore(self, path: Path) -> None:
        weights, _, state = load_checkpoint(path)
        if state.get("objects_hash") != self.source_hash:
            raise InputError(f"{path}: checkpoint was pretrained on other objects")
        restore_model_and_optimizer(path, self.model, self.optimizer, weights, state, "another config?")
        self.step = int(state["step"])
        torch.set_rng_state(state["torch_rng"])
        self.gen.set_state(state["gen_rng"])

    def fit(self, *, stop_after: int | None = None) -> PretrainResult:
        pc = self.config.pretrain
        self.run_dir.mkdir(parents=True, exist_ok=True)
        if self.rank == 0:
            (self.run_dir / "config.toml").write_text(to_toml(self.config))
        log = CsvLog(self.run_dir / "log.csv", self.step, FIELDS) if self.rank == 0 else None
        losses: list[float] = []
        start = self.step
        t0 = time.perf_counter()
        val = float("nan")
        if self.progress:
            self.progress(self.step, self.total_steps, "")
        with Stopper() as stopper:
            while self.step < self.total_steps:
                epoch, offset = divmod(self.step, self.steps_per_epoch)
                stop = False
                for rows in self.epoch_batches(epoch)[offset:]:
                    loss = self.train_step(rows)
                    losses.append(loss)
                    check_diverged("pretraining", self.step, loss, self.model, f"pretrain.lr ({pc.lr:g})")
                    val_text = ""
                    if pc.checkpoint_every and self.step % pc.checkpoint_every == 0:
                        val = self.validate()
                        val_text = f"{val:.6f}"
                        self.save()
                    if log and (self.step % pc.log_every == 0 or val_text):
                        log.write({"step": self.step, "epoch": epoch, "lr": f"{self.optimizer.param_groups[0]['lr']:.3e}",
                                   "loss": f"{loss:.6f}", "val_loss": val_text, "seconds": f"{time.perf_counter() - t0:.1f}"})
                    if self.progress:
                        self.progress(self.step, self.total_steps, step_note(loss))
                    stop = stopper.requested or (stop_after is not None and self.step - start >= stop_after)
                    if self.world > 1:
                        flag = torch.tensor([1.0 if stop else 0.0])
                        dist.all_reduce(flag)
                        stop = bool(flag.item() > 0)
                    if stop or self.step >= self.total_steps:
                        break
                if stop:
                    break
            interrupted, stop_signal = stopper.requested, stopper.signum
        val = self.validate()
        self.save()
        if self.rank == 0 and self.step >= self.total_steps:
            save_weights(self.run_dir / "o_enc.safetensors", self.model.state_dict(), {**self.metadata(), "val_loss": f"{val:.6f}"})
        return PretrainResult(self.run_dir, self.step, interrupted, losses, val, stop_signal)


def run_pretraining(config: RunConfig, source: str | os.PathLike, run_dir: str | os.PathLike, *,
                    resume: bool = False, progress: StepCallback | None = None, stop_after: int | None = None,
                    device: str = "cpu", max_steps: int | None = None) -> PretrainResult:
    """Load the clouds, build or restore a Pretrainer, and fit; `resume` and `max_steps` as in
    `loop.run_training` (on pretrain.max_steps), and `progress` too."""
    import hashlib

    run_dir = Path(run_dir)
    config, ckpt, device = open_run(config, run_dir, resume, device, section="pretrain", max_steps=max_steps)
    ids, clouds = load_clouds(source, config.model.num_points, config.train.object_seed)
    digest = hashlib.sha256(clouds.tobytes()).hexdigest()[:16]
    trainer = Pretrainer(config, clouds, run_dir, progress=progress, source_hash=digest, device=device)
    if ckpt is not None:
        trainer.restore(ckpt)
        check_extension(trainer.step, trainer.total_steps)
    return trainer.fit(stop_after=stop_after)
