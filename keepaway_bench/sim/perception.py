"""The server's sensor model for the noisy perception modes (spec §7.2, §7.3).

These kernels turn one true object into what a see message reports and back into the observer's
estimate. They are the building blocks of the `unrestricted` and `narrow` world models; the
world-model update of §7.5 and its wiring into the engine are not built yet, so TaskSpec still
refuses those modes.
"""

import math

from numba import njit

from .geom import DEG, clip, direction, norm, normalize
from .skills import rint

QUANTIZE_STEP = 0.1  # §4.1: quantize_step for moving objects
DIST_CHG_STEP = 0.02  # relative
DIR_CHG_STEP = 0.1  # degrees
UNUM_FAR, UNUM_TOO_FAR = 20.0, 40.0  # identity loss ramps (§7.3)
TEAM_FAR, TEAM_TOO_FAR = 40.0, 60.0


@njit(cache=True, error_model="numpy")
def quantize(v, q):
    """Q(v, q) = rint(v / q) * q (§2.2)."""
    return rint(v / q) * q


@njit(cache=True, error_model="numpy")
def quantize_distance(d):
    """Reported distance d_q = Q(exp(Q(ln(d + 1e-10), 0.1)), 0.1) (§7.3)."""
    return quantize(math.exp(quantize(math.log(d + 1e-10), QUANTIZE_STEP)), 0.1)


@njit(cache=True, error_model="numpy")
def sees(t, phase):
    """Player with see phase in {0, 1, 2} gets a see at global cycle t: 2 of every 3 cycles (§7.2)."""
    return (t + phase) % 3 != 2


@njit(cache=True, error_model="numpy")
def ramp(d, near, far):
    """Probability of losing an item at reported distance d: clip((d - near) / (far - near), 0, 1)."""
    return clip((d - near) / (far - near), 0.0, 1.0)


@njit(cache=True, error_model="numpy")
def observe_position(ox, oy, head, x, y):
    """Observer at (ox, oy) with head angle ``head`` sees an object at (x, y): the estimated position
    ox + polar(d_q, head + a_q) from the quantised distance and the whole-degree direction (§7.3, §7.5c).
    Also returns d_q and a_q."""
    d = norm(x - ox, y - oy)
    dq = quantize_distance(d)
    aq = rint(normalize(direction(x - ox, y - oy) - head))
    a = (head + aq) * DEG
    return ox + dq * math.cos(a), oy + dq * math.sin(a), dq, aq


@njit(cache=True, error_model="numpy")
def observe_velocity(ox, oy, ovx, ovy, head, x, y, vx, vy, dq, aq):
    """Estimated velocity of a seen object from the quantised dist_chg and dir_chg (§7.3, §7.5c).

    (x, y, vx, vy) is the true object, (ovx, ovy) the observer's velocity; dq and aq come from
    observe_position.
    """
    d = norm(x - ox, y - oy)
    ex, ey = (x - ox) / d, (y - oy) / d
    wx, wy = vx - ovx, vy - ovy
    dist_chg = dq * quantize((wx * ex + wy * ey) / d, DIST_CHG_STEP)
    dir_chg = quantize((wy * ex - wx * ey) / d / DEG, DIR_CHG_STEP)
    th = (head + aq) * DEG
    return (ovx + dist_chg * math.cos(th) - dir_chg * DEG * dq * math.sin(th),
            ovy + dist_chg * math.sin(th) + dir_chg * DEG * dq * math.cos(th))
