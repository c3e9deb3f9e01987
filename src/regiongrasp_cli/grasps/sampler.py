"""A trained RegionGrasp-CVAE and its hand layer, loaded once, sampling grasps for any object.

    sampler = GraspSampler.load(weights_path)           # safetensors + config in its metadata
    grasps = sampler.sample(obj, region, num_grasps=20, seed=0)

The condition z_c is computed once per object and region; the K latent samples decode in
batches of `GraspSampler.decode_batch`, and the hand layer turns the decoded rotations (fed in as matrices) into vertices.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regiongrasp_cli.devices import resolve_device
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.resources import default_weights_path

NUM_BETAS_OUT = 10  # the MANO layout writes 10 betas whatever the hand's shape space


@dataclass(frozen=True)
class SampledHands:
    """K decoded grasps in the model frame. rotmats (K, 16, 3, 3); transl (K, 3) metres;
    betas (K, 10) zero-padded; vertices (K, V, 3) metres."""

    rotmats: np.ndarray
    transl: np.ndarray
    betas: np.ndarray
    vertices: np.ndarray

    def axis_angle(self) -> tuple[np.ndarray, np.ndarray]:
        """The rotations as the files store them: global_orient (K, 3), hand_pose (K, 45),
        float32 axis-angle."""
        import torch

        from regiongrasp_cli.ops.rotations import matrix_to_axis_angle

        aa = matrix_to_axis_angle(torch.as_tensor(self.rotmats, dtype=torch.float64)).numpy()  # (K, 16, 3)
        return aa[:, 0].astype(np.float32), aa[:, 1:].reshape(len(aa), 45).astype(np.float32)


def _to_numpy(rotmats, transl, betas, vertices) -> tuple[np.ndarray, ...]:
    """One decoded batch as SampledHands' arrays (betas zero-padded to NUM_BETAS_OUT)."""
    betas_out = np.zeros((len(transl), NUM_BETAS_OUT), dtype=np.float32)
    if betas is not None:
        betas_out[:, : betas.shape[1]] = betas.cpu().numpy()
    return rotmats.cpu().numpy(), transl.cpu().numpy(), betas_out, vertices.cpu().numpy()


