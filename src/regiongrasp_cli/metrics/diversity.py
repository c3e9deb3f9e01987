"""Diversity of generated grasps: the paper's DivDist and a cluster-entropy measure.

DivDist (the paper, after Guo et al. 2022): for each object and region, the generated samples
(20 in the paper) are split at random (seeded) into two halves of equal size and paired in
order. For one pair (a, b) of hands with V vertices, d2(a, b) = mean over the V vertices of
||a_v - b_v||^2. Reported:
- `rms_mm`  (THE DivDist of this project): mean over pairs of sqrt(d2), in mm. A length in
  mm, as the paper's unit says: the root-mean-square vertex distance between paired samples.
- `mse_mm2`: mean over pairs of d2, in mm^2 (the literal "mean square error").
- `paper_scale`: mean over pairs of the per-coordinate MSE in m^2, times 1000 (= mse_mm2 /
  3000). The paper's published values (0.6-2.5 "mm") have the magnitude this gives for hands
  several cm apart; it is our reading of how they were computed, kept only for comparison.
Groups are averaged with equal weight; a group with n samples gives n // 2 pairs (one sample
left out when n is odd); groups with fewer than 2 samples are skipped.

Cluster diversity (the peers' measure): k-means (k = 20, scipy kmeans2, best of 10 seeded
k-means++ starts) on
per-grasp feature vectors (21 hand keypoints, or hand vertices, in the object's frame, cm),
then the entropy (nats) of the cluster-size histogram, its value divided by log(k), and the
mean distance of samples to their cluster centre (cm).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DivDist:
    """The paper's DivDist for a run (see the module docstring for the definitions)."""

    rms_mm: float
    mse_mm2: float
    paper_scale: float
    num_groups: int
    num_pairs: int


@dataclass(frozen=True)
class ClusterDiversity:
    """k-means cluster entropy of a run's grasps."""

    entropy: float
    normalized_entropy: float
    mean_centroid_distance_cm: float
    k: int
    num_samples: int


def pair_squared_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mean per-vertex squared distance between paired hands: (R, V, 3), (R, V, 3) -> (R,) m^2."""
    return ((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2).sum(-1).mean(-1)


def div_dist(vertices: np.ndarray, groups: np.ndarray | None = None, seed: int = 0) -> DivDist:
    """DivDist over a run. vertices : (K, V, 3) metres; groups : (K,) object+region labels.

    All K grasps are one group when `groups` is None. The split is drawn from
    numpy.random.default_rng(seed), group by group in sorted label order.
    """
    verts = np.asarray(vertices, dtype=np.float64)
    labels = np.zeros(len(verts), dtype=np.int64) if groups is None else np.asarray(groups)
    if len(labels) != len(verts):
        raise ValueError(f"groups has {len(labels)} labels for {len(verts)} grasps")
    rng = np.random.default_rng(seed)
    rms, mse = [], []
    pairs = 0
    for label in np.unique(labels):
        ids = np.flatnonzero(labels == label)
        half = len(ids) // 2
        if half == 0:
            continue
        perm = rng.permutation(ids)
        d2 = pair_squared_distance(verts[perm[:half]], verts[perm[half : 2 * half]])
        rms.append(np.sqrt(d2).mean() * 1e3)
        mse.append(d2.mean() * 1e6)
        pairs += half
    if not rms:
        return DivDist(float("nan"), float("nan"), float("nan"), 0, 0)
    mse_mm2 = float(np.mean(mse))
    return DivDist(float(np.mean(rms)), mse_mm2, mse_mm2 / 3000.0, len(rms), pairs)


def _one_blas_thread():
    """A context in which BLAS runs on one thread (threadpoolctl; a no-op without it).

    kmeans2's distances are small BLAS products (K x k over D = 3V): threaded OpenBLAS spends
    its time waking threads, and on a busy 2-core machine k-means took 0.5-12 s against 0.2 s
    on one thread. The results are the same bits (each output element is one dot product)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        from contextlib import nullcontext

        return nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def cluster_diversity(features: np.ndarray, k: int = 20, seed: int = 0, restarts: int = 10) -> ClusterDiversity:
    """Cluster entropy of K grasps. features : (K, D) in cm (e.g. 21 keypoints flattened).

    k is capped at K. k-means runs `restarts` times from k-means++ starts drawn from
    default_rng(seed); the clustering with the least squared distance to the centres is kept.
    Entropy in nats of the histogram of cluster sizes. With k = K distinct samples the answer
    is known without running k-means (`singleton_clusters`).
    """
    x = np.asarray(features, dtype=np.float64).reshape(len(features), -1)
    n = len(x)
    if n == 0:
        return ClusterDiversity(float("nan"), float("nan"), float("nan"), 0, 0)
    k = int(min(k, n))
    if k < 2:
        return ClusterDiversity(0.0, 0.0, 0.0, k, n)
    if k == n and _all_distinct(x):
        centroids, label = singleton_clusters(x)
    else:
        centroids, label = best_kmeans(x, k, seed, restarts)
    return cluster_stats(x, centroids, label, k)


def _all_distinct(x: np.ndarray) -> bool:
    """Whether the finite rows of x (K, D) are pairwise different (by value: -0.0 == 0.0).
    Compared as bytes: np.unique(axis=0) views wide rows as a structured dtype, 0.06 s here."""
    return bool(np.isfinite(x).all()) and len({row.tobytes() for row in x + 0.0}) == len(x)


def singleton_clusters(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What k-means with k = K finds for K distinct samples (K, D): each sample its own cluster.

    k-means++ never draws a chosen sample again (its distance to the centres is 0, and so its
    probability), so the K centres are the K samples; each sample's nearest centre is then
    itself, at distance 0, and every restart ends at inertia 0 with these clusters, up to
    their order (`cluster_stats` does not depend on it). `generate`'s 20 grasps with k = 20
    are this case: ten k-means runs that found it cost 0.05-0.09 s of every run
    (tests/metrics/test_diversity.py checks the equality with `best_kmeans`)."""
    return x, np.arange(len(x))


def best_kmeans(x: np.ndarray, k: int, seed: int = 0, restarts: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """scipy kmeans2 from `restarts` k-means++ starts drawn from default_rng(seed); the
    clustering with the least squared distance to the centres. x : (K, D) -> centres (k, D),
    labels (K,)."""
    from scipy.cluster.vq import kmeans2

    rng = np.random.default_rng(seed)
    best = None
    with _one_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # kmeans2 warns about empty clusters; they count as 0
        for _ in range(max(1, restarts)):
            c, lab = kmeans2(x, k, minit="++", seed=rng)
            inertia = float(((x - c[lab]) ** 2).sum())
            if best is None or inertia < best[0]:
                best = (inertia, c, lab)
    return best[1], best[2]


def cluster_stats(x: np.ndarray, centroids: np.ndarray, label: np.ndarray, k: int) -> ClusterDiversity:
    """Entropy of the cluster sizes and mean distance to the centre of a clustering of x (K, D)."""
    n = len(x)
    counts = np.bincount(label, minlength=k).astype(np.float64)
    prob = counts[counts > 0] / n
    entropy = float(-(prob * np.log(prob)).sum())
    dist = np.linalg.norm(x - centroids[label], axis=1).mean()
    return ClusterDiversity(entropy, entropy / float(np.log(k)), float(dist), k, n)
