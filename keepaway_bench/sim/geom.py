"""Small 2D geometry helpers for the numba kernels. Angles in degrees (spec §2.1)."""

import math

import numpy as np

from .kernel import kernel

DEG = math.pi / 180.0


@kernel
def normalize(a):
    """Angle mapped to (-180, 180] (§2.2)."""
    if -180.0 < a <= 180.0:
        return a
    a = a - 360.0 * np.floor(a / 360.0)  # [0, 360)
    if a > 180.0:
        a -= 360.0
    return a


@kernel
def direction(x, y):
    """dir(v) = atan2(v_y, v_x) in degrees."""
    return math.atan2(y, x) / DEG


@kernel
def unit_vector(a):
    """(cos a, sin a) of an angle in degrees."""
    r = a * DEG
    return math.cos(r), math.sin(r)


@kernel
def norm(x, y):
    """|(x, y)|. sqrt(x*x + y*y) rather than math.hypot, whose overflow-safe libm version was the
    single largest cost in the simulator profile; values here are far from overflow."""
    return math.sqrt(x * x + y * y)


# math.sqrt is correctly rounded and monotone, so sqrt(d2) and r compare as d2 and r * r do unless d2 is
# within a relative 1e-12 of r * r (far beyond the few ulps of rounding in either): only there is the
# square root taken.
_SQ_LOW = 1.0 - 1e-12
_SQ_HIGH = 1.0 + 1e-12


@kernel
def sqrt_vs(d2, r):
    """(math.sqrt(d2) <= r, math.sqrt(d2) > r) for r >= 0, exactly, mostly without the square root (see
    above); (False, False) for a NaN d2, as the comparisons give."""
    r2 = r * r
    if d2 < r2 * _SQ_LOW:
        return True, False
    if d2 > r2 * _SQ_HIGH:
        return False, True
    d = math.sqrt(d2)
    return d <= r, d > r


@kernel
def sqrt_over(d2, s, r):
    """(math.sqrt(d2) / s < r, math.sqrt(d2) / s > r) for s > 0 and r >= 0, exactly, mostly without the
    square root and the division: they and the squaring of r s move the quotient by a relative 1e-15 at
    most, far inside the band above; (False, False) for a NaN d2. With s = 1, sqrt(d2) against r."""
    rs = r * s
    r2 = rs * rs
    if d2 < r2 * _SQ_LOW:
        return True, False
    if d2 > r2 * _SQ_HIGH:
        return False, True
    q = math.sqrt(d2) / s
    return q < r, q > r


@kernel
def clip(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@kernel
def angle_between(ax, ay, ox, oy, bx, by):
    """Angle at o between the rays to a and to b, in degrees, in [0, 180]."""
    return abs(normalize(direction(ax - ox, ay - oy) - direction(bx - ox, by - oy)))


@kernel
def rint(x):
    """Round half to even, as C rint (§2.2): numpy's rint, one instruction in the default rounding mode."""
    return np.rint(x)
