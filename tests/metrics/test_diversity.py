"""cluster_diversity's shortcut for k = K distinct samples gives what k-means gives."""

import numpy as np
import pytest

from regiongrasp_cli.metrics.diversity import best_kmeans, cluster_diversity, cluster_stats


@pytest.mark.parametrize("n, dim, seed", [(2, 3, 0), (5, 60, 1), (20, 4827, 2), (20, 4827, 7)])
def test_k_equal_to_the_number_of_distinct_samples_matches_kmeans(n, dim, seed):
    x = np.random.default_rng(seed).normal(scale=3.0, size=(n, dim))
    centroids, labels = best_kmeans(x, n, seed=seed)  # what cluster_diversity ran before the shortcut
    assert cluster_diversity(x, k=20 if n == 20 else n, seed=seed) == cluster_stats(x, centroids, labels, n)
    assert cluster_diversity(x, k=n, seed=seed).mean_centroid_distance_cm == 0.0


def test_duplicate_samples_still_run_kmeans():
    x = np.random.default_rng(3).normal(size=(6, 9))
    x[5] = x[0]  # five distinct samples for k = 6: one cluster stays empty or shared
    got = cluster_diversity(x, k=6)
    centroids, labels = best_kmeans(x, 6)
    assert got == cluster_stats(x, centroids, labels, 6)
    assert got.normalized_entropy < 1.0
