"""RegionGrasp-CVAE: ConditionNet (O-Enc + Condition Region Encoder) -> z_c; HOINet (H-Enc +
HOI encoder) -> f_I; VAE encoder [f_I, z_c] -> posterior; VAE decoder [z, z_c] -> hand.

The decoder emits 16 rotations in the 6D form (global orientation first, then the 15 finger
joints in MANO order), a translation, and betas when the hand has a shape space. Rotations
become matrices by Gram-Schmidt and go straight into the hand layer (`rotmats=`).

Shapes: B batch, N object points, G object patches, S patch size, Vh hand points, L latent.
Every tensor is in the object-centred frame (object points' mean at the origin), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from regiongrasp_cli.model.condition import ConditionRegionEncoder
from regiongrasp_cli.model.config import ModelConfig
from regiongrasp_cli.model.hoi import HOIEncoder
from regiongrasp_cli.model.layers import PointNetEncoder
from regiongrasp_cli.ops.rotations import rotation_6d_to_matrix
from regiongrasp_cli.points.patches import group_patches

NUM_ROTATIONS = 16
_IDENTITY_6D = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)


@dataclass(frozen=True)
class DecodedHand:
    rotmats: torch.Tensor  # (B, 16, 3, 3)
    transl: torch.Tensor  # (B, 3)
    betas: torch.Tensor | None  # (B, num_betas) or None when the hand has no shape space


@dataclass(frozen=True)
class CVAEOutput:
    hand: DecodedHand
    mean: torch.Tensor  # (B, L)
    logvar: torch.Tensor  # (B, L)
    prior_hand: DecodedHand | None = None  # decoded from prior noise when the caller gave it


def _mlp(widths: tuple[int, ...]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(widths) - 1):
        layers.append(nn.Linear(widths[i], widths[i + 1]))
        if i < len(widths) - 2:
            layers += [nn.LayerNorm(widths[i + 1]), nn.LeakyReLU(0.2)]
    return nn.Sequential(*layers)


class VAEDecoder(nn.Module):
    """[z, z_c] -> hidden MLP -> 16 x 6D rotations + translation (+ betas)."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...], num_betas: int = 0, input_scale: float = 1.0):
        super().__init__()
        self.num_betas = num_betas
        self.input_scale = input_scale  # translation is predicted in network units
        out = NUM_ROTATIONS * 6 + 3 + num_betas
        self.net = _mlp((in_dim, *hidden, out))
        last = self.net[-1]
        nn.init.normal_(last.weight, std=1e-3)  # start near the rest pose at the object centre
        with torch.no_grad():
            last.bias.zero_()
            last.bias[: NUM_ROTATIONS * 6] = torch.tensor(_IDENTITY_6D).repeat(NUM_ROTATIONS)

    def forward(self, x: torch.Tensor) -> DecodedHand:
        """x (B, in_dim) -> DecodedHand."""
        y = self.net(x)
        b = y.shape[0]
        rot6d = y[:, : NUM_ROTATIONS * 6].reshape(b, NUM_ROTATIONS, 6)
        transl = y[:, NUM_ROTATIONS * 6 : NUM_ROTATIONS * 6 + 3] / self.input_scale
        betas = y[:, NUM_ROTATIONS * 6 + 3 :] if self.num_betas else None
        return DecodedHand(rotation_6d_to_matrix(rot6d), transl, betas)