class GraspSampler:
    """Holds the network (eval mode), its model config, and the hand layer it was trained with.
    With open-hand weights and hand="mano", `fit_to` is the MANO asset the grasps are fitted to
    (`grasps.to_mano`); the sampler itself works with the open hand.

    `decode_batch` latent samples are decoded (and posed) at a time, so `-n 1000` needs the
    working memory of one batch; the noise is drawn for all K at once, so the grasps do not
    depend on the batch size."""

    decode_batch = 128

    def __init__(self, model, config, hand_model, asset, metadata: dict, device: str = "cpu",
                 hand_point_idx: np.ndarray | None = None, fit_to=None):
        self.model = model
        self.fit_to = fit_to  # the HandAsset (MANO) each grasp is fitted to after sampling, or None
        self.hand_point_idx = hand_point_idx  # (Vh,) the vertices the H-Enc saw in training, or None
        self.config = config
        self.hand_model = hand_model
        self.asset = asset
        self.metadata = metadata
        self.device = device

    @classmethod
    def load(cls, weights: str | Path | None = None, *, hand: str = "open", mano_model: str | None = None,
             device: str = "auto") -> "GraspSampler":
        """Read weights (default: the bundled ones) and build the matching hand layer."""
        from regiongrasp_cli.hand import HandModel, load_hand
        from regiongrasp_cli.model.load import load_trained

        path = Path(weights) if weights is not None else default_weights_path()
        device = resolve_device(device)
        trained = load_trained(path, device=device)
        from regiongrasp_cli.hand.asset import OPEN_HAND_ID

        asset = load_hand(hand, mano_model=mano_model) if hand == "mano" else load_hand(hand)
        fit_to = None
        if hand == "mano" and trained.hand_id == OPEN_HAND_ID:
            # Open-hand weights: sample the open hand, then fit MANO to each grasp (`grasps.to_mano`).
            fit_to, asset = asset, load_hand("open")
        if trained.hand_id and trained.hand_id != asset.hand_id:
            raise InputError(f"{path.name} was trained for hand {trained.hand_id!r}, not {asset.hand_id!r}; use matching --weights/--hand")
        hand_model = HandModel(asset).to(device)
        idx = trained.hand_point_idx.numpy() if len(trained.hand_point_idx) else None
        return cls(trained.model, trained.config, hand_model, asset, trained.metadata, device, idx, fit_to)

    def _object_tensors(self, obj, region):
        import torch

        points = torch.as_tensor(obj.points_model, device=self.device)[None]  # (1, N, 3)
        center_idx = torch.as_tensor(obj.center_idx, device=self.device)
        patch_idx = torch.as_tensor(obj.patch_idx, device=self.device)
        centers = points[:, center_idx]  # (1, G, 3)
        neighborhoods = points[:, patch_idx] - centers[:, :, None, :]  # (1, G, S, 3)
        mask = torch.as_tensor(region.mask, device=self.device)[None]
        region_points = torch.zeros(1, points.shape[1], dtype=torch.bool, device=self.device)
        region_points[0, torch.as_tensor(region.point_ids, device=self.device)] = True
        return points, neighborhoods, centers, mask, region_points

    def check_object(self, obj, region) -> None:
        m = self.config
        if len(obj.sample.points) != m.num_points:
            raise InputError(f"these weights expect --num-points {m.num_points}, got {len(obj.sample.points)}")
        if len(obj.center_idx) != m.o_enc.num_patches or obj.patch_idx.shape[1] != m.o_enc.patch_size:
            raise InputError("the object's patches do not match the weights' config")

    def _turned_back(self, rot, rotmats, betas, vertices):
        """Hands decoded in the frame turned by rot (3, 3) moved back by its inverse: the root
        rotation becomes rot^T @ R_root, and the translation the one that lays the hand so posed
        (at zero translation) on the turned-back vertices (their mean offset; the hand layer
        turns about its root joint, not the origin). -> rotmats, transl (B, 3), vertices."""
        import torch

        rotmats = rotmats.clone()
        rotmats[:, 0] = rot.T @ rotmats[:, 0]
        back = vertices @ rot  # row vectors: v -> rot^T v
        posed = self.hand_model(rotmats=rotmats, betas=betas, transl=torch.zeros_like(back[:, 0])).vertices
        transl = (back - posed).mean(dim=1)
        return rotmats, transl, posed + transl[:, None]

    def _within_limits(self, rotmats):
        """(B, 16, 3, 3) decoded rotations with every finger joint projected into the hand's
        anatomical limits (its angles about the joint's flexion, abduction and twist axes
        clamped, `hand.limits`); hands already within them are returned bit for bit. Decoded
        hands are a little outside now and then (bundled v12 on the benchmark: mean 0.04-0.08
        rad summed over joints, a quarter of the hands over 0.05)."""
        import torch

        from regiongrasp_cli.hand.limits import clamp_pose, joint_limit_violation
        from regiongrasp_cli.ops.rotations import axis_angle_to_matrix, matrix_to_axis_angle

        axes = getattr(self.asset, "joint_axes", None)
        limits = getattr(self.asset, "joint_limits", None)
        if axes is None or limits is None:
            return rotmats
        axes = torch.as_tensor(np.asarray(axes), dtype=rotmats.dtype, device=rotmats.device)
        lim = torch.as_tensor(np.asarray(limits), dtype=rotmats.dtype, device=rotmats.device)
        pose = matrix_to_axis_angle(rotmats[:, 1:]).reshape(len(rotmats), 45)
        outside = joint_limit_violation(pose, axes, lim) > 0
        if not bool(outside.any()):
            return rotmats
        fixed = axis_angle_to_matrix(clamp_pose(pose[outside], axes, lim).reshape(-1, 15, 3))
        out = rotmats.clone()
        out[outside, 1:] = fixed
        return out

    def sample(self, obj, region, num_grasps: int, seed: int = 0, mask_region: bool = False,
               turn: np.ndarray | None = None) -> SampledHands:
        """Decode `num_grasps` (K) grasps for one object and region.

        mask_region=True removes the region (all-False mask): the region-agnostic baseline.
        turn (3, 3): the network sees the cloud turned by this rotation about the model-frame
        origin (patches and region are point ids: grouping does not depend on the pose), and
        the decoded hands are turned back onto the object as given.
        """
        import torch

        if num_grasps <= 0:
            raise InputError(f"-n/--num-grasps must be positive, got {num_grasps}")
        self.check_object(obj, region)
        points, neigh, centers, mask, region_points = self._object_tensors(obj, region)
        rot = None
        if turn is not None:
            rot = torch.as_tensor(np.asarray(turn), dtype=points.dtype, device=self.device)
            points, neigh, centers = points @ rot.T, neigh @ rot.T, centers @ rot.T
        if mask_region:
            mask, region_points = torch.zeros_like(mask), torch.zeros_like(region_points)
        gen = torch.Generator().manual_seed(int(seed))
        noise = torch.randn(num_grasps, self.model.latent_dim, generator=gen).to(self.device)  # (K, L)
        nb = self.asset.num_betas
        chunks = []
        with torch.no_grad():
            z_c, _ = self.model.condition(points, neigh, centers, mask, region_points)
            for start in range(0, num_grasps, self.decode_batch):
                part = noise[start:start + self.decode_batch]  # (B, L): memory is bounded by B, not K
                decoded = self.model.decode(part, z_c.expand(len(part), -1))
                betas = decoded.betas[:, :nb] if decoded.betas is not None and nb else None
                rotmats = self._within_limits(decoded.rotmats)
                out = self.hand_model(rotmats=rotmats, betas=betas, transl=decoded.transl)
                transl, vertices = decoded.transl, out.vertices
                if rot is not None:
                    rotmats, transl, vertices = self._turned_back(rot, rotmats, betas, vertices)
                chunks.append(_to_numpy(rotmats, transl, betas, vertices))
        return SampledHands(*(np.concatenate(parts) for parts in zip(*chunks)))
