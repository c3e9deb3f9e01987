"""Synthesise grasps on one object: batches of candidates -> optimise -> close the fingers
(`fitting.close`) -> filter -> keep.

Shape letters: B candidates per batch, T target points per object, M accepted grasps.

Per object, T target points are spread over the surface (FPS over its 2048-point sample);
candidate k of the object aims at target k mod T with grasp type (k // T) mod 3, so every
target gets tried before any is tried twice and the accepted set covers the surface. Batches
run until `grasps_per_object` are accepted or `max_candidates_factor` x that many candidates
have been tried. A batch's hands are initialised together; a batch expected to be the
object's last is optimised in two parts (`optimise_chunks`), the second only if needed.
All randomness of an object comes from a generator seeded by (seed, object id, batch
number): an object's result does not depend on sharding or on what ran before, which is
what makes a resumed run (`synth.run`) give the same accepted set.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from regiongrasp_cli.fitting.close import CloseConfig, close_fingers
from regiongrasp_cli.fitting.energies import EnergyWeights
from regiongrasp_cli.fitting.optimise import OptimConfig, optimise_grasps
from regiongrasp_cli.dataset.format import concat, empty_arrays
from regiongrasp_cli.synth.filters import QUALITY_NAMES, FilterConfig, GraspQuality, check_grasp
from regiongrasp_cli.synth.holding import ObjectHolding, stored_hand
from regiongrasp_cli.synth.init import InitConfig, initial_grasps


@dataclass(frozen=True)
class SynthConfig:
    """grasps_per_object : M wanted per object; targets_per_object : T distinct thumb
    targets; batch_size : B; max_candidates_factor : give up on an object after this many
    candidates per wanted grasp; region_size : condition-region patches; seed; simulate :
    run the grip test (False skips it and counts it passed: only for tests and quick
    looks; the CLI always simulates); closing : run the closing phase after the
    optimisation (`fitting.close`, settings `close`); betas_std : hand shape variation: each
    candidate's shape coefficients are drawn from N(0, betas_std^2), clipped to
    +-2 betas_std, for every coefficient of the hand's shape space (kept fixed while it is
    optimised, stored in the `betas` column); 0 keeps the template hand (betas all 0);
    give_up_after : stop an object that has no accepted grasp after this many candidates (0:
    only `max_candidates_factor` stops it; in v3's first 13 objects the three that ended
    with none had none after 64 either, while every other object had its first within 32)."""

    grasps_per_object: int = 40
    targets_per_object: int = 32
    batch_size: int = 32
    max_candidates_factor: int = 4
    region_size: int = 16
    seed: int = 0
    simulate: bool = True
    betas_std: float = 0.0
    closing: bool = True
    give_up_after: int = 0
    close: CloseConfig = field(default_factory=CloseConfig)
    weights: EnergyWeights = field(default_factory=EnergyWeights)
    init: InitConfig = field(default_factory=InitConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    filters: FilterConfig = field(default_factory=FilterConfig)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class NewRegions:
    """Grasps on thumb regions an earlier run of the same config left without one
    (`synth.regions`): have, the sample anchors that already have a grasp (never aimed at);
    wanted, how many new distinct anchors to reach, one accepted grasp each."""

    have: frozenset
    wanted: int

    def targets(self, scene, config: "SynthConfig") -> np.ndarray:
        """(T',) anchors to aim at: the farthest-point targets past the earlier run's first
        `targets_per_object` (spread between those) first, then that run's targets left
        without a grasp; none of `have`."""
        t = config.targets_per_object
        fps = scene.target_ids(t + len(self.have) + 2 * self.wanted)
        order = np.concatenate([fps[t:], fps[:t]])
        return order[~np.isin(order, np.fromiter(self.have, np.int64, len(self.have)))]


def config_from_dict(d: dict) -> "SynthConfig":
    """The SynthConfig a settings.json's "config" records (`SynthConfig.as_dict`); options it
    lacks take their defaults, and an option this version does not know is an InputError."""
    import dataclasses

    from regiongrasp_cli.errors import InputError

    def build(cls, values: dict, where: str):
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - set(fields))
        if unknown:
            raise InputError(f"settings.json: unknown synth option {where}{unknown[0]}")
        kw = {}
        for name, value in values.items():
            sub = fields[name].default_factory if fields[name].default_factory is not dataclasses.MISSING else None
            kw[name] = build(type(sub()), value, f"{where}{name}.") if sub is not None and isinstance(value, dict) else value
        return cls(**kw)

    return build(SynthConfig, dict(d), "")


@dataclass(frozen=True, eq=False)
class ObjectResult:
    """accepted : dataset columns (see `dataset.format`) of the accepted grasps; candidates :
    `q_<name>` columns and `failed` (str) of every candidate tried; seconds: wall time;
    optim_seconds: of which in the optimiser."""

    accepted: dict
    candidates: dict
    seconds: float
    optim_seconds: float


def object_seed(seed: int, object_id: str, batch: int) -> int:
    """A 63-bit seed from (run seed, object id, batch number), stable across machines."""
    h = hashlib.sha256(f"{seed}:{object_id}:{batch}".encode()).digest()
    return int.from_bytes(h[:8], "little") & ((1 << 63) - 1)


def candidate_betas(hand, config: SynthConfig, object_id: str, batch: int, bsz: int) -> torch.Tensor | None:
    """Shape coefficients (bsz, K) for a batch's candidates, or None (template hand) when
    `config.betas_std` is 0 or the hand has no shape space. Drawn from a generator of their
    own (seeded by run seed, object id and batch), so turning shape variation on leaves the
    placements' random draws as they were."""
    k = int(getattr(hand, "num_betas", 0))
    if config.betas_std <= 0 or k == 0:
        return None
    gen = torch.Generator().manual_seed(object_seed(config.seed, f"{object_id}:betas", batch))
    b = config.betas_std * torch.randn((bsz, k), generator=gen)
    return b.clamp(-2 * config.betas_std, 2 * config.betas_std)


def betas_column(betas: torch.Tensor | None, idx: list[int], width: int = 10) -> np.ndarray:
    """The dataset's `betas (M, 10)` column for the kept candidates idx (zeros for None)."""
    out = np.zeros((len(idx), width), np.float32)
    if betas is not None:
        b = betas[idx].numpy()
        out[:, : b.shape[1]] = b[:, :width]
    return out


OPTIM_CHUNK = 16


def optimise_chunks(bsz: int, first: int, chunk: int = OPTIM_CHUNK) -> list[tuple[int, int]]:
    """[lo, hi) ranges for optimising a batch of bsz candidates: [(0, first), (first, bsz)]
    when both parts hold at least `chunk` hands, else the whole batch at once.

    The optimiser's hands are independent (the batch loss is a sum of per-hand energies,
    and measured bit for bit: 32 hands optimised together or as 4 x 8 gave identical
    parameters and energies), so optimising a batch in two parts, the second only when the
    first did not fill the object's quota, gives the same candidates, values and accepted
    set while skipping hands that would never be checked. Two parts of 16 cost more than 32
    at once (measured on jar-0000, 100 steps, one thread, 3 runs each: 3.70-3.88 s vs
    3.13-3.45 s), so the batch is split only where the first part is expected to be enough
    (`first`: the hands expected to be needed, see `synthesise_object`)."""
    if first >= chunk and bsz - first >= chunk:
        return [(0, first), (first, bsz)]
    return [(0, bsz)]


def synthesise_object(scene, hand, parts, config: SynthConfig = SynthConfig(), on_batch=None,
                      new_regions: NewRegions | None = None) -> ObjectResult:
    """Synthesise up to `config.grasps_per_object` accepted grasps on one object.

    scene: `fitting.scene.Scene`; hand: `fitting.hand.FitHand`; parts: the object's convex
    parts (pybullet); on_batch(accepted_so_far, tried_so_far) is called after each batch.
    new_regions: instead, up to `new_regions.wanted` grasps on as many anchors the earlier
    run lacks (`NewRegions.targets`, one grasp each, a target leaving the cycle once it has
    one; at most max(max_candidates_factor x wanted, give_up_after) candidates), from
    generators seeded apart from the earlier run's.
    """
    t0 = time.perf_counter()
    optim_s = 0.0
    m = config.grasps_per_object if new_regions is None else new_regions.wanted
    targets = scene.target_ids(config.targets_per_object) if new_regions is None else new_regions.targets(scene, config)
    salt = "" if new_regions is None else ":regions"
    covered: set[int] = set()  # with new_regions: the targets that got their grasp
    ntypes = len(hand.grasp_types)
    regions: dict[int, np.ndarray] = {}
    accepted = [empty_arrays(QUALITY_NAMES)]
    n_acc = 0
    cand_q: list[GraspQuality] = []
    holding = ObjectHolding.build(scene.object_id, scene.mesh, parts, hand.model, sdf=scene.sdf)
    max_cand = config.max_candidates_factor * m
    if new_regions is not None:
        max_cand = max(max_cand, config.give_up_after)
    batch = 0
    start = 0  # candidates optimised so far
    while n_acc < m and start < max_cand and not (config.give_up_after and n_acc == 0 and start >= config.give_up_after):
        if new_regions is not None:
            targets = targets[~np.isin(targets, list(covered))]
            if len(targets) == 0:
                break
        gen = torch.Generator().manual_seed(object_seed(config.seed, scene.object_id + salt, batch))
        # Optimise no more hands than needed: at the acceptance seen so far (at least 25%),
        # twice the expected need, within [4, batch_size]. Deterministic given the results,
        # so a resumed run makes the same choices.
        rate = max(n_acc / len(cand_q), 0.25) if cand_q else 0.25
        bsz = int(min(config.batch_size, max(4, np.ceil(2.0 * (m - n_acc) / rate))))
        k = torch.arange(start, start + bsz)
        start += bsz
        tid = targets[(k % len(targets)).numpy()]
        gtype = (k // len(targets)) % ntypes
        target = torch.as_tensor(scene.sample_points[tid])
        normal = torch.as_tensor(scene.sample_normals[tid])
        betas = candidate_betas(hand, config, scene.object_id + salt, batch, bsz)  # (B, K) or None
        ini = initial_grasps(hand, scene.sdf, scene.centre, target, normal, gtype, gen, config.init, betas)
        prior = hand.type_poses[gtype]
        sealed = hand.sealed_faces.numpy()
        keep = []  # (candidate index in the batch, quality, global_orient, hand_pose, transl)
        # hands expected to be needed: at the acceptance seen so far, or 50 % before any
        # (measured over the bench's first 4 objects at 8 grasps each: 32 of 65)
        split_rate = max(n_acc / len(cand_q), 0.25) if cand_q else 0.5
        for lo, hi in optimise_chunks(bsz, int(np.ceil((m - n_acc) / split_rate))):
            if n_acc + len(keep) >= m:
                break  # the rest of the batch would never be checked: not optimised
            c = slice(lo, hi)
            cb = None if betas is None else betas[c]
            res = optimise_grasps(hand, scene, ini.global_orient[c], ini.hand_pose[c], ini.transl[c], target[c],
                                  normal[c], prior[c], config.weights, config.optim, cb)
            optim_s += res.seconds
            pose = res.hand_pose
            if config.closing:
                pose = close_fingers(hand, scene.sdf, res.global_orient, pose, res.transl, cb, config.close).hand_pose
            with torch.no_grad():
                out = hand.model(global_orient=res.global_orient, hand_pose=pose, betas=cb, transl=res.transl)
                jv = hand.limit_fn(pose).numpy()
                sp = hand.self_pen_fn(out.joints).numpy()
            # the columns as they would be stored; the filters see the hand posed from them
            # (`stored_hand`), so a re-check from the dataset gives the same verdict
            stored = {"global_orient": res.global_orient.numpy().astype(np.float32),
                      "hand_pose": pose.numpy().astype(np.float32),
                      "betas": betas_column(cb, list(range(hi - lo))),
                      "transl": res.transl.numpy().astype(np.float32)}
            for j in range(hi - lo):
                if n_acc + len(keep) >= m:
                    break
                i = lo + j
                a = int(tid[i])
                if a not in regions:
                    regions[a] = scene.region(a, config.region_size).point_ids
                v, t = stored_hand(hand.model, stored, j)
                q = check_grasp(v, t, float(jv[j]), float(sp[j]), scene, regions[a], hand.vertex_sets,
                                sealed, holding, config.filters, simulate=config.simulate)
                cand_q.append(q)
                if q.accepted and not (new_regions is not None and a in covered):
                    keep.append((i, q, res.global_orient[j], pose[j], res.transl[j]))
                    if new_regions is not None:
                        covered.add(a)
        if keep:
            idx = [k[0] for k in keep]
            cols = {
                "object_id": np.array([scene.object_id] * len(idx), dtype="<U64"),
                "global_orient": torch.stack([k[2] for k in keep]).numpy().astype(np.float32),
                "hand_pose": torch.stack([k[3] for k in keep]).numpy().astype(np.float32),
                "betas": betas_column(betas, idx),
                "transl": torch.stack([k[4] for k in keep]).numpy().astype(np.float32),
                "region_center": scene.sample_points[tid[idx]].astype(np.float32),
                "region_anchor": tid[idx].astype(np.int64),
                "region_size": np.full(len(idx), config.region_size, np.int64),
                "grasp_type": gtype[idx].numpy().astype(np.int64),
            }
            for name in QUALITY_NAMES:
                cols[f"q_{name}"] = np.array([k[1].values()[name] for k in keep], np.float32)
            accepted.append(cols)
            n_acc += len(idx)
        batch += 1
        if on_batch is not None:
            on_batch(n_acc, len(cand_q))
    holding.close()
    candidates = {f"q_{n}": np.array([q.values()[n] for q in cand_q], np.float32) for n in QUALITY_NAMES}
    candidates["failed"] = np.array([q.failed for q in cand_q], dtype="<U16")
    return ObjectResult(concat(accepted), candidates, time.perf_counter() - t0, optim_s)
