"""Batched grasp energy terms: pure torch functions over posed hands and one object.

Shape letters: B hands, V hand vertices, F hand faces, J = 21 hand keypoints, N object
points, n vertices of one vertex set, C = 5 contact fingers (thumb, index, middle, ring,
little). Metres throughout; signed distance NEGATIVE INSIDE the object.

Each term returns (B,) so that hands in a batch are optimised independently (the sum over
the batch is what autograd sees; no hand's gradient depends on another hand). The terms:

- thumb:      distance of the thumb-pulp centroid to the target surface point (the region
              control signal), plus a facing term (the pulp's outward normal should oppose
              the surface normal at the target).
- contact:    soft distance of the four other fingers' tip pads to the surface; the two
              closest count in full, the other two at `minor_finger_weight` (a precision grasp
              need not use the little finger).
- pen_hand:   hand vertices inside the object: sum of max(0, -sd), metres, over the
              penetration subsample, the pulp and the pads (`HandSets.query`).
- pen_object: object surface points inside the hand, DexGraspNet's approximation: the
              nearest hand vertex v with outward normal n_v; depth max(0, -(p - v).n_v) when
              the point is within `pen_object_radius` of v. With `pen_object_vertices` = k > 0
              only the k subsample vertices nearest the surface (smallest |sd|) are searched:
              a vertex farther than the radius from the surface has no object point within
              the radius, so the term is unchanged while at most k are that near.
- fc:         force-closure residual: unit inward normal forces at the fingers' nearest pad
              points (weighted by how close each is to contact, the thumb balancing the
              others) should have zero net force and torque (torque about the object centre,
              divided by a length scale).
- joint:      hinge violation of per-coordinate joint limits on hand_pose (radians).
- prior:      squared distance of hand_pose from a natural (relaxed) pose.
- self_pen:   keypoint pairs on different fingers closer than `self_pen_threshold`.
- segments:   (off unless its weight is set; `generate --refine` sets it) per hand segment (palm
              and the 15 phalanges), the soft-minimum distance max(sd, 0) of its vertices to the
              surface, capped at `segment_reach_m`: every segment within reach is pulled
              until it touches, those farther off feel nothing. It makes a hand that was
              pushed out of the object close back onto it (a wrap, not only pad contacts)
              without rewarding depth (inside counts as 0, like `contact`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from functools import cached_property

import torch

from regiongrasp_cli.configs import toml_defaults
from regiongrasp_cli.geometry.normals import vertex_normals_torch
from regiongrasp_cli.objects.sdf import query_sdf_normals

FINGERS = ("thumb", "index", "middle", "ring", "little")


@dataclass(frozen=True)
@toml_defaults("fitting", "weights")
class EnergyWeights:
    """Weights of the energy terms (the total is their weighted sum) and term settings;
    defaults: configs/fitting.toml [weights], the synthesiser's.

    Units: thumb and contact terms are in metres, so a weight of 100 makes 1 cm cost 1.
    """

    thumb: float
    thumb_facing: float
    contact: float
    pen_hand: float
    pen_object: float
    fc: float
    joint: float
    prior: float
    self_pen: float
    segments: float
    minor_finger_weight: float
    contact_softmin_m: float
    pen_object_radius: float
    pen_object_vertices: int
    self_pen_threshold: float
    fc_contact_scale_m: float
    segment_reach_m: float

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class HandSets:
    """Vertex and keypoint index tensors the energies need (built once per hand asset).

    thumb_pulp : (n,) long; tips : list of 5 (n_c,) long for thumb, index, middle, ring,
    little pads; sub : (V',) long, the hand vertices used for object-into-hand penetration
    (a subsample keeps the (B, N, V') distance matrix small); self_pairs : (P, 2) long pairs
    of keypoints (indices into the (B, K, 3) self-collision keypoints) on different fingers;
    segment_ids (S, M) long / segment_mask (S, M) bool: per hand segment, the ids of its
    vertices among `query` (padded to M, mask False on padding), for the `segments` term
    (None: the term is unavailable).
    """

    thumb_pulp: torch.Tensor
    tips: tuple[torch.Tensor, ...]
    sub: torch.Tensor
    self_pairs: torch.Tensor
    segment_ids: torch.Tensor | None = None
    segment_mask: torch.Tensor | None = None

    @cached_property
    def query(self) -> torch.Tensor:
        """(Q,) sorted vertex ids whose signed distance the energies need: the penetration
        subsample, the pulp and the finger pads (about a third of the hand)."""
        return torch.unique(torch.cat([self.sub, self.thumb_pulp, *self.tips]))

    def positions(self, ids: torch.Tensor) -> torch.Tensor:
        """Where vertex ids sit in `query`: (n,) -> (n,) long."""
        return torch.searchsorted(self.query, ids)


def faces_touching(faces: torch.Tensor, ids: torch.Tensor) -> torch.Tensor:
    """The faces (F, 3) with a corner among vertex ids (n,), in their order -> (F', 3)."""
    return faces[torch.isin(faces, ids).any(1)]


def softmin(x: torch.Tensor, temperature: float, dim: int = -1) -> torch.Tensor:
    """Smooth minimum: -t log sum exp(-x / t), within t log n of the true minimum."""
    return -temperature * torch.logsumexp(-x / temperature, dim=dim)


def segment_contact_energy(seg_sd: torch.Tensor, mask: torch.Tensor, temperature: float, reach: float) -> torch.Tensor:
    """seg_sd (B, S, M) signed distances of each segment's vertices, mask (S, M) -> (B,) sum over
    segments of min(softmin of max(sd, 0), reach): a segment within reach is pulled onto the
    surface, one beyond it adds the constant `reach` (no pull), one touching adds 0."""
    sd = torch.where(mask, seg_sd.clamp(min=0.0), torch.full_like(seg_sd, 10.0 * reach))
    return softmin(sd, temperature).clamp(min=0.0, max=reach).sum(1)


def thumb_energy(pulp: torch.Tensor, pulp_normals: torch.Tensor, target: torch.Tensor,
                 target_normal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """pulp (B, n, 3), pulp_normals (B, n, 3), target (B, 3), target_normal (B, 3) ->
    (distance of the pulp centroid to the target (B,), facing 1 + cos (B,) in [0, 2])."""
    centre = pulp.mean(1)
    dist = (centre - target).norm(dim=-1)
    facing = 1.0 + (torch.nn.functional.normalize(pulp_normals.mean(1), dim=-1) * target_normal).sum(-1)
    return dist, facing


def finger_pad_distances(tip_sd: list[torch.Tensor], temperature: float) -> torch.Tensor:
    """Soft minimum of max(sd, 0) over each finger's pad vertices: list of C (B, n_c) -> (B, C)."""
    return torch.stack([softmin(sd.clamp(min=0.0), temperature) for sd in tip_sd], dim=1)


def contact_energy(pad_dist: torch.Tensor, minor_weight: float) -> torch.Tensor:
    """pad_dist (B, 4) for index..little -> (B,): the two closest fingers count in full."""
    ordered, _ = pad_dist.sort(dim=1)
    w = ordered.new_tensor([1.0, 1.0, minor_weight, minor_weight])
    return (ordered * w).sum(1)


def hand_penetration(sd: torch.Tensor) -> torch.Tensor:
    """sd (B, V) signed distances of hand vertices -> (B,) sum of depths inside the object."""
    return (-sd).clamp(min=0.0).sum(1)


def object_penetration(object_points: torch.Tensor, hand_vertices: torch.Tensor,
                       hand_normals: torch.Tensor, radius: float) -> torch.Tensor:
    """Object points inside the hand (nearest hand vertex + its outward normal).

    object_points (N, 3) or (B, N, 3); hand_vertices (B, V', 3); hand_normals (B, V', 3) -> (B,).
    The nearest vertex is found without gradient (a piecewise-constant choice); the depth
    is differentiable in the chosen vertex and its normal.
    """
    bsz = hand_vertices.shape[0]
    pts = object_points if object_points.dim() == 3 else object_points[None].expand(bsz, -1, -1)
    with torch.no_grad():
        # squared distances |p|^2 - 2 p.v + |v|^2 (what cdist computes before its square root,
        # which is not needed to find the nearest vertex or to compare with the radius)
        hv = hand_vertices.detach()
        d2 = torch.baddbmm((hv * hv).sum(-1)[:, None, :], pts, hv.transpose(1, 2), alpha=-2.0)
        d2min, idx = d2.min(dim=2)  # (B, N)
        d2min = d2min + (pts * pts).sum(-1)
    v = torch.gather(hand_vertices, 1, idx[..., None].expand(-1, -1, 3))
    n = torch.gather(hand_normals, 1, idx[..., None].expand(-1, -1, 3))
    depth = (-((pts - v) * n).sum(-1)).clamp(min=0.0)
    return (depth * (d2min < radius * radius)).sum(1)


def near_surface(vertices: torch.Tensor, normals: torch.Tensor, sd: torch.Tensor, k: int
                 ) -> tuple[torch.Tensor, torch.Tensor]:
    """The k of each hand's vertices nearest the surface (smallest |sd|), all when k is 0 or
    not below their number: vertices, normals (B, V', 3), sd (B, V') -> (B, k, 3) twice."""
    if k <= 0 or k >= vertices.shape[1]:
        return vertices, normals
    idx = sd.detach().abs().topk(k, dim=1, largest=False).indices[..., None].expand(-1, -1, 3)
    return torch.gather(vertices, 1, idx), torch.gather(normals, 1, idx)


def force_closure_energy(contact_points: torch.Tensor, contact_normals: torch.Tensor,
                         weights: torch.Tensor, centre: torch.Tensor, scale: float) -> torch.Tensor:
    """Net wrench of normal forces at contacts: contact_points (B, C, 3), contact_normals
    (B, C, 3) outward object normals, weights (B, C) force magnitudes, centre (3,) -> (B,).

    Forces push into the object (along -normal); torque arm relative to `centre`, divided by
    `scale` so force and torque residuals are comparable.
    """
    force = -contact_normals * weights[..., None]  # (B, C, 3)
    net_f = force.sum(1)
    arm = (contact_points - centre) / scale
    net_t = torch.cross(arm, force, dim=-1).sum(1)
    return (net_f**2).sum(-1) + (net_t**2).sum(-1)


def joint_limit_energy(hand_pose: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """hand_pose (B, 45), lower/upper (45,) radians -> (B,) sum of hinge violations."""
    return ((lower - hand_pose).clamp(min=0.0) + (hand_pose - upper).clamp(min=0.0)).sum(1)


def pose_prior_energy(hand_pose: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
    """hand_pose (B, 45), mean (45,) or (B, 45) -> (B,) squared distance."""
    return ((hand_pose - mean) ** 2).sum(1)


def self_penetration_energy(keypoints: torch.Tensor, pairs: torch.Tensor, threshold: float) -> torch.Tensor:
    """keypoints (B, K, 3), pairs (P, 2) long -> (B,) sum of max(0, threshold - distance)."""
    d = (keypoints[:, pairs[:, 0]] - keypoints[:, pairs[:, 1]]).norm(dim=-1)  # (B, P)
    return (threshold - d).clamp(min=0.0).sum(1)


@dataclass(frozen=True, eq=False)
class EnergyTerms:
    """Each term (B,), unweighted; `total` (B,) the weighted sum; `pad_dist` (B, 4) the
    index..little pad distances (m); `thumb_dist` (B,) pulp centroid to target (m)."""

    terms: dict[str, torch.Tensor]
    total: torch.Tensor
    pad_dist: torch.Tensor = field(repr=False)


def grasp_energy(
    vertices: torch.Tensor,
    joints: torch.Tensor,
    hand_pose: torch.Tensor,
    faces: torch.Tensor,
    sets: HandSets,
    sdf,
    object_points: torch.Tensor,
    object_centre: torch.Tensor,
    object_scale: float,
    target: torch.Tensor,
    target_normal: torch.Tensor,
    limit_fn,
    self_pen_fn,
    prior_mean: torch.Tensor,
    weights: EnergyWeights = EnergyWeights(),
) -> EnergyTerms:
    """All terms for a batch of posed hands on one object.

    vertices (B, V, 3); joints (B, 21, 3); hand_pose (B, 45);
    faces (F, 3); sdf: the object's `objects.sdf.SDFGrid` with gradient channels (queried
    with `query_sdf_normals`: points (B, Q, 3) -> sd (B, Q), normal (B, Q, 3));
    object_points (N, 3) surface sample; object_centre (3,); object_scale: a length (m);
    target (B, 3), target_normal (B, 3) unit outward; limit_fn: hand_pose (B, 45) -> (B,)
    joint-limit violation (radians); self_pen_fn: joints (B, 21, 3) -> (B,) finger
    self-penetration (metres); prior_mean (45,) or (B, 45).
    """
    w = weights
    # Only the pulp's and the penetration subsample's normals are used: sum over the faces
    # touching those vertices alone. Every such vertex keeps all its faces, in the same order,
    # so its normal (and the gradient) is the same, bit for bit, as over all faces.
    normals = vertex_normals_torch(vertices, faces_touching(faces, torch.cat([sets.thumb_pulp, sets.sub])))
    query = sets.query
    sd, sdn = query_sdf_normals(sdf, vertices[:, query])  # (B, Q), (B, Q, 3)
    pulp = sets.thumb_pulp
    thumb_dist, facing = thumb_energy(vertices[:, pulp], normals[:, pulp], target, target_normal)
    tips_q = [sets.positions(ids) for ids in sets.tips]
    tip_sd = [sd[:, q] for q in tips_q]
    pads = finger_pad_distances(tip_sd, w.contact_softmin_m)  # (B, 5)
    contact = contact_energy(pads[:, 1:], w.minor_finger_weight)
    # Force closure: each finger's closest pad vertex, force weight falling off with distance.
    cps, cns = [], []
    for ids, q, s in zip(sets.tips, tips_q, tip_sd):
        j = s.argmin(dim=1)  # (B,)
        cps.append(vertices[torch.arange(len(j)), ids[j]])
        cns.append(sdn[torch.arange(len(j)), q[j]])
    cp, cn = torch.stack(cps, 1), torch.stack(cns, 1)  # (B, 5, 3)
    fw = torch.exp(-pads.detach() / w.fc_contact_scale_m)  # (B, 5)
    fw = torch.cat([fw[:, 1:].sum(1, keepdim=True) * fw[:, :1], fw[:, 1:]], 1)
    fc = force_closure_energy(cp, cn, fw, object_centre, object_scale)
    sub = sets.sub
    sub_v, sub_n = vertices[:, sub], normals[:, sub]
    if 0 < w.pen_object_vertices < len(sub):
        sub_v, sub_n = near_surface(sub_v, sub_n, sd[:, sets.positions(sub)], w.pen_object_vertices)
    terms = {
        "thumb": thumb_dist,
        "thumb_facing": facing,
        "contact": contact,
        "pen_hand": hand_penetration(sd),
        "pen_object": object_penetration(object_points, sub_v, sub_n, w.pen_object_radius),
        "fc": fc,
        "joint": limit_fn(hand_pose),
        "prior": pose_prior_energy(hand_pose, prior_mean),
        "self_pen": self_pen_fn(joints),
    }
    if w.segments > 0:
        if sets.segment_ids is None:
            raise ValueError("the segments term needs HandSets.segment_ids")
        pos = sets.positions(sets.segment_ids.reshape(-1))
        seg_sd = sd[:, pos].reshape(sd.shape[0], *sets.segment_ids.shape)
        terms["segments"] = segment_contact_energy(seg_sd, sets.segment_mask, w.contact_softmin_m, w.segment_reach_m)
    total = sum(getattr(w, name) * value for name, value in terms.items())
    return EnergyTerms(terms=terms, total=total, pad_dist=pads)
