"""geom.sqrt_vs gives exactly the comparisons of the square root it stands for."""

import math

import numpy as np
import pytest

from keepaway_bench.sim import geom


@pytest.mark.parametrize("r", [0.0, 0.3, 1.085, 10.0, 20.0, 30.0, 52.5])
def test_sqrt_comparisons_equal_the_square_roots_at_the_boundary(r):
    """Squares within a few ulps of r * r, where rounding decides, and far from it."""
    d2s = [r * r]
    for direction in (math.inf, -math.inf):
        d = r * r
        for _ in range(6):
            d = float(np.nextafter(d, direction))
            d2s.append(d)
    d2s += [r * r * 0.5, r * r * 2.0 + 1.0, 0.0]
    for d2 in d2s:
        if d2 < 0.0:
            continue
        assert geom.sqrt_vs(d2, r) == (math.sqrt(d2) <= r, math.sqrt(d2) > r), (d2, r)


def test_sqrt_comparisons_equal_the_square_roots_on_random_values():
    rng = np.random.default_rng(0)
    for d2, r in zip(rng.uniform(0.0, 1000.0, 20000), rng.uniform(0.0, 31.0, 20000)):
        assert geom.sqrt_vs(d2, r) == (math.sqrt(d2) <= r, math.sqrt(d2) > r)


def test_sqrt_comparisons_of_nan_are_false_like_the_square_roots():
    assert geom.sqrt_vs(math.nan, 1.0) == (False, False)
