"""Screened sampling: draw M x K latent samples, keep K whose thumb is on the region.

The CVAE's prior samples miss the region or sink into the object at a rate the benchmark
measures (the model card's "network" rows). `generate --oversample M` decodes M times the
asked-for number and keeps, in the order they were drawn, the first K that pass a check on
the object's resampled cloud alone (no mesh, no physics: 20-60 ms for 20 on the examples):

- thumb on the region: the paper's CR of the sample (the share of the thumb pulp's nearest
  cloud points that lie in the region) is at least `MIN_CR`;
- thumb touching: some thumb-pulp vertex lies within `MAX_GAP_M` of the surface, judged
  against its nearest cloud point's tangent plane (negative inside);
- not sunk: no hand vertex (of an even spread of a few hundred, the model's H-Enc points)
  lies deeper than `MAX_DEPTH_M` below the tangent plane of its nearest cloud point;
- not through a thin wall: at most `MAX_OVERLAP_POINTS` cloud points lie more than
  `OVERLAP_MARGIN_M` inside the hand, judged against the tangent plane of their nearest of
  those hand vertices (the depth test alone misses a bowl's wall passing through a hand:
  no vertex is deeper than half the wall, yet the hand overlaps it by 20-34 cm^3);
- opposed contacts: among the checked vertices that touch (within `MAX_GAP_M` of their
  tangent plane, or inside), two lie on surface normals at least acos(-MIN_OPPOSITION)
  apart (`contact_opposition`: -min n_i . n_j). A hand that touches the object from one side
  only cannot squeeze it, and the simulation lets the object slide out. Of the per-grasp
  numbers tried on the v11 weights' samples (400 a split), it separated held grasps (GD < 2
  cm) from dropped ones best: AUC 0.70 on val and 0.75 on test, against 0.58 / 0.57 for
  contact area and 0.62 / 0.59 for fingers in contact. The limit was chosen on val, where
  0.5, 0.7 and 0.9 gave the same median GD (1.13-1.15 cm against 1.31 without the check):
  the least strict of them.
- force closure (`closure=True`, what `generate` does): the Ferrari-Canny epsilon
  (`physics.closure`, friction 0.5) of the checked vertices within 3 mm of their tangent
  plane (or inside), at their projections onto it with the cloud's inward normals, torques
  about the cloud's centroid scaled by its largest radius, exceeds `MIN_EPSILON`. Computed
  last, only for hands that pass every other check (10-20 ms a hand).

Of the hands that pass, the preferred come first: those whose epsilon is at least
`PREFER_EPSILON` and none of whose checked vertices is deeper than `PREFER_DEPTH_M`. The
screen keeps the first K of them in draw order, and only when fewer are preferred does it
add the other passing hands (in draw order). Among the hands that pass the screen, the
epsilon is the number that best tells those that pass the grip test (AUC 0.75 on val, 480 grasps;
within objects 0.54-1.0; `tests/benchmarks/closure_vs_grip.py`): 0-5 % of those under 0.06
held, 30 % of those over 0.1. The limits were chosen on val (docs/screen-and-refine.md): the
depth limit alone held no more often, beside the epsilon it trims the IV the epsilon adds.

Taking the first K that pass (preferred first) is rejection sampling: within each tier the
kept grasps are the model's own distribution restricted to the check, so their diversity is
what the model gives there. When fewer than K of the M x K pass, `generate` decodes up to `redraws` further rounds of M x K
(seeds of their own; once K pass, rounds stop when K are preferred or `prefer_redraws`
rounds have been drawn) and screens them after the first (`screen_hands(done=...)` resumes
where the last round stopped); still short, the rest are filled with the failing samples
that come closest (`screen_score`), so a run always returns K grasps;
`ScreenResult.accepted` says how many passed.

When even the further rounds leave `generate` short, the draws refused as sunk (with the
thumb on the region) are moved back out of the object by translation alone, until no
checked vertex is deeper than `PUSH_OUT_M` (`grasps.pushout.pushed_out`, on the cloud's
tangent planes), and their copies screened before the failures fill up: the network often
wraps a narrow object (a bottle) well but sits the whole hand 1-3 cm too deep. Only then:
pushed hands keep a lower CR than those that pass as drawn (the push slides the thumb).

The limits and the default M are set in configs/screen.toml (`ScreenConfig`).

Shapes: M candidates, V hand vertices, P thumb-pulp vertices, N cloud points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from regiongrasp_cli.configs import toml_defaults
from regiongrasp_cli.geometry.normals import vertex_normals_at
from regiongrasp_cli.geometry.tangent import tangent_plane_distance
from regiongrasp_cli.metrics.contact import share_in_region


@dataclass(frozen=True)
@toml_defaults("screen")
class ScreenConfig:
    """The screen's limits (see the module docstring) and generate's --oversample; values:
    configs/screen.toml."""

    oversample: int
    redraws: int
    hold_oversample: int
    push_out_m: float
    min_cr: float
    max_gap_m: float
    max_depth_m: float
    overlap_margin_m: float
    max_overlap_points: int
    min_opposition: float
    min_epsilon: float
    prefer_epsilon: float
    prefer_depth_m: float
    prefer_redraws: int


SETTINGS = ScreenConfig()
DEFAULT_OVERSAMPLE = SETTINGS.oversample
REDRAWS = SETTINGS.redraws
HOLD_OVERSAMPLE = SETTINGS.hold_oversample
PUSH_OUT_M = SETTINGS.push_out_m
MIN_CR = SETTINGS.min_cr
MAX_GAP_M = SETTINGS.max_gap_m
MAX_DEPTH_M = SETTINGS.max_depth_m
OVERLAP_MARGIN_M = SETTINGS.overlap_margin_m
MAX_OVERLAP_POINTS = SETTINGS.max_overlap_points
MIN_OPPOSITION = SETTINGS.min_opposition
MIN_EPSILON = SETTINGS.min_epsilon
PREFER_EPSILON = SETTINGS.prefer_epsilon
PREFER_DEPTH_M = SETTINGS.prefer_depth_m
PREFER_REDRAWS = SETTINGS.prefer_redraws


@dataclass(frozen=True)
class ScreenValues:
    """Per candidate (M,): cr in [0, 1]; gap (m, signed: negative inside) of the thumb pulp's
    closest vertex; depth (m, >= 0) of the deepest hand vertex; overlap: cloud points inside
    the hand (float; NaN when not checked: hands that fail another check are not);
    opposition in [-1, 1] (`contact_opposition`); epsilon (>= 0; above the larger of
    MIN_EPSILON and PREFER_EPSILON only a lower bound, as the check stops once it is sure;
    NaN where not computed: hands that fail another check), or None when force closure is
    not checked."""

    cr: np.ndarray
    gap: np.ndarray
    depth: np.ndarray
    overlap: np.ndarray
    opposition: np.ndarray
    epsilon: np.ndarray | None = None


@dataclass(frozen=True)
class ScreenResult:
    """kept (K,) candidate indices in draw order; passed (M,) bool; accepted = passed among
    the kept (<= K); preferred = those of them that are preferred (`preferred`, <= accepted)."""

    kept: np.ndarray
    passed: np.ndarray
    accepted: int
    values: ScreenValues
    preferred: int = 0


def overlap_counts(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, probe: np.ndarray) -> np.ndarray:
    """(M,) how many cloud points (N, 3) lie more than OVERLAP_MARGIN_M inside each hand, judged
    against the tangent plane of their nearest probe vertex (M hands (M, V, 3), faces (F, 3))."""
    from scipy.spatial import cKDTree

    normals = vertex_normals_at(vertices, faces, probe)
    counts = np.zeros(len(vertices))
    for i, (hand, n) in enumerate(zip(vertices[:, probe], normals)):
        near = points[np.all((points >= hand.min(0) - 0.01) & (points <= hand.max(0) + 0.01), axis=1)]
        if len(near):
            signed = tangent_plane_distance(near[None], cKDTree(hand), hand, n)[0][0]
            counts[i] = (signed < -OVERLAP_MARGIN_M).sum()
    return counts


def _probe(vertices: np.ndarray, probe_ids: np.ndarray | None) -> np.ndarray:
    """The vertex ids whose depth and overlap are checked: probe_ids, or all V."""
    return np.arange(vertices.shape[1]) if probe_ids is None else np.asarray(probe_ids, dtype=np.int64)


def screen_values(vertices: np.ndarray, thumb_pulp: np.ndarray, points: np.ndarray, normals: np.ndarray,
                  region_point_ids: np.ndarray, tree=None, probe_ids: np.ndarray | None = None,
                  faces: np.ndarray | None = None, closure: bool = False) -> ScreenValues:
    """The check's numbers for each of M hands: vertices (M, V, 3), thumb_pulp (P,) vertex ids,
    points / normals (N, 3) in the hands' frame, region_point_ids (R,); `tree`: a cKDTree over
    `points` to reuse (built here when None); `probe_ids`: the vertices whose depth is checked
    (None: all; `generate` passes the model's H-Enc points, an even spread); `faces` (F, 3):
    the hand's, for the overlap check (None: overlap not checked, 0); `closure`: check force
    closure too (epsilon NaN for the hands that fail another check).
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    tree = cKDTree(points) if tree is None else tree
    pulp = np.asarray(thumb_pulp, dtype=np.int64)
    probe = _probe(vertices, probe_ids)
    checked = np.unique(np.concatenate([pulp, probe]))
    signed, nearest = tangent_plane_distance(np.asarray(vertices[:, checked], dtype=np.float64), tree, points,
                                             np.asarray(normals, dtype=np.float64))
    pulp = np.searchsorted(checked, pulp)  # columns of the checked vertices
    in_region = np.zeros(len(points), dtype=bool)
    in_region[np.asarray(region_point_ids, dtype=np.int64)] = True
    cr = np.array([share_in_region(picked, in_region) for picked in nearest[:, pulp]])  # the metrics' CR
    gap = signed[:, pulp].min(axis=1)
    depth = np.maximum(-signed, 0.0).max(axis=1)
    opposition = contact_opposition(signed, nearest, np.asarray(normals, dtype=np.float64))
    overlap = np.zeros(len(cr))
    if faces is not None:  # the costliest check, only for the hands that pass the others (NaN: not needed)
        overlap[:] = np.nan
        rest = np.flatnonzero((cr >= MIN_CR) & (gap <= MAX_GAP_M) & (depth <= MAX_DEPTH_M)
                              & (opposition >= MIN_OPPOSITION))
        if len(rest):
            overlap[rest] = overlap_counts(np.asarray(vertices[rest], dtype=np.float64), np.asarray(faces, dtype=np.int64),
                                           points, probe)
    values = ScreenValues(cr, gap, depth, overlap, opposition)
    if not closure:
        return values
    epsilon = np.full(len(cr), np.nan)
    centre = points.mean(0)
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    normals = np.asarray(normals, dtype=np.float64)
    for i in np.flatnonzero(_passes_geometry(values)):
        epsilon[i] = cloud_epsilon(np.asarray(vertices[i, checked], dtype=np.float64), signed[i], normals[nearest[i]],
                                   centre, radius, enough=max(MIN_EPSILON, PREFER_EPSILON))
    return ScreenValues(cr, gap, depth, overlap, opposition, epsilon)


def cloud_epsilon(vertices: np.ndarray, signed: np.ndarray, normals: np.ndarray, centre: np.ndarray,
                  radius: float, enough: float | None = None) -> float:
    """Ferrari-Canny epsilon of one hand against the cloud: vertices (C, 3), their signed
    tangent-plane distances (C,) and their nearest cloud points' outward normals (C, 3); the
    contacts are the vertices within `physics.closure.THRESHOLD` (or inside), at most
    `MAX_CONTACTS` of them (farthest point subset), moved onto their tangent planes. With
    `enough` (the screen passes the larger of MIN_EPSILON and PREFER_EPSILON), a lower bound
    once it exceeds that: the screen's epsilon only says fail, pass or preferred."""
    from regiongrasp_cli.physics.closure import MAX_CONTACTS, THRESHOLD, grasp_epsilon

    near = np.flatnonzero(signed < THRESHOLD)
    if len(near) > MAX_CONTACTS:
        from regiongrasp_cli.ops.fps import farthest_point_indices

        near = near[np.sort(farthest_point_indices(vertices[near], MAX_CONTACTS, 0))]
    points = vertices[near] - signed[near, None] * normals[near]
    return grasp_epsilon(points, -normals[near], centre, radius, enough=enough)


def contact_opposition(signed: np.ndarray, nearest: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(M,) the most opposed pair of surface normals under the hand's contacts: -min n_i . n_j
    over checked vertices within MAX_GAP_M of the surface (or inside); -1 with fewer than two."""
    out = np.full(len(signed), -1.0)
    for i in range(len(signed)):
        n = normals[nearest[i, signed[i] <= MAX_GAP_M]]
        if len(n) >= 2:
            out[i] = -float((n @ n.T).min())
    return out


def screen_hands(vertices: np.ndarray, thumb_pulp: np.ndarray, points: np.ndarray, normals: np.ndarray,
                 region_point_ids: np.ndarray, keep: int, probe_ids: np.ndarray | None = None,
                 faces: np.ndarray | None = None, closure: bool = False,
                 done: ScreenValues | None = None, fill_up: bool = True) -> ScreenResult:
    """`screen` over M hands, checked `keep` at a time in draw order and stopped once `keep`
    preferred ones have passed: the same choice as checking all M first, at the cost of the
    hands it needs.
    Values of hands never checked are NaN (and they do not pass). done: the values of the
    first hands from an earlier call on them (a further round of draws appended after
    them): only the hands after those are checked. fill_up False: a round that will be
    followed by another skips the overlaps a fill-up needs (its fill-up is not used)."""
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    tree = cKDTree(points)
    probe = _probe(vertices, probe_ids)
    count = len(vertices)
    values = ScreenValues(*(np.full(count, np.nan) for _ in range(6 if closure else 5)))
    names = ("cr", "gap", "depth", "overlap", "opposition") + (("epsilon",) if closure else ())
    first = 0
    if done is not None:
        first = len(done.cr)
        for name in names:
            getattr(values, name)[:first] = getattr(done, name)
    for start in range(first, count, keep):
        part = screen_values(vertices[start:start + keep], thumb_pulp, points, normals, region_point_ids, tree,
                             probe, faces, closure)
        for name in names:
            getattr(values, name)[start:start + len(part.cr)] = getattr(part, name)
        if preferred(values).sum() >= keep:
            break
    else:  # too few preferred; if too few passed, the failures fill up by score (needs their overlaps)
        if faces is not None and fill_up:
            faces = np.asarray(faces, dtype=np.int64)
            _overlaps_for_fill_up(values, keep, lambda ids: overlap_counts(
                np.asarray(vertices[ids], dtype=np.float64), faces, points, probe))
    return screen(values, keep)


def _overlaps_for_fill_up(values: ScreenValues, keep: int, count_overlap) -> None:
    """Fill in the overlap of enough failing candidates that `screen` fills up with the same
    ones as if every overlap were known: a failure's score without its overlap term bounds its
    score from above, so the overlaps are counted in order of that bound, `keep` at a time,
    until the best scores known beat every bound left. `count_overlap(ids) -> (len(ids),)`."""
    passed = passing(values)
    need = keep - int(passed.sum())
    if need <= 0:
        return
    todo = np.flatnonzero(~passed & np.isnan(values.overlap))
    bound = screen_score(values)  # an unknown overlap counts as 0 here: the upper bound
    todo = todo[np.argsort(-bound[todo], kind="stable")]
    for start in range(0, len(todo), keep):
        ids = todo[start:start + keep]
        values.overlap[ids] = count_overlap(ids)
        failed = np.flatnonzero(~passed)
        known = failed[~np.isnan(values.overlap[failed])]
        rest = todo[start + keep:]
        if len(rest) == 0 or len(known) < need:
            continue
        best = np.sort(screen_score(values)[known])[::-1][need - 1]
        if best > bound[rest].max():
            return


def _passes_geometry(values: ScreenValues) -> np.ndarray:
    """(M,) bool: every check but force closure passed."""
    return ((values.cr >= MIN_CR) & (values.gap <= MAX_GAP_M) & (values.depth <= MAX_DEPTH_M)
            & (values.overlap <= MAX_OVERLAP_POINTS) & (values.opposition >= MIN_OPPOSITION))


def passing(values: ScreenValues) -> np.ndarray:
    """(M,) bool: the candidates that pass every check (NaN: not checked, does not pass)."""
    ok = _passes_geometry(values)
    return ok if values.epsilon is None else ok & (values.epsilon > MIN_EPSILON)


def preferred(values: ScreenValues) -> np.ndarray:
    """(M,) bool: the passing candidates no deeper than PREFER_DEPTH_M whose epsilon is at
    least PREFER_EPSILON (the epsilon not asked when force closure is not checked)."""
    ok = passing(values) & (values.depth <= PREFER_DEPTH_M)
    return ok if values.epsilon is None else ok & (values.epsilon >= PREFER_EPSILON)


def screen_score(values: ScreenValues) -> np.ndarray:
    """(M,) higher is closer to passing: cr minus the gap, depth and overlap beyond their
    limits, each in units of its limit, minus the opposition's shortfall, and minus 0.25 for a
    computed epsilon not above `MIN_EPSILON` (an overlap or epsilon not computed, NaN, counts
    as none)."""
    gap_over = np.maximum(values.gap - MAX_GAP_M, 0.0) / MAX_GAP_M
    depth_over = np.maximum(values.depth - MAX_DEPTH_M, 0.0) / MAX_DEPTH_M
    overlap_over = np.nan_to_num(np.maximum(values.overlap - MAX_OVERLAP_POINTS, 0.0) / MAX_OVERLAP_POINTS)
    opp_short = np.nan_to_num(np.maximum(MIN_OPPOSITION - values.opposition, 0.0))
    no_closure = 0.0 if values.epsilon is None else 0.25 * (values.epsilon <= MIN_EPSILON)
    return values.cr - gap_over - depth_over - overlap_over - opp_short - no_closure


def screen(values: ScreenValues, keep: int) -> ScreenResult:
    """The first `keep` preferred candidates in draw order, then the first other passing
    ones, then the best-scoring failures while too few pass; the kept indices are returned in
    draw order."""
    count = len(values.cr)
    if not 0 < keep <= count:
        raise ValueError(f"keep must be in 1..{count}, got {keep}")
    passed = passing(values)
    best = preferred(values)
    chosen = np.flatnonzero(best)[:keep]
    chosen = np.concatenate([chosen, np.flatnonzero(passed & ~best)[: keep - len(chosen)]])
    accepted = len(chosen)
    if accepted < keep:
        failed = np.flatnonzero(~passed)  # all were checked: too few passed
        order = failed[np.argsort(-screen_score(values)[failed], kind="stable")]
        chosen = np.concatenate([chosen, order[: keep - accepted]])
    return ScreenResult(np.sort(chosen), passed, accepted, values, int(best[chosen].sum()))
