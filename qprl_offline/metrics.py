"""Aggregation over episodes, checkpoints and seeds: mean ± std, bootstrap intervals, IQM,
ranks.

Kept free of env and model code so that tables can be rebuilt from result files alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

DEFAULT_CONFIDENCE = 0.95
DEFAULT_RESAMPLES = 10_000
DEFAULT_BOOTSTRAP_SEED = 0


@dataclass(frozen=True)
class Summary:
    """One metric over several runs (seeds or checkpoints)."""

    mean: float
    """Mean over the finite values."""
    std: float
    """Sample standard deviation (ddof=1; 0 for a single value)."""
    ci_low: float
    """Lower end of the percentile-bootstrap interval of the mean."""
    ci_high: float
    """Upper end of the percentile-bootstrap interval of the mean."""
    n: int
    """How many finite values went in (NaNs, e.g. efficiency without successes, are left out)."""

    def to_dict(self) -> dict[str, float | int]:
        return asdict(self)

    def format(self, digits: int = 3) -> str:
        """``mean ± std`` for tables; ``n/a`` when nothing was finite."""
        if self.n == 0:
            return "n/a"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}"


def _finite(values: Sequence[float] | np.ndarray) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64).ravel()
    return arr[np.isfinite(arr)]


def nanmean(values: Sequence[float] | np.ndarray) -> float:
    """Mean of the finite values, NaN when there are none (no warning)."""
    arr = _finite(values)
    return float(arr.mean()) if arr.size else math.nan


def mean_std(values: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """Mean and sample std (ddof=1) of the finite values; std is 0 for one value."""
    arr = _finite(values)
    if arr.size == 0:
        return math.nan, math.nan
    std = float(arr.std(ddof=1)) if arr.size > 1 else 0.0
    return float(arr.mean()), std


def bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    *,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean, seeded so tables are reproducible.

    With one value the interval collapses onto it; with none it is (NaN, NaN).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    arr = _finite(values)
    if arr.size == 0:
        return math.nan, math.nan
    if arr.size == 1:
        return float(arr[0]), float(arr[0])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, arr.size, size=(n_resamples, arr.size))
    means = arr[idx].mean(axis=1)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def iqm(values: Sequence[float] | np.ndarray) -> float:
    """Interquartile mean: the mean of the middle half after cutting floor(n/4) values from
    each end (rliable's aggregate; robust to one lucky or broken seed, unlike the mean)."""
    arr = np.sort(_finite(values))
    if arr.size == 0:
        return math.nan
    cut = int(0.25 * arr.size)
    return float(arr[cut:arr.size - cut].mean())


def stratified_bootstrap_iqm(
    scores: Sequence[Sequence[float]] | np.ndarray,
    *,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
) -> tuple[float, float, float]:
    """IQM of a runs x tasks score matrix and its percentile interval under the stratified
    bootstrap (runs resampled with replacement within each task), rliable's convention for
    few runs over several tasks. Returns (iqm, low, high); NaN rows (unfinished) are dropped."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    arr = np.asarray(scores, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"scores must be runs x tasks, got shape {arr.shape}")
    arr = arr[np.isfinite(arr).all(axis=1)]
    if arr.size == 0:
        return math.nan, math.nan, math.nan
    point = iqm(arr)
    runs, tasks = arr.shape
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, runs, size=(n_resamples, runs, tasks))
    resampled = np.take_along_axis(np.broadcast_to(arr, (n_resamples, runs, tasks)), idx, 1)
    flat = np.sort(resampled.reshape(n_resamples, runs * tasks), axis=1)
    cut = int(0.25 * runs * tasks)
    stats_ = flat[:, cut:runs * tasks - cut].mean(axis=1)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(stats_, [alpha, 1.0 - alpha])
    return point, float(lo), float(hi)


def summarize(
    values: Sequence[float] | np.ndarray,
    *,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
) -> Summary:
    """Mean ± std with a bootstrap interval, over the finite values."""
    mean, std = mean_std(values)
    lo, hi = bootstrap_ci(values, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return Summary(mean=mean, std=std, ci_low=lo, ci_high=hi, n=int(_finite(values).size))


def aggregate(
    records: Sequence[Mapping[str, float | None]],
    *,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
) -> dict[str, Summary]:
    """Summarise each metric key over several runs (one mapping per run).

    Keys missing from a run, or None there, count as NaN and are left out of that key.
    """
    keys: list[str] = []
    for rec in records:
        keys += [k for k in rec if k not in keys]
    out: dict[str, Summary] = {}
    for key in keys:
        vals = [rec.get(key) for rec in records]
        arr = np.array([math.nan if v is None else float(v) for v in vals], dtype=np.float64)
        out[key] = summarize(arr, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return out


def _finite_pairs(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray,
                  name: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The pairs where both are finite, or None where a rank correlation is undefined."""
    a = np.asarray(x, dtype=np.float64).ravel()
    b = np.asarray(y, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"{name} needs equal lengths, got {a.shape} and {b.shape}")
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    if a.size < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return a, b


def spearman(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float:
    """Spearman rank correlation over pairs where both are finite; NaN if undefined."""
    pairs = _finite_pairs(x, y, "spearman")
    return math.nan if pairs is None else float(stats.spearmanr(*pairs).statistic)


def kendall(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float:
    """Kendall's tau-b over pairs where both are finite; NaN if undefined."""
    pairs = _finite_pairs(x, y, "kendall")
    return math.nan if pairs is None else float(stats.kendalltau(*pairs).statistic)


def normalized_score(value: float, random_value: float, expert_value: float) -> float:
    """D4RL normalisation: 100 * (R - R_random) / (R_expert - R_random); NaN if degenerate."""
    denom = expert_value - random_value
    if not all(map(math.isfinite, (value, random_value, expert_value))) or abs(denom) < 1e-12:
        return math.nan
    return 100.0 * (value - random_value) / denom
