"""What a replay frame shows, shared by the GIF and the HTML player: colours, the view, the text lines.

Screen coordinates: x to the right, y downwards (as rcssmonitor draws the pitch); the keepaway region is
the rectangle |x| < length/2, |y| < width/2 around the centre (§3.1).
"""

from __future__ import annotations

import numpy as np

from ..sim.params import PITCH_HALF_LENGTH, PITCH_HALF_WIDTH
from ..task import CYCLES_PER_SECOND
from .replay import REASONS, Replay

# RGB colours; the tests count pixels of FIELD, KEEPER and TAKER
BACKGROUND = (20, 70, 36)  # the pitch outside the region
FIELD = (46, 139, 87)  # the keepaway region
LINE = (240, 240, 240)
KEEPER = (30, 90, 230)
TAKER = (220, 40, 40)
BALL = (255, 255, 255)
OUTLINE = (0, 0, 0)
HIGHLIGHT = (255, 210, 0)  # the deciding keeper, its pass line
BANNER = (24, 24, 24)
TEXT = (235, 235, 235)
DIM = (150, 150, 150)
COLOURS = {"background": BACKGROUND, "field": FIELD, "line": LINE, "keeper": KEEPER, "taker": TAKER, "ball": BALL,
           "outline": OUTLINE, "highlight": HIGHLIGHT, "banner": BANNER, "text": TEXT, "dim": DIM}

RECENT = 5  # frames a decision stays highlighted (0.5 s at one frame per cycle)
MARGIN = 2.0  # metres of pitch shown around the region (more when a player runs further out)


def view(replay: Replay) -> tuple[float, float]:
    """Half length and half width (m) of the pitch area to draw: the region, a margin, and every player
    and the ball, within the pitch."""
    t = replay.task
    xs = np.concatenate([np.abs(replay.players[:, :, 0]).ravel(), np.abs(replay.ball[:, 0])])
    ys = np.concatenate([np.abs(replay.players[:, :, 1]).ravel(), np.abs(replay.ball[:, 1])])
    hx = min(max(t.length / 2 + MARGIN, float(xs.max()) + 1.0), PITCH_HALF_LENGTH)
    hy = min(max(t.width / 2 + MARGIN, float(ys.max()) + 1.0), PITCH_HALF_WIDTH)
    return hx, hy


def last_decision(replay: Replay) -> np.ndarray:
    """(T,) frame index of the latest frame <= i with a decision, -1 before the first."""
    last = np.full(replay.frames, -1, dtype=np.int64)
    cur = -1
    at = replay.decisions_at()
    for i in range(replay.frames):
        if i in at:
            cur = i
        last[i] = cur
    return last


def time_line(replay: Replay, i: int) -> str:
    c, ep = int(replay.cycles[i]), replay.episode
    return (f"cycle {c}   t = {(c - ep.start) / CYCLES_PER_SECOND:.1f} s of {ep.duration / CYCLES_PER_SECOND:.1f} s   "
            f"frame {i + 1}/{replay.frames}")


def decision_line(replay: Replay, i: int, at: dict, last: np.ndarray) -> tuple[str, bool]:
    """The decision text of frame i and whether it is a decision of this very frame."""
    j = int(last[i])
    if j < 0:
        return "no decision yet", False
    text = ", ".join(f"#{d.keeper + 1} {d.text()}" for d in at[j])
    if j == i:
        return f"decides: {text}", True
    return f"last decision ({(i - j) / CYCLES_PER_SECOND:.1f} s ago): {text}", False


def end_line(replay: Replay) -> str:
    ep = replay.episode
    return f"ends at cycle {ep.end}: {REASONS.get(ep.reason, ep.reason)}"
