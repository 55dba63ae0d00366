"""Invariance diagnostics of the cognition token z_t: a fresh linear probe trained on frozen features and scored
on held-out episodes (balanced accuracy, proxy A-distance, and a 95% interval from resampling whole held-out
episodes), and the silhouette score of the domain clusters.

A discriminator at chance does not prove invariance; a probe that cannot beat chance on held-out episodes is
the stronger evidence. For K domains the proxy A-distance generalises 2 (1 - 2 err) as
``2 (1 - K / (K - 1) * err)`` with err = 1 - balanced accuracy: 0 at chance, 2 when the domains separate
perfectly (negative when the probe is worse than chance).

Windows of one episode are not independent (neighbouring frames look alike), so the interval resamples
episodes, not windows (a cluster bootstrap): with a handful of held-out episodes it is wide, and a figure below
chance whose interval covers chance says nothing about the features."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score, silhouette_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from threadpoolctl import threadpool_limits

BOOTSTRAP_DRAWS = 1000


@dataclass(frozen=True)
class ProbeResult:
    balanced_accuracy: float
    proxy_a_distance: float
    chance: float  # 1 / K, the balanced accuracy of a probe that knows nothing
    n_train: int
    n_heldout: int
    n_heldout_episodes: int | None = None  # the groups the interval resamples (None: no groups given)
    ci_low: float | None = None  # 2.5% and 97.5% quantiles of the balanced accuracy over resampled episodes
    ci_high: float | None = None

    def to_metrics(self, prefix: str = "probe_") -> dict:
        return {f"{prefix}{k}": v for k, v in self.__dict__.items()}


def linear_probe(
    z_train: np.ndarray,
    d_train: np.ndarray,
    z_test: np.ndarray,
    d_test: np.ndarray,
    groups_test: np.ndarray | None = None,
    seed: int = 0,
) -> ProbeResult | None:
    """Fit a standardised multinomial logistic regression on (z_train, d_train), score it on the held-out set;
    with ``groups_test`` (the held-out windows' episode ids), also the episode-resampled 95% interval. None
    when either set has fewer than two domains (nothing to tell apart)."""
    classes = np.unique(d_train)
    if len(classes) < 2 or len(np.unique(d_test)) < 2:
        return None
    keep = np.isin(d_test, classes)  # a domain the probe never saw cannot be predicted
    z_test, d_test = z_test[keep], d_test[keep]
    probe = make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000, class_weight="balanced"))
    with warnings.catch_warnings(), single_threaded():
        warnings.simplefilter("ignore")  # convergence warnings on tiny probe sets
        probe.fit(z_train, d_train)
        predicted = probe.predict(z_test)
        accuracy = float(balanced_accuracy_score(d_test, predicted))
    k = len(classes)
    interval = {}
    if groups_test is not None:
        groups = np.asarray(groups_test)[keep]
        low, high = episode_interval(d_test, predicted, groups, seed)
        interval = {"n_heldout_episodes": len(np.unique(groups)), "ci_low": low, "ci_high": high}
    return ProbeResult(accuracy, 2 * (1 - k / (k - 1) * (1 - accuracy)), 1 / k, len(d_train), len(d_test), **interval)


def episode_interval(
    truth: np.ndarray, predicted: np.ndarray, groups: np.ndarray, seed: int = 0
) -> tuple[float | None, float | None]:
    """The 95% interval of the balanced accuracy when whole groups (episodes) are drawn with replacement; draws
    that miss a domain altogether are skipped (balanced accuracy needs every domain). (None, None) with fewer
    than two groups."""
    names, index = np.unique(groups, return_inverse=True)
    if len(names) < 2:
        return None, None
    members = [np.flatnonzero(index == g) for g in range(len(names))]
    rng = np.random.default_rng(seed)
    domains = np.unique(truth)
    found = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a resample may lack a predicted class
        for _ in range(BOOTSTRAP_DRAWS):
            rows = np.concatenate([members[g] for g in rng.integers(len(members), size=len(members))])
            if len(np.unique(truth[rows])) == len(domains):
                found.append(balanced_accuracy_score(truth[rows], predicted[rows]))
    if not found:
        return None, None
    low, high = np.quantile(found, [0.025, 0.975])
    return float(low), float(high)


def silhouette(z: np.ndarray, domains: np.ndarray, seed: int = 0, max_samples: int = 5000) -> float | None:
    """Silhouette score of the domain labels on standardised z (Euclidean; 1 = separate clusters, ~0 =
    overlapping); on a seeded subsample of ``max_samples`` for big sets. None with fewer than two domains."""
    if len(np.unique(domains)) < 2 or len(domains) < 3:
        return None
    z = StandardScaler().fit_transform(z)
    n = min(len(z), max_samples)
    with single_threaded():
        return float(silhouette_score(z, domains, sample_size=n if n < len(z) else None, random_state=seed))


def single_threaded():
    """One thread for the native pools while scikit-learn runs: torch's and scikit-learn's OpenMP runtimes in one
    process spin against each other (t-SNE of 60 points: 5 s instead of 0.15 s on 2 cores)."""
    return threadpool_limits(1)
