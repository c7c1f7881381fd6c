"""Learning curves and window means of episode durations (spec §14.2, §16 R3, §17 Q12).

All functions take episode durations in cycles in episode order; hours are simulated hours
(cumulative cycles / 36 000) and means are in seconds (cycles / CYCLES_PER_SECOND).
"""

from __future__ import annotations

import numpy as np

from ..task import CYCLES_PER_HOUR, CYCLES_PER_SECOND

WINDOW = 1000  # episodes per window (keepaway-0.6 README: `winsum 1000 0.01`)


def cumulative_hours(durations: np.ndarray) -> np.ndarray:
    """Simulated hours at the end of each episode."""
    return np.cumsum(np.asarray(durations, dtype=np.float64)) / CYCLES_PER_HOUR


def learning_curve(durations: np.ndarray, window: int = WINDOW, alpha: float | None = None,
                   winsum_compat: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The §14.2 learning curve: at each episode i >= W, x = cumulative hours at its end and y = the mean
    duration (s) of episodes i-W+1..i; with fewer than W episodes the window is all of them.

    ``alpha``: the optional low-pass y <- (1 - alpha) y_prev + alpha y (winsum's second argument).
    ``winsum_compat``: the hours axis starts at 0 once the first window is full, as upstream winsum
    does (§17, Q12); by default the hours are the true cumulative ones.
    """
    d = np.asarray(durations, dtype=np.float64)
    hours = cumulative_hours(d)
    w = min(window, len(d))
    if w == 0:
        return hours, hours
    c = np.concatenate([[0.0], np.cumsum(d)])
    y = (c[w:] - c[:-w]) / w / CYCLES_PER_SECOND
    x = hours[w - 1:]
    if winsum_compat:
        x = x - x[0]
    if alpha is not None:
        for i in range(1, len(y)):
            y[i] = (1.0 - alpha) * y[i - 1] + alpha * y[i]
    return x, y


def mean_at_hours(durations: np.ndarray, hours: list[float], window: int = WINDOW) -> list[float]:
    """§16 R3's convention: the mean duration (s) of episodes i-W/2 .. i+W/2-1, i the first episode whose
    end reaches h cumulative simulated hours, the window truncated at the log's ends. On keepaway-0.6's
    tools/example.kwy this gives 7.09, 8.25, 8.83, 9.47, 10.19, 11.05, 11.10, 11.96, 11.98, 12.65 and
    11.90 s at 1, 2, 4, 6, 8, 12, 15, 20, 30, 35 and 40 h: R3's values, which are these rounded to two
    decimals and then to one."""
    d = np.asarray(durations, dtype=np.float64)
    cum = cumulative_hours(d)
    out = []
    for h in hours:
        i = min(int(np.searchsorted(cum, h)), len(d) - 1)
        lo, hi = max(0, i - window // 2), min(len(d), i + window // 2)
        out.append(float(d[lo:hi].mean() / CYCLES_PER_SECOND))
    return out


R3_HOURS = [1, 2, 4, 6, 8, 12, 15, 20, 30, 35, 40]


def describe_kwy(path: str) -> str:
    """The §16 R3 / R4 statistics of a `.kwy` log: episodes, hours, mean, 'o' share, the first and last
    1000 episodes, and the window means at R3's hours."""
    from ..experiment.records import read_kwy

    e = read_kwy(path).episodes
    d = e["duration"].to_numpy()
    hours = cumulative_hours(d)
    at = mean_at_hours(d, [h for h in R3_HOURS if h <= hours[-1]])
    w = min(WINDOW, len(d))
    first, last = d[:WINDOW].mean() / CYCLES_PER_SECOND, d[-WINDOW:].mean() / CYCLES_PER_SECOND
    median = np.median(d[-WINDOW:]) / CYCLES_PER_SECOND
    return "\n".join([
        f"{path}: {len(d)} episodes, {hours[-1]:.1f} simulated h, mean {d.mean() / CYCLES_PER_SECOND:.2f} s, "
        f"{100 * (e['reason'] == 'o').mean():.0f}% 'o'",
        f"first {w} episodes (0-{hours[w - 1]:.2f} h): mean {first:.2f} s; "
        f"last {w}: mean {last:.2f} s, median {median:.2f} s",
        "window means at h (R3 convention): " + ", ".join(f"{h} h {v:.2f}" for h, v in zip(R3_HOURS, at)),
    ])


if __name__ == "__main__":
    import sys

    for p in sys.argv[1:]:
        print(describe_kwy(p))
