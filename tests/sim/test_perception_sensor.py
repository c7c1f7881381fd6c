"""The sensor model of the noisy perception modes (spec §7.2, §7.3; checklist §18 items 6 and 7)."""

import math

import numba
import numpy as np
import pytest

from keepaway_bench.sim import perception as pc


@pytest.mark.parametrize("d,expected", [(8, 8.2), (15, 14.9), (20, 20.1), (25, 24.5), (28.3, 27.1)])
def test_quantized_distance_examples(d, expected):
    assert pc.quantize_distance(d) == pytest.approx(expected, abs=1e-9)


def test_quantized_distance_error_at_most_about_five_percent():
    d = np.linspace(0.5, 40, 2000)
    q = np.array([pc.quantize_distance(x) for x in d])
    # exp(+-0.05) - 1 = +-5.1 %, plus the final 0.1 rounding
    assert np.all(np.abs(q - d) <= 0.0513 * d + 0.05 + 1e-9)


@numba.njit(cache=False)
def _distance_by_formula(d):
    """§7.3's formula, compiled as it stands (exp and log of the C library, called from compiled code)."""
    return pc.quantize(math.exp(pc.quantize(math.log(d + 1e-10), pc.QUANTIZE_STEP)), 0.1)


def test_the_looked_up_reported_distance_equals_the_compiled_formula():
    """quantize_distance looks up Q(exp(k 0.1), 0.1), computed by Python at import: the same bits as the
    formula compiled, at every k of the table (d at the middle and the rounding edges of each k), for
    random distances, and beyond the table."""
    ks = np.arange(pc._DQ_K_MIN, pc._DQ_K_MIN + pc._DQ_COUNT)
    ds = [max(0.0, math.exp((k + f) * 0.1) - 1e-10) for k in ks for f in (-0.4999, 0.0, 0.4999)]
    ds += list(np.random.default_rng(0).uniform(0.0, 130.0, 20000)) + [0.0, 1e-12, 2000.0, 1e5]
    for d in ds:
        assert pc.quantize_distance(d) == _distance_by_formula(d), d


@pytest.mark.parametrize("phase", [0, 1, 2])
def test_two_sees_in_every_three_cycles(phase):
    flags = [pc.sees(t, phase) for t in range(300)]
    assert all(sum(flags[t:t + 3]) == 2 for t in range(298))
    # the phase shifts the schedule: (t + phase) mod 3 in {0, 1}
    assert flags[:3] == [((t + phase) % 3) in (0, 1) for t in range(3)]


def test_identity_loss_ramp():
    assert pc.ramp(19.9, pc.UNUM_FAR, pc.UNUM_TOO_FAR) == 0.0
    assert pc.ramp(30.0, pc.UNUM_FAR, pc.UNUM_TOO_FAR) == pytest.approx(0.5)
    assert pc.ramp(45.0, pc.UNUM_FAR, pc.UNUM_TOO_FAR) == 1.0
    assert pc.ramp(50.0, pc.TEAM_FAR, pc.TEAM_TOO_FAR) == pytest.approx(0.5)


def test_observed_position_uses_quantized_distance_and_whole_degrees():
    # observer at (1, 2), head 30 deg; object 8 m away at 12.4 deg relative to the head
    ox, oy, head = 1.0, 2.0, 30.0
    a = math.radians(head + 12.4)
    x, y = ox + 8 * math.cos(a), oy + 8 * math.sin(a)
    ex, ey, dq, aq = pc.observe_position(ox, oy, head, x, y)
    assert dq == pytest.approx(8.2) and aq == 12.0
    assert ex == pytest.approx(ox + 8.2 * math.cos(math.radians(42.0)))
    assert ey == pytest.approx(oy + 8.2 * math.sin(math.radians(42.0)))


def test_observed_velocity_radial_and_tangential_parts():
    # stationary observer at the origin, head 0; object at (10, 0) moving (0.35, 0.2)
    ex, ey, dq, aq = pc.observe_position(0.0, 0.0, 0.0, 10.0, 0.0)
    assert dq == pytest.approx(10.0) and aq == 0.0  # ln 10 = 2.3026 -> 2.3 -> exp 9.974 -> 10.0
    vx, vy = pc.observe_velocity(0.0, 0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.35, 0.2, dq, aq)
    # dist_chg = d_q * Q(0.35 / 10, 0.02) = 10 * 0.04; dir_chg = Q(deg(0.2 / 10), 0.1) = 1.1 deg
    assert vx == pytest.approx(0.4)
    assert vy == pytest.approx(math.radians(1.1) * 10.0)
    # the observer's own velocity is added back: only the relative velocity is quantised
    vx2, vy2 = pc.observe_velocity(0.0, 0.0, 0.5, -0.1, 0.0, 10.0, 0.0, 0.85, 0.1, dq, aq)
    assert (vx2, vy2) == (pytest.approx(0.5 + 0.4), pytest.approx(-0.1 + math.radians(1.1) * 10.0))
