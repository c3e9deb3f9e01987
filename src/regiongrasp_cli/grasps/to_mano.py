"""Open-hand grasps as MANO hands: the last step of `generate --hand mano` with open-hand weights.

The network, the screen, `--refine` and `--top-k` work with the open hand the weights were
trained for; then `fitting.retarget.fit_hand` fits the user's MANO to each kept hand (global
orientation, the 45 pose values, 10 betas and translation, from the 21 named keypoints and the
surface), and the grasp set carries MANO's parameters, vertices, faces and vertex sets, with
each grasp's fit error (`GraspSet.mano_fit`) and a summary in its meta (`mano_fit`). With
`--refine` the sampled hands (`unrefined`) are fitted too, so the before/after metrics compare
MANO with MANO. Rank scores of `--top-k` stay those of the open-hand grasps.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import torch

from regiongrasp_cli.fitting.retarget import RetargetConfig, fit_hand
from regiongrasp_cli.grasps.result import GraspSet
from regiongrasp_cli.hand import HandModel

NUM_BETAS = 10  # the MANO layout's betas (GraspSet)


class ManoFitter:
    """Fits `target` (a MANO `HandAsset`) to grasps of the `source` asset (the open hand)."""

    def __init__(self, source, target, config: RetargetConfig | None = None) -> None:
        self.source_id = source.hand_id
        self.source = HandModel(source)
        self.target = target
        self.model = HandModel(target)
        self.config = config if config is not None else RetargetConfig()

    def fit(self, grasps: GraspSet) -> GraspSet:
        """The grasps (model frame) as MANO hands, with per-grasp fit errors; metrics dropped
        (they were of the open hand)."""
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)  # noqa: E731
        nb = self.source.num_betas
        with torch.no_grad():
            posed = self.source(global_orient=t(grasps.global_orient), hand_pose=t(grasps.hand_pose),
                                betas=t(grasps.betas[:, :nb]) if nb else None, transl=t(grasps.transl))
        fit = fit_hand(self.model, posed.joints, t(grasps.vertices), grasps.faces, self.config)
        betas = np.zeros((len(grasps), NUM_BETAS), dtype=np.float32)
        k = min(NUM_BETAS, fit.betas.shape[1])
        betas[:, :k] = fit.betas[:, :k].numpy()
        rows = [{"joint_error_mm": round(float(j), 3), "surface_error_mm": round(float(s), 3)}
                for j, s in zip(fit.joint_error_mm, fit.surface_error_mm)]
        asset = self.target
        return replace(
            grasps, hand_id=asset.hand_id,
            global_orient=fit.global_orient.numpy().astype(np.float32), hand_pose=fit.hand_pose.numpy().astype(np.float32),
            betas=betas, transl=fit.transl.numpy().astype(np.float32), vertices=fit.vertices.numpy().astype(np.float32),
            faces=np.asarray(asset.faces), sealed_faces=np.asarray(asset.sealed_faces),
            vertex_sets={k: np.asarray(v) for k, v in asset.vertex_sets.items()},
            metrics=[], mano_fit=rows,
        )

    def __call__(self, grasps: GraspSet) -> GraspSet:
        """`fit` of the grasps and of their unrefined originals, timed, summarised in meta."""
        start = time.perf_counter()
        fitted = self.fit(grasps)
        unrefined = None if grasps.unrefined is None else self.fit(grasps.unrefined)
        joint = np.array([r["joint_error_mm"] for r in fitted.mano_fit])
        surface = np.array([r["surface_error_mm"] for r in fitted.mano_fit])
        summary = {
            "from_hand": self.source_id,
            "fitted": "global_orient, hand_pose, betas, transl (fitting.retarget)",
            "joint_error_mm": {"mean": round(float(joint.mean()), 3), "max": round(float(joint.max()), 3)},
            "surface_error_mm": {"mean": round(float(surface.mean()), 3), "max": round(float(surface.max()), 3)},
            "errors": "joint: mean distance of the 21 keypoints; surface: mean vertex-to-triangle "
                      "distance, both ways averaged",
        }
        meta = dict(fitted.meta)
        meta["mano_fit"] = summary
        meta["timing_s"] = {**meta.get("timing_s", {}), "mano_fit": round(time.perf_counter() - start, 4)}
        return replace(fitted, unrefined=unrefined, meta=meta)
