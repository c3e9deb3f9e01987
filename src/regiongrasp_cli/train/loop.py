"""`regiongrasp train`: a plain PyTorch loop over a grasp dataset.

AdamW (parameter groups O-Enc / H-Enc / the rest; every trainable parameter in exactly one
group), linear warm-up then cosine decay, gradient clipping, CSV log, validation CR rate
(higher is better) for model selection, checkpoints every K steps and on SIGINT/SIGTERM,
`resume=True` continuing exactly (data order, RNG states, optimiser), DDP under torchrun.

Shapes: B batch, N object points, G patches, V hand vertices, Vh H-Enc points, L latent.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.distributed as dist
from torch import nn

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.metrics.contact import share_in_region
from regiongrasp_cli.configs import to_toml
from regiongrasp_cli.model.cvae import RegionGraspCVAE
from regiongrasp_cli.model.losses import (
    edge_l1, finger_contact_distance, kl_standard_normal, penetration_loss, pose_prior, region_distance, vertex_l1,
)
from regiongrasp_cli.model.weights import load_model_into, load_o_enc_into, save_weights
from regiongrasp_cli.ops.rotations import matrix_to_axis_angle
from regiongrasp_cli.train.augment import RotationAugment, rotate_batch
from regiongrasp_cli.train.checkpoint import load_checkpoint, restore_model_and_optimizer, save_checkpoint
from regiongrasp_cli.train.config import RunConfig
from regiongrasp_cli.train.dataset import TrainingSet, split_by_object
from regiongrasp_cli.train.handspec import HandSpec, pose_rotmats
from regiongrasp_cli.train.run import (
    CsvLog, StepCallback, Stopper, check_diverged, check_extension, dist_info, lr_factor, open_run, step_note,
)
from regiongrasp_cli.train.tokens import cached_tokens, load_bundled_o_enc

LOG_FIELDS = ["step", "epoch", "lr", "loss", "verts", "edges", "kl", "penetration", "prior_region", "prior_penetration", "prior_pose", "prior_contact", "val_cr", "seconds"]
VAL_SEED = 1234


@dataclass(frozen=True)
class TrainResult:
    run_dir: Path
    step: int
    interrupted: bool
    best_val_cr: float
    last_losses: list[float]  # the loss of every step this call ran
    stop_signal: int = 0  # the signal (SIGINT / SIGTERM) that stopped the run, 0: none


def param_groups(model: RegionGraspCVAE, config: RunConfig) -> list[dict]:
    """O-Enc, H-Enc and everything else, each with its learning rate. Frozen parameters are
    left out on purpose; every trainable parameter lands in exactly one group."""
    o = config.optim
    named = [(n, p) for n, p in model.named_parameters() if p.requires_grad]
    groups = {"o_enc": [], "h_enc": [], "rest": []}
    for name, p in named:
        key = name.split(".", 1)[0]
        groups[key if key in ("o_enc", "h_enc") else "rest"].append(p)
    lrs = {"o_enc": o.lr_o_enc, "h_enc": o.lr_h_enc, "rest": o.lr}
    out = [{"name": k, "params": v, "lr": lrs[k], "base_lr": lrs[k]} for k, v in groups.items() if v]
    assert sum(len(g["params"]) for g in out) == len(named)
    for g in out:
        if g["base_lr"] <= 0:
            raise InputError(f"config optim learning rate for {g['name']} must be positive (or freeze it)")
    return out


def condition_hit_rate(vertices: torch.Tensor, thumb_pulp: torch.Tensor, obj_points: torch.Tensor,
                       region_points: torch.Tensor) -> torch.Tensor:
    """The paper's CR per grasp (`metrics.contact.share_in_region`): of the object points
    nearest to the thumb-pulp vertices (a set), the fraction inside the condition region.

    vertices (B, V, 3), thumb_pulp (P,), obj_points (B, N, 3), region_points (B, N) bool -> (B,).
    """
    pulp = vertices[:, thumb_pulp]  # (B, P, 3)
    nearest = torch.cdist(pulp, obj_points).argmin(dim=-1).cpu().numpy()  # (B, P)
    region = region_points.cpu().numpy()
    rates = [share_in_region(picked, mask) for picked, mask in zip(nearest, region)]
    return torch.tensor(rates, dtype=torch.float32, device=vertices.device)


class Trainer:
    """Holds the model, the data and the state of one training run."""

    def __init__(self, config: RunConfig, data: TrainingSet, hand: HandSpec, run_dir: str | os.PathLike,
                 *, device: str | torch.device = "cpu", progress: StepCallback | None = None):
        self.config = config
        self.run_dir = Path(run_dir)
        self.device = torch.device(device)
        self.hand = hand
        self.rank, self.world = dist_info()
        self.progress = progress if self.rank == 0 else None
        tc = config.train
        if data.hand_id and data.hand_id != hand.hand_id:
            raise InputError(f"the dataset was made with hand {data.hand_id!r}, training uses {hand.hand_id!r}")
        if config.loss.prior_pose > 0 and not (hasattr(hand.model, "joint_axes") and hasattr(hand.model, "joint_limits")):
            raise InputError("config loss.prior_pose needs a hand layer with joint_axes and joint_limits")
        if config.loss.prior_contact > 0 and not hand.finger_tips:
            raise InputError("config loss.prior_contact needs the hand's fingertip vertex sets")
        train_ids, val_ids = split_by_object(data.objects.ids, tc.val_fraction, tc.seed)
        obj_names = [data.objects.ids[i] for i in data.object_index.tolist()]
        train_rows = torch.tensor([i for i, o in enumerate(obj_names) if o in train_ids], dtype=torch.long)
        val_rows = torch.tensor([i for i, o in enumerate(obj_names) if o in val_ids], dtype=torch.long)
        if len(val_rows) == 0:  # too few objects to hold any out: validate on training grasps
            val_rows = train_rows
        if len(train_rows) < tc.batch_size * self.world:
            raise InputError(f"{len(train_rows)} training grasps are fewer than one batch of {tc.batch_size} x {self.world}")
        g = torch.Generator().manual_seed(VAL_SEED)
        self.val_rows = val_rows[torch.randperm(len(val_rows), generator=g)[: tc.val_samples]]
        self.train_rows = train_rows
        self.data = data
        torch.manual_seed(tc.seed + self.rank)
        self.model = RegionGraspCVAE(config.model, num_betas=hand.num_betas).to(self.device)
        self.o_enc_source = ""
        if tc.init:  # the whole model from trained weights, e.g. the bundled ones
            self.o_enc_source = load_model_into(self.model, tc.init)
        if tc.o_enc_init:
            self.o_enc_source = load_o_enc_into(self.model.o_enc, tc.o_enc_init)
        # train.rotation: its own generator, so "none" leaves every other random draw as it was
        self.augment = RotationAugment(tc.rotation, len(data.objects.ids), tc.rotation_bank,
                                       seed=tc.seed * 1000 + self.rank + 29, bank_seed=tc.seed)
        self.obj_tokens: torch.Tensor | None = None  # (K, G, C) of a frozen O-Enc
        self.bank_tokens: torch.Tensor | None = None  # (K, Q, G, C): of the rotation bank's copies
        if tc.freeze_o_enc:
            if not config.model.condition_net:
                raise InputError("config train.freeze_o_enc needs model.condition_net = true")
            if not tc.o_enc_init and not tc.init:  # never a frozen random O-Enc
                self.o_enc_source = load_bundled_o_enc(self.model)
            for p in self.model.o_enc.parameters():
                p.requires_grad_(False)
            self._cache_tokens()
        self.net: nn.Module = self.model
        if self.world > 1:
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.net = nn.parallel.DistributedDataParallel(self.model, device_ids=ids)
        self.optimizer = torch.optim.AdamW(param_groups(self.model, config), betas=config.optim.betas,
                                           weight_decay=config.optim.weight_decay)
        self.steps_per_epoch = len(train_rows) // (tc.batch_size * self.world)
        self.total_steps = tc.max_steps or tc.epochs * self.steps_per_epoch
        self.noise_gen = torch.Generator().manual_seed(tc.seed * 1000 + self.rank + 17)
        self.step = 0
        self.best_val_cr = -1.0
        self.hand.model.to(self.device)
        self.edges = hand.edges.to(self.device)

    # --- set-up helpers -------------------------------------------------------------------
    def _cache_tokens(self) -> None:
        """Frozen O-Enc: its tokens once per object, and per copy of the rotation bank."""
        self.obj_tokens = cached_tokens(self.model, self.data.objects, self.device)
        if self.augment.bank_rotations is not None:
            self.bank_tokens = cached_tokens(self.model, self.data.objects, self.device, self.augment.bank_rotations)

    def metadata(self) -> dict[str, str]:
        return {
            "config": to_toml(self.config), "hand_id": self.hand.hand_id, "dataset_hash": self.data.dataset_hash,
            "step": str(self.step), "holds": "RegionGraspCVAE", "o_enc_init": self.o_enc_source,
            "num_betas": str(self.hand.num_betas), "hand_point_idx": ",".join(map(str, self.hand.point_idx.tolist())),
        }

    # --- one batch --------------------------------------------------------------------------
    def _batch(self, rows: torch.Tensor, augment: bool = False) -> dict:
        """The tensors of grasps `rows` (B,) on the device, with the ground-truth hand; with
        `augment`, each sample turned by a rotation of `train.rotation` (none: as stored)."""
        b = {k: v.to(self.device) for k, v in self.data.batch(rows).items()}
        turned, slot = augment and self.augment.active, None
        if turned:
            rot, slot = self.augment.draw(b["object_index"])
            b = rotate_batch(b, rot.to(self.device), self.hand)
        with torch.no_grad():
            rot = pose_rotmats(b["global_orient"], b["hand_pose"])
            b["gt_vertices"] = self.hand.vertices(rot, b["betas"], b["transl"])
        b["hand_points"] = b["gt_vertices"][:, self.hand.point_idx.to(self.device)]
        b["obj_tokens"] = None if self.obj_tokens is None else self.obj_tokens[b["object_index"]]
        if turned and self.obj_tokens is not None:  # a frozen O-Enc: the turned copy's tokens
            if slot is not None:
                b["obj_tokens"] = self.bank_tokens[b["object_index"], slot.to(self.device)]
            else:
                with torch.no_grad():
                    b["obj_tokens"] = self.model.object_tokens(b["neighborhoods"], b["centers"])
        return b

    def losses(self, b: dict) -> dict[str, torch.Tensor]:
        lc = self.config.loss
        noise = torch.randn(len(b["transl"]), self.model.latent_dim, generator=self.noise_gen).to(self.device)
        prior_terms = any(w > 0 for w in (lc.prior_region, lc.prior_penetration, lc.prior_pose, lc.prior_contact))
        prior_noise = None
        if prior_terms:
            prior_noise = torch.randn(len(b["transl"]), self.model.latent_dim, generator=self.noise_gen).to(self.device)
        out = self.net(b["obj_points"], b["neighborhoods"], b["centers"], b["region_mask"], b["region_points"],
                       b["hand_points"], noise, b["obj_tokens"], prior_noise)
        pred = self.hand.vertices(out.hand.rotmats, out.hand.betas, out.hand.transl)
        verts = vertex_l1(pred, b["gt_vertices"])
        edges = edge_l1(pred, b["gt_vertices"], self.edges)
        kl = kl_standard_normal(out.mean, out.logvar)
        parts = {"verts": verts, "edges": edges, "kl": kl}
        loss = lc.verts * verts + lc.edges * edges + lc.kl_at(self.step) * kl
        idx = self.hand.point_idx.to(self.device)
        if lc.penetration > 0:
            parts["penetration"] = penetration_loss(pred[:, idx], b["obj_points"], b["obj_normals"])
            loss = loss + lc.penetration * parts["penetration"]
        if prior_terms:
            # Terms on a prior sample (what `generate` decodes): the reconstruction alone lets the
            # decoder take the thumb's place from the posterior code. The region term alone (v6,
            # v8 in the model card) reached the region through crumpled hands, extreme betas and
            # hands inside the object; the penetration and pose terms hold the sample to a hand.
            h = out.prior_hand
            prior_verts = self.hand.vertices(h.rotmats, h.betas, h.transl)
            if lc.prior_region > 0:
                pulp = prior_verts[:, self.hand.thumb_pulp.to(self.device)]
                parts["prior_region"] = region_distance(pulp, b["obj_points"], b["region_points"]).mean()
                loss = loss + lc.prior_region * parts["prior_region"]
            if lc.prior_penetration > 0:
                parts["prior_penetration"] = penetration_loss(prior_verts[:, idx], b["obj_points"], b["obj_normals"])
                loss = loss + lc.prior_penetration * parts["prior_penetration"]
            if lc.prior_pose > 0:
                hm = self.hand.model
                pose = matrix_to_axis_angle(h.rotmats[:, 1:]).flatten(1)  # (B, 45)
                parts["prior_pose"] = pose_prior(pose, hm.joint_axes, hm.joint_limits, h.betas).mean()
                loss = loss + lc.prior_pose * parts["prior_pose"]
            if lc.prior_contact > 0:
                tips = [t.to(self.device) for t in self.hand.finger_tips]
                parts["prior_contact"] = finger_contact_distance(prior_verts, b["obj_points"], tips).mean()
                loss = loss + lc.prior_contact * parts["prior_contact"]
        return {"loss": loss, **parts}

    def train_step(self, rows: torch.Tensor) -> dict[str, float]:
        self.model.train()
        if self.obj_tokens is not None:
            self.model.o_enc.eval()
        factor = lr_factor(self.step, self.config.optim.warmup_steps, self.total_steps, self.config.optim.min_lr_ratio)
        for g in self.optimizer.param_groups:
            g["lr"] = g["base_lr"] * factor
        parts = self.losses(self._batch(rows, augment=True))
        self.optimizer.zero_grad(set_to_none=True)
        parts["loss"].backward()
        if self.config.optim.grad_clip > 0:
            nn.utils.clip_grad_norm_(self.model.parameters(), self.config.optim.grad_clip)
        self.optimizer.step()
        self.step += 1
        out = {k: float(v.detach()) for k, v in parts.items()}
        out["lr"] = self.optimizer.param_groups[0]["lr"]
        return out

    @torch.no_grad()
    def validate(self) -> float:
        """Mean CR rate of one prior sample per validation grasp (fixed noise: comparable
        across steps and runs)."""
        self.model.eval()
        g = torch.Generator().manual_seed(VAL_SEED)
        rates = []
        bs = max(1, self.config.train.batch_size)
        for i in range(0, len(self.val_rows), bs):
            rows = self.val_rows[i : i + bs]
            b = self._batch(rows)
            noise = torch.randn(len(rows), self.model.latent_dim, generator=g).to(self.device)
            hand = self.model.sample(b["obj_points"], b["neighborhoods"], b["centers"], b["region_mask"],
                                     b["region_points"], noise, b["obj_tokens"])
            verts = self.hand.vertices(hand.rotmats, hand.betas, hand.transl)
            rates.append(condition_hit_rate(verts, self.hand.thumb_pulp.to(self.device), b["obj_points"], b["region_points"]))
        return float(torch.cat(rates).mean()) if rates else float("nan")

    # --- data order ---------------------------------------------------------------------------
    def epoch_batches(self, epoch: int) -> list[torch.Tensor]:
        """This rank's batches of `epoch`: a DistributedSampler permutation, cut into batches."""
        from torch.utils.data import DistributedSampler

        sampler = DistributedSampler(range(len(self.train_rows)), num_replicas=self.world, rank=self.rank,
                                     shuffle=True, seed=self.config.train.seed, drop_last=True)
        sampler.set_epoch(epoch)
        order = torch.tensor(list(sampler), dtype=torch.long)
        bs = self.config.train.batch_size
        return [self.train_rows[order[i : i + bs]] for i in range(0, len(order) - bs + 1, bs)]

    # --- state ----------------------------------------------------------------------------------
    def trainer_state(self) -> dict:
        return {
            "step": self.step, "best_val_cr": self.best_val_cr, "optimizer": self.optimizer.state_dict(),
            "torch_rng": torch.get_rng_state(), "noise_rng": self.noise_gen.get_state(),
            "augment_rng": self.augment.generator.get_state(),
            "config": to_toml(self.config), "dataset_hash": self.data.dataset_hash, "world_size": self.world,
        }

    def save(self) -> Path | None:
        if self.rank != 0:
            return None
        return save_checkpoint(self.run_dir, self.step, self.model.state_dict(), self.metadata(), self.trainer_state())

    def restore(self, path: Path) -> None:
        weights, _, state = load_checkpoint(path)
        if state.get("dataset_hash") != self.data.dataset_hash:
            raise InputError(f"{path}: checkpoint was trained on dataset {state.get('dataset_hash')}, this one is {self.data.dataset_hash}")
        if state.get("world_size", 1) != self.world:
            raise InputError(f"{path}: checkpoint ran on {state.get('world_size')} processes, this run has {self.world}")
        restore_model_and_optimizer(path, self.model, self.optimizer, weights, state, "another config or hand model?")
        self.step = int(state["step"])
        self.best_val_cr = float(state["best_val_cr"])
        torch.set_rng_state(state["torch_rng"])
        self.noise_gen.set_state(state["noise_rng"])
        if "augment_rng" in state:  # checkpoints from before train.rotation have none
            self.augment.generator.set_state(state["augment_rng"])
        if self.obj_tokens is not None:
            self._cache_tokens()

    # --- the loop -------------------------------------------------------------------------------
    def fit(self, *, stop_after: int | None = None) -> TrainResult:
        """Train until total_steps (or `stop_after` more steps, or a signal); checkpoint on exit."""
        tc = self.config.train
        self.run_dir.mkdir(parents=True, exist_ok=True)
        if self.rank == 0:
            (self.run_dir / "config.toml").write_text(to_toml(self.config))
        log = CsvLog(self.run_dir / "log.csv", self.step, LOG_FIELDS) if self.rank == 0 else None
        losses: list[float] = []
        start_step = self.step
        t0 = time.perf_counter()
        if self.progress:
            self.progress(self.step, self.total_steps, "")
        with Stopper() as stopper:
            while self.step < self.total_steps:
                epoch, offset = divmod(self.step, self.steps_per_epoch)
                for rows in self.epoch_batches(epoch)[offset:]:
                    parts = self.train_step(rows)
                    losses.append(parts["loss"])
                    o = self.config.optim
                    check_diverged("training", self.step, parts["loss"], self.model, f"the learning rates (optim.lr "
                                   f"{o.lr:g}, optim.lr_o_enc {o.lr_o_enc:g}, optim.lr_h_enc {o.lr_h_enc:g})")
                    val_cr = ""
                    if tc.val_every and self.step % tc.val_every == 0:
                        cr = self.validate()
                        val_cr = f"{cr:.4f}"
                        if cr > self.best_val_cr and self.rank == 0:
                            self.best_val_cr = cr
                            save_weights(self.run_dir / "best.safetensors", self.model.state_dict(),
                                         {**self.metadata(), "val_cr": f"{cr:.4f}"})
                    if log and (self.step % tc.log_every == 0 or val_cr):
                        log.write({"step": self.step, "epoch": epoch, "lr": f"{parts['lr']:.3e}", "loss": f"{parts['loss']:.6f}",
                                   "verts": f"{parts['verts']:.6f}", "edges": f"{parts['edges']:.6f}", "kl": f"{parts['kl']:.4f}",
                                   "penetration": f"{parts['penetration']:.6f}" if "penetration" in parts else "",
                                   **{k: f"{parts[k]:.6f}" if k in parts else "" for k in ("prior_region", "prior_penetration", "prior_pose", "prior_contact")},
                                   "val_cr": val_cr, "seconds": f"{time.perf_counter() - t0:.1f}"})
                    if self.progress:
                        self.progress(self.step, self.total_steps, step_note(parts["loss"], self.best_val_cr))
                    if tc.checkpoint_every and self.step % tc.checkpoint_every == 0:
                        self.save()
                    stop = stopper.requested or (stop_after is not None and self.step - start_step >= stop_after)
                    if self.world > 1:  # every rank stops at the same step
                        flag = torch.tensor([1.0 if stop else 0.0])
                        dist.all_reduce(flag)
                        stop = bool(flag.item() > 0)
                    if stop or self.step >= self.total_steps:
                        break
                else:
                    continue
                break
            interrupted, stop_signal = stopper.requested, stopper.signum
        self.save()
        if self.rank == 0 and self.step >= self.total_steps:
            if tc.val_every:
                cr = self.validate()
                if cr > self.best_val_cr:
                    self.best_val_cr = cr
                    save_weights(self.run_dir / "best.safetensors", self.model.state_dict(), {**self.metadata(), "val_cr": f"{cr:.4f}"})
            save_weights(self.run_dir / "model.safetensors", self.model.state_dict(), self.metadata())
        return TrainResult(self.run_dir, self.step, interrupted, self.best_val_cr, losses, stop_signal)