class RegionGraspCVAE(nn.Module):
    """The whole model. Ablations (paper Table 3):
    - condition_net=False, hoi_net=False: PointNet over object points (xyz + region flag) and
      PointNet over hand points, no transformers (row 1);
    - condition_net=True, hoi_net=False: ConditionNet, PointNet hand encoder (row 2);
    - both True: the full model (rows 3-4; row 4 = O-Enc initialised from pretraining).
    """

    def __init__(self, config: ModelConfig, num_betas: int = 0):
        super().__init__()
        if config.hoi_net and not config.condition_net:
            raise ValueError("hoi_net needs condition_net (HOINet attends to O-Enc tokens)")
        self.config = config
        self.scale = config.o_enc.input_scale
        z_dim = config.cre.z_dim
        if config.condition_net:
            self.o_enc = config.o_enc.build()
            self.cre = ConditionRegionEncoder(config.o_enc.width, config.cre.hidden, z_dim)
        else:
            self.obj_pointnet = PointNetEncoder(4, config.baseline.widths, z_dim)
        if config.hoi_net:
            self.h_enc = config.h_enc.build()
            width = config.h_enc.width
            self.obj_proj = nn.Identity() if config.o_enc.width == width else nn.Linear(config.o_enc.width, width)
            h = config.hoi
            self.hoi = HOIEncoder(width, h.blocks, h.heads, h.k, h.mlp_ratio, h.out_dim, self.scale)
        else:
            self.hand_pointnet = PointNetEncoder(3, config.baseline.widths, config.hoi.out_dim)
        latent = config.vae.latent
        self.vae_encoder = _mlp((config.hoi.out_dim + z_dim, *config.vae.encoder_hidden, 2 * latent))
        betas = num_betas if config.predict_betas else 0
        self.vae_decoder = VAEDecoder(latent + z_dim, config.vae.decoder_hidden, betas, self.scale)

    @property
    def latent_dim(self) -> int:
        return self.config.vae.latent

    def object_tokens(self, neighborhoods: torch.Tensor, centers: torch.Tensor) -> torch.Tensor:
        """O-Enc: (B, G, S, 3), (B, G, 3) -> (B, G, C). Cacheable per object when O-Enc is frozen."""
        return self.o_enc(neighborhoods, centers)

    def condition(self, obj_points: torch.Tensor, neighborhoods: torch.Tensor, centers: torch.Tensor,
                  region_mask: torch.Tensor, region_points: torch.Tensor,
                  obj_tokens: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor | None]:
        """ConditionNet -> (z_c (B, Z), O-Enc tokens (B, G, C) or None for the baseline).

        obj_points (B, N, 3); region_mask (B, G) bool over patches; region_points (B, N) bool
        over points (only the PointNet baseline reads it).
        """
        if not self.config.condition_net:
            flag = region_points.to(obj_points.dtype)[..., None]
            return self.obj_pointnet(torch.cat([obj_points * self.scale, flag], dim=-1)), None
        if obj_tokens is None:
            obj_tokens = self.object_tokens(neighborhoods, centers)
        return self.cre(obj_tokens, region_mask), obj_tokens

    def interaction(self, hand_points: torch.Tensor, obj_tokens: torch.Tensor | None, centers: torch.Tensor) -> torch.Tensor:
        """HOINet (or the PointNet baseline): hand_points (B, Vh, 3) -> f_I (B, D)."""
        if not self.config.hoi_net:
            return self.hand_pointnet(hand_points * self.scale)
        cfg = self.config.h_enc
        patches = group_patches(hand_points, cfg.num_patches, cfg.patch_size)
        hand_tokens = self.h_enc(patches.neighborhoods, patches.centers)
        return self.hoi(hand_tokens, patches.centers, self.obj_proj(obj_tokens), centers)

    def decode(self, z: torch.Tensor, z_c: torch.Tensor) -> DecodedHand:
        """z (B, L), z_c (B, Z) -> DecodedHand."""
        return self.vae_decoder(torch.cat([z, z_c], dim=-1))

    def forward(self, obj_points: torch.Tensor, neighborhoods: torch.Tensor, centers: torch.Tensor,
                region_mask: torch.Tensor, region_points: torch.Tensor, hand_points: torch.Tensor,
                noise: torch.Tensor, obj_tokens: torch.Tensor | None = None,
                prior_noise: torch.Tensor | None = None) -> CVAEOutput:
        """Training pass: posterior from the ground-truth hand, reparameterised sample, decode.

        noise (B, L) standard normal drawn by the caller from its own seeded generator;
        prior_noise (B, L): also decode these prior samples under the same condition (for a
        loss on what inference will produce).
        """
        z_c, tokens = self.condition(obj_points, neighborhoods, centers, region_mask, region_points, obj_tokens)
        f_i = self.interaction(hand_points, tokens, centers)
        mean, logvar = self.vae_encoder(torch.cat([f_i, z_c], dim=-1)).chunk(2, dim=-1)
        logvar = logvar.clamp(-20.0, 10.0)
        z = mean + noise * (0.5 * logvar).exp()
        prior = None if prior_noise is None else self.decode(prior_noise, z_c)
        return CVAEOutput(self.decode(z, z_c), mean, logvar, prior)

    @torch.no_grad()
    def sample(self, obj_points: torch.Tensor, neighborhoods: torch.Tensor, centers: torch.Tensor,
               region_mask: torch.Tensor, region_points: torch.Tensor, noise: torch.Tensor,
               obj_tokens: torch.Tensor | None = None) -> DecodedHand:
        """Inference: z ~ N(0, I) given as `noise` (B, L), one condition per row."""
        z_c, _ = self.condition(obj_points, neighborhoods, centers, region_mask, region_points, obj_tokens)
        return self.decode(noise, z_c)
