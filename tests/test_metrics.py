"""Aggregates the benchmark tables print: the interquartile mean and its stratified bootstrap
interval, against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qprl_offline.metrics import iqm, stratified_bootstrap_iqm


def test_iqm_cuts_a_quarter_from_each_end() -> None:
    # 8 values: cut 2 each end -> mean of 3, 4, 5, 6 = 4.5 (the mean would be 16.25)
    assert iqm([100, 1, 2, 3, 4, 5, 6, 9]) == pytest.approx(4.5)
    # 5 values: cut int(1.25) = 1 each end -> mean of 2, 3, 4
    assert iqm([5, 1, 3, 2, 4]) == pytest.approx(3.0)
    # fewer than 4 values: nothing cut, the plain mean
    assert iqm([1.0, 2.0, 6.0]) == pytest.approx(3.0)
    assert iqm([math.nan, 2.0]) == pytest.approx(2.0)
    assert math.isnan(iqm([]))


def test_stratified_bootstrap_resamples_runs_within_tasks() -> None:
    # Identical runs: every resample is the same matrix, so the interval is the point.
    same = np.array([[0.2, 0.8, 1.0, 0.4]] * 3)
    point, lo, hi = stratified_bootstrap_iqm(same, n_resamples=200)
    assert point == pytest.approx(iqm(same)) == pytest.approx(0.6)  # mean of 0.4, 0.8
    assert lo == pytest.approx(point) and hi == pytest.approx(point)
    # Runs that differ only in task 0: each task keeps its own values, so every resampled
    # IQM lies between the IQMs of the all-low and the all-high matrices.
    scores = np.array([[0.0, 0.5, 0.5, 0.5], [1.0, 0.5, 0.5, 0.5]])
    point, lo, hi = stratified_bootstrap_iqm(scores, n_resamples=500)
    assert point == pytest.approx(0.5)
    assert 0.5 - 1e-12 <= lo <= point <= hi <= 0.5 + 1e-12  # the middle half is always 0.5s
    spread = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [0.25, 0.75]])
    point, lo, hi = stratified_bootstrap_iqm(spread, n_resamples=2000, seed=3)
    assert lo < point < hi and 0.0 <= lo and hi <= 1.0
    again = stratified_bootstrap_iqm(spread, n_resamples=2000, seed=3)
    assert again == (point, lo, hi)  # seeded
    # unfinished runs (NaN rows) are dropped, not averaged in
    with_nan = np.vstack([spread, [math.nan, math.nan]])
    assert stratified_bootstrap_iqm(with_nan, n_resamples=2000, seed=3) == (point, lo, hi)
    assert all(math.isnan(v) for v in stratified_bootstrap_iqm(np.full((2, 3), math.nan)))
    with pytest.raises(ValueError, match="runs x tasks"):
        stratified_bootstrap_iqm([1.0, 2.0])