def run_training(config: RunConfig, dataset_dir: str | os.PathLike, run_dir: str | os.PathLike, *,
                 resume: bool = False, hand: HandSpec | None = None, region_fn=None, object_loader=None,
                 device: str = "cpu", progress: StepCallback | None = None, stop_after: int | None = None,
                 max_steps: int | None = None) -> TrainResult:
    """Load data, build or restore a Trainer, and fit. `resume=True` takes the run folder's
    config and latest checkpoint; `max_steps` replaces train.max_steps (with `resume`: extends
    the run, finished or not; the cosine schedule then spans the new total); progress(step,
    total, note) after each step (`train.run.StepCallback`)."""
    from regiongrasp_cli.train.dataset import default_region_fn, load_training_data
    from regiongrasp_cli.train.handspec import load_hand_spec

    run_dir = Path(run_dir)
    config, ckpt, device = open_run(config, run_dir, resume, device, section="train", max_steps=max_steps)
    m = config.model
    hand = hand or load_hand_spec(config.train.hand, m.h_enc.num_points)
    data = load_training_data(dataset_dir, num_points=m.num_points, num_patches=m.o_enc.num_patches,
                              patch_size=m.o_enc.patch_size, region_size=m.region_size,
                              object_seed=config.train.object_seed,
                              region_fn=region_fn or default_region_fn, object_loader=object_loader)
    trainer = Trainer(config, data, hand, run_dir, device=device, progress=progress)
    if ckpt is not None:
        trainer.restore(ckpt)
        check_extension(trainer.step, trainer.total_steps)
    return trainer.fit(stop_after=stop_after)
