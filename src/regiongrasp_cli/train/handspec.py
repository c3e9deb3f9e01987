"""What training needs from a hand layer, gathered once: the module, its id, its shape space,
its edges, the thumb-pulp vertices (for the CR rate) and the vertices the H-Enc sees.

Any module with `model(rotmats=(B,16,3,3), betas=(B,nb)|None, transl=(B,3)) -> obj.vertices`
and `model.faces` works (the project's `HandModel`, or a small stand-in in tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.model.losses import unique_edges
from regiongrasp_cli.ops.fps import farthest_point_sample
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix


@dataclass(frozen=True)
class HandSpec:
    model: nn.Module
    hand_id: str
    num_betas: int  # 0 when the hand has no shape space
    edges: torch.Tensor  # (E, 2) long
    thumb_pulp: torch.Tensor  # (P,) long vertex ids
    point_idx: torch.Tensor  # (Vh,) long: the vertices fed to the H-Enc (FPS over the rest pose)
    finger_tips: tuple[torch.Tensor, ...] = ()  # per finger but the thumb, its tip vertex ids (loss.prior_contact)

    def vertices(self, rotmats: torch.Tensor, betas: torch.Tensor | None, transl: torch.Tensor) -> torch.Tensor:
        """(B, 16, 3, 3), (B, nb) | None, (B, 3) -> (B, V, 3)."""
        if self.num_betas == 0:
            betas = None
        elif betas is not None:
            betas = betas[:, : self.num_betas]
        return self.model(rotmats=rotmats, betas=betas, transl=transl).vertices


def pose_rotmats(global_orient: torch.Tensor, hand_pose: torch.Tensor) -> torch.Tensor:
    """(B, 3), (B, 45) axis-angle -> (B, 16, 3, 3), global orientation first."""
    aa = torch.cat([global_orient[:, None, :], hand_pose.reshape(-1, 15, 3)], dim=1)
    return axis_angle_to_matrix(aa)


def make_hand_spec(model: nn.Module, hand_id: str, num_betas: int, thumb_pulp: np.ndarray, num_points: int,
                   finger_tips: tuple[np.ndarray, ...] = ()) -> HandSpec:
    """Gather what training needs; `num_points` hand vertices are picked by FPS on the rest pose.
    finger_tips: the tip vertex ids of the four fingers (only `loss.prior_contact` needs them)."""
    faces = torch.as_tensor(np.asarray(model.faces), dtype=torch.long)
    with torch.no_grad():
        eye = torch.eye(3).expand(1, 16, 3, 3).contiguous()
        betas = torch.zeros(1, num_betas) if num_betas else None
        rest = model(rotmats=eye, betas=betas, transl=torch.zeros(1, 3)).vertices.float()
    v = rest.shape[1]
    if num_points > v:
        raise InputError(f"model.h_enc.num_points = {num_points} exceeds the hand's {v} vertices")
    point_idx = torch.arange(v) if num_points == v else farthest_point_sample(rest, num_points)[0]
    tips = tuple(torch.as_tensor(np.asarray(t), dtype=torch.long) for t in finger_tips)
    return HandSpec(model, hand_id, num_betas, unique_edges(faces), torch.as_tensor(np.asarray(thumb_pulp), dtype=torch.long),
                    point_idx, tips)


def load_hand_spec(name: str, num_points: int, mano_model: str | None = None) -> HandSpec:
    """The project's hand layer by name ('open' or 'mano')."""
    try:
        from regiongrasp_cli.hand import HandModel, load_hand
    except ImportError:
        raise InputError("the hand layer (regiongrasp_cli.hand) is not installed in this build") from None
    asset = load_hand(name, mano_model=mano_model) if mano_model else load_hand(name)
    model = HandModel(asset)
    tips = tuple(asset.vertex_sets[f"tip_{f}"] for f in ("index", "middle", "ring", "little"))
    return make_hand_spec(model, asset.hand_id, int(asset.num_betas), asset.vertex_sets["thumb_pulp"], num_points, tips)
