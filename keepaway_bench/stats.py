"""Interval estimates shared by every report (Summary, the leaderboard, plots, validation): a mean with
the half-width of its 95% interval."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def t95(k: int) -> float:
    """Two-sided 95% Student t quantile for k degrees of freedom (k <= 10 tabulated, beyond that an
    approximation within 1% of the exact value)."""
    table = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228]
    return table[k - 1] if 1 <= k <= len(table) else 1.96 + 2.5 / max(k, 1)


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean across trials and the half-width of its 95% t interval (nan for one trial)."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) < 2:
        return float(v.mean()), float("nan")
    return float(v.mean()), t95(len(v) - 1) * float(v.std(ddof=1)) / math.sqrt(len(v))


def normal_mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean of many values and the half-width of its normal-approximation 95% interval (1.96 standard
    errors; nan for fewer than two, and the mean nan for none): one game's or one field's episodes."""
    s = np.asarray(values, dtype=float)
    if len(s) < 2:
        return (float(s.mean()) if len(s) else math.nan, math.nan)
    return float(s.mean()), float(1.96 * s.std(ddof=1) / math.sqrt(len(s)))
