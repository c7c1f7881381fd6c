"""geom.sqrt_vs and geom.sqrt_over give exactly the comparisons of the square root they stand for."""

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


def near(x, k=6):
    """x and its k nearest floats on either side."""
    out = [x]
    for direction in (math.inf, -math.inf):
        y = x
        for _ in range(k):
            y = float(np.nextafter(y, direction))
            out.append(y)
    return out


@pytest.mark.parametrize("s", [1.0, 1.05, 1.2, 0.6])
@pytest.mark.parametrize("r", [0.0, 1e-4, 0.01, 1.085, 2.085, 17.085, 31.0])
def test_sqrt_over_equals_the_quotient_at_the_boundary(r, s):
    """Squares around the boundary (r s)^2 (and the squares of the floats around r s), where the roundings of
    the square root and the division decide, and far from it."""
    d2s = near(r * s * r * s) + [x * x for x in near(r * s)] + [r * r * s * s * 0.5, r * r * s * s * 2.0 + 1.0, 0.0]
    for d2 in d2s:
        if d2 >= 0.0:
            q = math.sqrt(d2) / s
            assert geom.sqrt_over(d2, s, r) == (q < r, q > r), (d2, s, r)


def test_sqrt_over_equals_the_quotient_on_random_values():
    rng = np.random.default_rng(1)
    for d2, s, r in zip(rng.uniform(0.0, 1000.0, 20000), rng.uniform(0.5, 1.5, 20000), rng.uniform(0.0, 31.0, 20000)):
        q = math.sqrt(d2) / s
        assert geom.sqrt_over(d2, s, r) == (q < r, q > r)
    assert geom.sqrt_over(math.nan, 1.05, 2.0) == (False, False)


def round_half_even(x):
    """C rint in the default rounding mode, from its definition: the nearest integer, ties to even."""
    r = math.floor(x)
    d = x - r
    if d > 0.5 or (d == 0.5 and r % 2 != 0):
        r += 1
    return float(r)


def test_rint_rounds_half_to_even_as_c_rint():
    halves = [k + 0.5 for k in range(-6, 6)]
    assert [geom.rint(x) for x in halves] == [-6.0, -4.0, -4.0, -2.0, -2.0, -0.0, 0.0, 2.0, 2.0, 4.0, 4.0, 6.0]
    xs = halves + list(np.random.default_rng(2).uniform(-400.0, 400.0, 20000)) + [y for h in halves for y in near(h, 2)]
    for x in xs:
        assert geom.rint(x) == round_half_even(x), x
