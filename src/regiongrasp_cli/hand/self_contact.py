"""Self-penetration between fingers, measured on capsules around the finger segments.

Each finger has three segments (joint -> next joint, distal joint -> fingertip vertex), each a
capsule whose radius is read once from the template: the median distance of the segment's
vertices (skinned mostly to its joint) from the segment, times RADIUS_SCALE so that fingers
resting side by side in the flat hand do not count. Two capsules on different fingers
penetrate by max(0, r_a + r_b - d), d the distance between their axes (from SAMPLES points
along each). The measure is the sum over all cross-finger pairs, in metres.

Shapes: B batch, C capsules (15), K sample points per capsule.
"""

from __future__ import annotations

import numpy as np
import torch

from regiongrasp_cli.hand.skeleton import FINGER_JOINTS, TIP_ORDER

RADIUS_SCALE = 0.8
SAMPLES = 8


def segment_endpoints(joints21: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Capsule axes from the 21 joints: (B, 21, 3) -> start (B, 15, 3), end (B, 15, 3),
    ordered finger by finger in TIP_ORDER, proximal to distal."""
    starts, ends = [], []
    for k, name in enumerate(TIP_ORDER):
        chain = FINGER_JOINTS[name]
        points = list(chain) + [16 + k]
        for i in range(3):
            starts.append(points[i])
            ends.append(points[i + 1])
    return joints21[:, starts], joints21[:, ends]


def capsule_radii(vertices: np.ndarray, weights: np.ndarray, joints21: np.ndarray) -> np.ndarray:
    """(15,) capsule radii from a template: vertices (V, 3), weights (V, 16), joints21 (21, 3)."""
    s, e = segment_endpoints(torch.as_tensor(joints21, dtype=torch.float64)[None])
    s, e = s[0].numpy(), e[0].numpy()
    dom = weights.argmax(1)
    radii = []
    c = 0
    for name in TIP_ORDER:
        for j in FINGER_JOINTS[name]:
            p = vertices[dom == j]
            d = e[c] - s[c]
            t = np.clip((p - s[c]) @ d / (d @ d), 0.0, 1.0)
            dist = np.linalg.norm(p - (s[c] + t[:, None] * d), axis=1)
            radii.append(RADIUS_SCALE * float(np.median(dist)))
            c += 1
    return np.asarray(radii)


def _cross_finger_pairs() -> tuple[torch.Tensor, torch.Tensor]:
    a, b = [], []
    for i in range(15):
        for j in range(i + 1, 15):
            if i // 3 != j // 3:
                a.append(i)
                b.append(j)
    return torch.tensor(a), torch.tensor(b)


def finger_penetration(joints21: torch.Tensor, radii: torch.Tensor, samples: int = SAMPLES) -> torch.Tensor:
    """Summed capsule overlap between different fingers.

    Args:
        joints21: (B, 21, 3) posed joints (16 joints + 5 tips) in metres.
        radii: (15,) capsule radii from `capsule_radii`.
    Returns:
        (B,) metres; 0 when no two fingers' capsules overlap.
    """
    start, end = segment_endpoints(joints21)  # (B, C, 3)
    t = torch.linspace(0.0, 1.0, samples, dtype=joints21.dtype, device=joints21.device)
    pts = start[:, :, None] + t[None, None, :, None] * (end - start)[:, :, None]  # (B, C, K, 3)
    ia, ib = _cross_finger_pairs()
    ia, ib = ia.to(joints21.device), ib.to(joints21.device)
    diff = pts[:, ia, :, None, :] - pts[:, ib, None, :, :]  # (B, P, K, K, 3)
    dist = (diff.square().sum(-1) + 1e-12).sqrt().flatten(2).min(-1).values  # (B, P)
    r = radii.to(joints21)
    return torch.relu(r[ia] + r[ib] - dist).sum(1)
