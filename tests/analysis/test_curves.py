"""Learning curves and window means (spec §14.2, §16 R3 convention, §17 Q12)."""

import numpy as np
import pytest

from keepaway_bench.analysis.curves import cumulative_hours, learning_curve, mean_at_hours


def test_learning_curve_windows_and_true_hours():
    d = np.array([10, 20, 30, 40, 50], dtype=np.int64)  # cycles
    x, y = learning_curve(d, window=2)
    assert np.allclose(x, np.cumsum(d)[1:] / 36000)
    assert np.allclose(y, [1.5, 2.5, 3.5, 4.5])  # (10+20)/2 cycles = 1.5 s, ...
    xs, ys = learning_curve(d, window=10)  # fewer episodes than the window: one point over all
    assert np.allclose(xs, [150 / 36000]) and np.allclose(ys, [3.0])


def test_winsum_low_pass_and_compat_shift():
    d = np.array([10, 30, 10, 30], dtype=np.int64)
    x, y = learning_curve(d, window=1, alpha=0.5)
    assert np.allclose(y, [1.0, 2.0, 1.5, 2.25])  # y <- (1 - a) y_prev + a y
    xc, _ = learning_curve(d, window=2, winsum_compat=True)
    assert xc[0] == 0.0 and np.allclose(xc, (np.cumsum(d)[1:] - 40) / 36000)  # Q12: axis starts at the first window


def test_mean_at_hours_is_a_centred_window_truncated_at_the_ends():
    d = np.full(20, 3600, dtype=np.int64)  # 0.1 h per episode
    d[10:] = 7200
    # at 1.0 h the episode reaching it is index 9; W=4: episodes 7..10 -> (3*360 + 720) / 4 s
    assert mean_at_hours(d, [1.0], window=4) == [pytest.approx((3 * 360 + 720) / 4)]
    # at the start and past the end the window is cut, not shifted
    assert mean_at_hours(d, [0.0], window=4) == [pytest.approx(360.0)]  # episodes 0..1
    assert mean_at_hours(d, [99.0], window=4) == [pytest.approx(720.0)]  # episodes 17..19
    assert np.isclose(cumulative_hours(d)[-1], 3.0)


def test_describe_kwy_reports_the_r3_r4_statistics(tmp_path):
    from keepaway_bench.analysis.curves import describe_kwy
    from keepaway_bench.experiment.records import KwyWriter
    from keepaway_bench.task import TaskSpec

    path = tmp_path / "log.kwy"
    w = KwyWriter(path, TaskSpec())
    t = 0
    for i in range(1, 3001):  # 1500 episodes of 60 cycles ('o'), then 1500 of 120 ('t'): 7.5 simulated h
        d = 60 if i <= 1500 else 120
        w.write(i, t, t + d, "o" if i <= 1500 else "t")
        t += d
    w.close()
    text = describe_kwy(str(path))
    assert "3000 episodes, 7.5 simulated h, mean 9.00 s, 50% 'o'" in text
    assert "first 1000 episodes (0-1.67 h): mean 6.00 s; last 1000: mean 12.00 s, median 12.00 s" in text
    assert "1 h 6.00" in text and "6 h 12.00" in text and "8 h" not in text
