"""Behaviour statistics of keepaway episodes, the same code for the real server's games and the simulator's
fields (issue 15).

Both sides go through the same files and the same parser: a real game leaves an rcg game log and a .kwy
episode log (server.py); the simulator's fields are played frame by frame (:func:`simulate`), written as
an rcg and a .kwy of the same shape (``render/rcg.py``: ``write_trace_rcg``; ``records.write_kwy_atomic``),
and read back with ``read_rcg`` / ``read_kwy`` (:func:`read_trace`). Episode k of a log spans the shows
``start_k .. end_k - 1`` of its .kwy line: the show at ``start`` is the referee's reset layout, the one at
``end`` already the next episode's (rcssserver ``KeepawayRef``; the project's frames, replay.py).

The statistics of an episode (:func:`episode_stats`), from positions and velocities alone, so that they
mean the same on both sides (the simulator logs no command counts):

- ``holder`` of a frame: the player nearest the ball among those whose centre is within the kickable
  distance ``KICKABLE_R`` = player_size + kickable_margin + ball_size = 1.085 m (spec §4.1; rcssserver
  ``Player::kickable``), or none.
- ``first_taker``: cycles from the episode's first frame to the first frame the ball is within a taker's
  kickable distance; missing when no taker gets it there (the ball went out first).
- a **kick** at frame f: a holder at f, and the ball's velocity at f + 1 is not the decayed velocity of f
  with the ball's noise: ``|v(f+1) / ball_decay - v(f)| > KICK_RESIDUAL + ball_rand * sqrt(2) *
  |v(f+1) / ball_decay|`` (spec §5.2: the velocity gains the kick's acceleration and the noise of at
  most ball_rand * |v| a component before it decays). Checked against the real server's kick counts in
  :func:`kick_detection` (its game logs carry them). ``kick_speed``: |v(f+1)|, the ball's speed the
  cycle after the kick.
- a **pass**: the holder changes from keeper A to another keeper B with at least one frame without a
  holder between, and no taker a holder in between; ``travel``: cycles from A's last frame as holder to
  B's first; ``receiver_rank``: 0 if B was A's nearest teammate at A's last frame, n - 2 its farthest;
  ``pass_speed``: |v| of the ball the frame after A's last.
- ``hold_distance``: keeper-ball distance on frames where a keeper is the holder and still the holder on
  the next frame (holding, not passing).
- ``taker_speed``: |v| of each taker on every frame but the reset layout; ``taker_turned``: whether its
  body angle changed by more than ``TURN_MIN_DEG`` from the frame before (a turn: a dashing or standing
  player's body does not change otherwise, spec §5.6), on the same frames.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..experiment.records import read_kwy, write_kwy_atomic
from ..game import ended_episode
from ..render.rcg import read_rcg, write_trace_rcg
from ..sim import engine
from ..sim import params as prm_mod
from ..sim.params import BALL_DECAY, BALL_RAND, KICKABLE_R
from ..sim.world import CYCLE, EV_END, EVENT, World, field_seeds
from ..task import TaskSpec

KICK_RESIDUAL = 0.03  # m/cycle: the least velocity change taken for a kick (module docstring)
TURN_MIN_DEG = 0.5  # a body change larger than this between frames is a turn (rcg angles print 0.001 deg)


@dataclass
class Trace:
    """The frames of one real game or one simulated field and its episodes (module docstring).
    ``ball`` (T, 4); ``keepers`` (T, n, 6) and ``takers`` (T, m, 6) in the columns of replay.Replay;
    ``cycles`` (T,); ``episodes``: the .kwy rows kept (episode, start, end, duration, reason); ``kicks``
    (T, n + m) the logged kick counts (-1 where the log has none; the simulator's logs write 0)."""

    source: str
    cycles: np.ndarray
    ball: np.ndarray
    keepers: np.ndarray
    takers: np.ndarray
    episodes: pd.DataFrame
    kicks: np.ndarray | None = None

    def frames(self, row: int) -> tuple[int, int]:
        """Frame indices [lo, hi) of episode row ``row``."""
        e = self.episodes.iloc[row]
        lo, hi = np.searchsorted(self.cycles, [int(e["start"]), int(e["end"])])
        return int(lo), int(hi)


class TraceError(ValueError):
    """A game log and an episode log that do not fit together; one line naming the files."""


def read_trace(rcg: str | os.PathLike, kwy: str | os.PathLike, drop_first: bool = True,
               episodes: int | None = None) -> Trace:
    """The trace of a game: its rcg game log and .kwy episode log (episode 1 dropped with ``drop_first``:
    the real clients are still settling, server.py), at most ``episodes`` of them (a game may log one
    more before it is stopped). Every kept episode must have all its frames; the log is read only to the
    end of the last kept episode, so the tail that a stopped server left half-written does not count."""
    eps = read_kwy(kwy).episodes
    if drop_first:
        eps = eps[eps["episode"] > 1]
    if episodes is not None:
        eps = eps.iloc[:episodes]
    eps = eps.reset_index(drop=True)
    log = read_rcg(rcg, until=int(eps["end"].max()) if len(eps) else None)
    k, t = log.team("l"), log.team("r")
    if not len(k) or not len(t):
        raise TraceError(f"{rcg}: expected keepers (left team) and takers (right team), got {len(k)} and {len(t)}")
    sel = np.r_[np.diff(log.cycles) > 0, True]  # a stopped play mode repeats the time: its last show counts
    tr = Trace(str(rcg), log.cycles[sel], log.ball[sel], log.players[sel][:, k], log.players[sel][:, t], eps,
               kicks=log.counts[sel][:, np.r_[k, t], 0])
    for row in range(len(eps)):
        lo, hi = tr.frames(row)
        e = eps.iloc[row]
        if hi - lo != int(e["duration"]) or np.isnan(tr.keepers[lo:hi, :, 0]).any():
            raise TraceError(f"{rcg}, {kwy}: episode {int(e['episode'])} (cycles {int(e['start'])}..{int(e['end'])}) "
                             f"has {hi - lo} complete frames of {int(e['duration'])}")
    return tr


@dataclass
class Stats:
    """What :func:`episode_stats` found in a set of traces; ``groups`` name the traces (games or fields);
    the frame-level values are kept by group."""

    episodes: pd.DataFrame  # group, episode, duration, reason, first_taker, passes, kicks
    passes: pd.DataFrame  # group, episode, travel, receiver_rank, pass_speed
    kick_speed: dict[str, np.ndarray]
    hold_distance: dict[str, np.ndarray]
    taker_speed: dict[str, np.ndarray]
    taker_turned: dict[str, np.ndarray]
    groups: list[str] = field(default_factory=list)


def _holders(ball: np.ndarray, players: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T,) index of the nearest player within KICKABLE_R of the ball (-1: none), and (T, P) distances."""
    d = np.hypot(players[..., 0] - ball[:, None, 0], players[..., 1] - ball[:, None, 1])
    near = np.argmin(d, axis=1)
    holder = np.where(d[np.arange(len(d)), near] <= KICKABLE_R, near, -1)
    return holder, d


def kicked(ball: np.ndarray, holder: np.ndarray) -> np.ndarray:
    """(T,) bool: a kick at frame f (module docstring); never at the last frame."""
    out = np.zeros(len(ball), dtype=np.bool_)
    if len(ball) < 2:
        return out
    v0, v1 = ball[:-1, 2:4], ball[1:, 2:4] / BALL_DECAY
    resid = np.hypot(*(v1 - v0).T)
    out[:-1] = (holder[:-1] >= 0) & (resid > KICK_RESIDUAL + BALL_RAND * math.sqrt(2) * np.hypot(*v1.T))
    return out


def _episode(ball: np.ndarray, keepers: np.ndarray, takers: np.ndarray):
    n = keepers.shape[1]
    players = np.concatenate([keepers, takers], axis=1)
    holder, d = _holders(ball, players)
    taker_f = np.flatnonzero(d[:, n:].min(axis=1) <= KICKABLE_R)
    first_taker = int(taker_f[0]) if len(taker_f) else math.nan
    kick = kicked(ball, holder)
    kick_speed = np.hypot(*ball[1:, 2:4][kick[:-1]].T) if len(ball) > 1 else np.zeros(0)
    passes = []
    a, last_a, gap = -1, -1, False
    for f, h in enumerate(holder):
        if h < 0:
            gap = a >= 0
            continue
        if h >= n:  # a taker has it: no pass in flight
            a, gap = -1, False
            continue
        if a >= 0 and h != a and gap:
            mates = [q for q in range(n) if q != a]
            dist = np.hypot(*(keepers[last_a, mates, :2] - keepers[last_a, a, :2]).T)
            rank = int(np.argsort(np.argsort(dist))[mates.index(h)])
            speed = float(np.hypot(*ball[last_a + 1, 2:4])) if last_a + 1 < len(ball) else math.nan
            passes.append((f - last_a, rank, speed))
        a, last_a, gap = int(h), f, False
    same = (holder[:-1] >= 0) & (holder[:-1] < n) & (holder[:-1] == holder[1:])
    hold_d = d[:-1][same, holder[:-1][same]]
    taker_speed = np.hypot(takers[1:, :, 2], takers[1:, :, 3]).ravel()
    turned = np.abs((np.diff(takers[:, :, 4], axis=0) + 180.0) % 360.0 - 180.0).ravel() > TURN_MIN_DEG
    return first_taker, int(kick.sum()), kick_speed, passes, hold_d, taker_speed, turned


def episode_stats(traces: list[Trace], groups: list[str] | None = None) -> Stats:
    """The statistics of every kept episode of ``traces`` (module docstring)."""
    groups = groups or [t.source for t in traces]
    if len(set(groups)) != len(groups) or len(groups) != len(traces):
        raise ValueError(f"groups: expected {len(traces)} distinct names, got {groups}")
    ep_rows, pass_rows = [], []
    ks, hd, ts, tu = {}, {}, {}, {}
    cat = lambda parts: np.concatenate(parts) if parts else np.zeros(0)  # noqa: E731
    for g, tr in zip(groups, traces):
        k_g, h_g, t_g, u_g = [], [], [], []
        for row in range(len(tr.episodes)):
            e = tr.episodes.iloc[row]
            lo, hi = tr.frames(row)
            first, kicks, kspeed, passes, hold_d, tspeed, turned = _episode(tr.ball[lo:hi], tr.keepers[lo:hi],
                                                                            tr.takers[lo:hi])
            ep_rows.append((g, int(e["episode"]), int(e["duration"]), e["reason"], first, len(passes), kicks))
            pass_rows += [(g, int(e["episode"]), *p) for p in passes]
            k_g.append(kspeed)
            h_g.append(hold_d)
            t_g.append(tspeed)
            u_g.append(turned)
        ks[g], hd[g], ts[g], tu[g] = cat(k_g), cat(h_g), cat(t_g), cat(u_g)
    return Stats(
        pd.DataFrame(ep_rows, columns=["group", "episode", "duration", "reason", "first_taker", "passes", "kicks"]),
        pd.DataFrame(pass_rows, columns=["group", "episode", "travel", "receiver_rank", "pass_speed"]),
        ks, hd, ts, tu, list(groups))


def kick_detection(traces: list[Trace]) -> dict[str, float]:
    """How the kick rule agrees with the kick counts a real game log carries, over the kept episodes:
    ``precision`` (detected kicks that were logged kicks), ``recall`` (logged kicks detected) and the
    counts. A logged kick at frame f shows as the count rising from show f to f + 1 (the kick of cycle
    f acts in the step to f + 1)."""
    tp = fp = fn = 0
    for tr in traces:
        players = np.concatenate([tr.keepers, tr.takers], axis=1)
        for row in range(len(tr.episodes)):
            lo, hi = tr.frames(row)
            if tr.kicks is None or (tr.kicks[lo:hi] < 0).any():
                raise TraceError(f"{tr.source}: episode {int(tr.episodes.iloc[row]['episode'])} has no kick counts")
            holder, _ = _holders(tr.ball[lo:hi], players[lo:hi])
            det = kicked(tr.ball[lo:hi], holder)[:-1]
            logged = (np.diff(tr.kicks[lo:hi], axis=0) > 0).any(axis=1)
            tp += int((det & logged).sum())
            fp += int((det & ~logged).sum())
            fn += int((~det & logged).sum())
    return {"precision": tp / max(tp + fp, 1), "recall": tp / max(tp + fn, 1), "detected": tp + fp, "logged": tp + fn}


# --- the simulator's side -----------------------------------------------------------------------------------

@dataclass
class SimRun:
    """The rcg logs :func:`simulate` wrote, and the simulated cycles per second of its engine loop."""

    paths: list[Path]
    cycles: int
    seconds: float

    @property
    def cycles_per_s(self) -> float:
        return self.cycles / self.seconds if self.seconds > 0 else math.nan


def simulate(task: TaskSpec, policy: int, episodes: int, fields: int, seed: int, out: str | os.PathLike,
             prm: np.ndarray | None = None) -> SimRun:
    """Play ``episodes`` episodes of native ``policy`` on ``fields`` fields of ``seed`` (field f plays
    ``field_quotas``[f], as an evaluation does) cycle by cycle, and write each field as
    ``out/field<f>.rcg`` and ``out/field<f>.kwy`` (module docstring). The fields step one cycle per
    engine call, so the cycles/s is the recording's, not the engine's at full speed."""
    from ..experiment.evaluate import field_quotas

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    quotas = field_quotas(episodes, fields)
    w = World(task, field_seeds(seed, fields), prm=prm if prm is not None else prm_mod.build(task))
    engine.reset(w)
    frames: list[list[tuple[int, np.ndarray, np.ndarray]]] = [[] for _ in range(fields)]
    ended: list[list[tuple[int, int, int, str]]] = [[] for _ in range(fields)]
    active = np.array([q > 0 for q in quotas], dtype=np.bool_)
    t0 = time.perf_counter()
    while active.any():
        cyc = w.fi[:, CYCLE]
        step = active & (cyc == cyc[active].min())  # the fields keep one clock; the mask keeps them so
        for b in np.flatnonzero(step):
            if not frames[b] or frames[b][-1][0] != int(cyc[b]):
                frames[b].append((int(cyc[b]), w.ball[b].copy(), w.players[b].copy()))
        engine.advance(w, policy, until=int(cyc[step].min()) + 1, fields=step)
        for b in np.flatnonzero(step & (w.fi[:, EVENT] == EV_END)):
            ep = ended_episode(w, int(b))
            ended[b].append((ep.number, ep.start, ep.end, ep.reason))
            active[b] = len(ended[b]) < quotas[b]
    seconds = time.perf_counter() - t0
    paths = []
    for b in range(fields):
        cycles = np.array([c for c, _, _ in frames[b]], dtype=np.int64)
        ball = np.array([x for _, x, _ in frames[b]]).reshape(-1, 4)
        players = np.array([p for _, _, p in frames[b]]).reshape(len(cycles), -1, 6)
        note = f"keepaway-bench {task.name}: field {b} of seed {seed}, policy {policy}, {len(ended[b])} episodes"
        paths.append(write_trace_rcg(out / f"field{b}.rcg", task, cycles, ball, players, note))
        df = pd.DataFrame(ended[b], columns=["episode", "start", "end", "reason"])
        df.insert(3, "duration", df["end"] - df["start"])
        write_kwy_atomic(out / f"field{b}.kwy", task, df)
    return SimRun(paths, sum(len(f) for f in frames), seconds)


def simulated_traces(task: TaskSpec, policy: int, episodes: int, fields: int, seed: int,
                     out: str | os.PathLike | None = None, prm: np.ndarray | None = None) -> list[Trace]:
    """:func:`simulate` into ``out`` (a temporary folder, removed after, if None), then read back."""
    if out is None:
        with tempfile.TemporaryDirectory(prefix="kab-sim-") as tmp:
            return simulated_traces(task, policy, episodes, fields, seed, tmp, prm)
    run = simulate(task, policy, episodes, fields, seed, out, prm)
    return [read_trace(p, p.with_suffix(".kwy"), drop_first=False) for p in run.paths]


# --- comparing two sides ---------------------------------------------------------------------------------

def ks_distance(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Two-sample Kolmogorov-Smirnov distance D = max |F_a - F_b| and its asymptotic p-value (Kolmogorov's
    distribution with Stephens' small-sample correction, Numerical Recipes' probks)."""
    a, b = np.sort(np.asarray(a, dtype=float)), np.sort(np.asarray(b, dtype=float))
    if not len(a) or not len(b):
        return math.nan, math.nan
    x = np.concatenate([a, b])
    d = float(np.max(np.abs(np.searchsorted(a, x, side="right") / len(a) - np.searchsorted(b, x, side="right") / len(b))))
    ne = len(a) * len(b) / (len(a) + len(b))
    lam = (math.sqrt(ne) + 0.12 + 0.11 / math.sqrt(ne)) * d
    p = 2 * sum((-1) ** (k - 1) * math.exp(-2 * k * k * lam * lam) for k in range(1, 101)) if lam > 0 else 1.0
    return d, float(min(max(p, 0.0), 1.0))
