"""Scripted physics probes on the real rcssserver and on the simulator, from identical initial states (issue 15).

Each probe is a list of `Scenario`s: an initial state (players with position, body and velocity;
the ball with position and velocity) and one command per player per cycle (kick, dash, turn or
nothing), observed after every step. Each repetition starts again from the same initial state.

Real side (`run_real`): rcssserver in coach mode and synch mode (`server::coach=1
server::synch_mode=1 server::keepaway=0 server::stamina_inc_max=3500`, everything else
rcssserver 19's defaults) in its own loopback-only network namespace (`unshare -n`, `ip link set
lo up`). Coach mode removes every referee (src/stadium.cpp `Stadium::init`), so no drop ball,
kick-in or half time interrupts a physics probe. The referee probe runs a second server with the
referees on (`server::coach_w_referee=1 server::keepaway=1`, 20 x 20, `keepaway_start=-1`,
keepaway.sh's half_time/offside options), 3 keepers (left) and 2 takers (right); an episode end is
seen in the see_global as the reset layout's ball, exactly (-6, -6) and at rest. A trainer (offline coach, `coach_port`, `(init (version
15))`) places the objects with `(move (ball) x y 0 vx vy)` (the third number is an angle the ball
ignores: src/coach.cpp `Coach::parse_move` needs five numbers for a velocity) and `(move (player
TEAM UNUM) x y body vx vy)`, sets `(change_mode play_on)` and turns `(eye on)`, which gives one
`(see_global ...)` per cycle and makes the server wait for the trainer's `(done)`. Scripted
players (`(init probe (version 15))`) send the scenario's command and `(done)`. In synch mode the
server steps only when every client has sent `(done)` after its `(think)` (src/stadium.cpp
`Stadium::doSendThink`), so the probe runs as fast as the messages go. Order inside one cycle: the
trainer's moves first, each confirmed by `(ok move)`; only then the players' commands, because a
kick reads the ball's position and velocity and a turn the player's speed when the command is
parsed (src/player.cpp `Player::kick`, `Player::turn`); a dash is applied at the start of the
next step (src/player.cpp `Player::applyDashEffect`, src/leg.cpp). Every placement begins with
`(recover)`: without it a player's stamina capacity (130 600, §4.2) runs out after about 1300
full-power dashes of a probe, effort falls towards 0.6 and the dash probes measure a tired player
(keepaway refills it at every episode reset). It then parks all players and the ball on fixed
far-apart spots, because `Stadium::movePlayer` resolves collisions at once (src/stadium.cpp). A repetition during which the server logged "Someone missed a cycle" (it
stepped without a late client's `(done)` after 1.25 s, so that cycle's commands landed a step
late), or whose see_global times are not consecutive, is discarded and repeated after reading
every queued message (the clients are then one `(think)` behind).

Sim side (`run_sim`): the same initial state and commands through `sim/physics.step` with the
`task.profile=modern` parameters (`sim/params.build`) and the project's own random streams
(`sim/world.stream_states`), one field, the repetitions one after another on that field's stream.
The simulator's observations go through the same quantisation as the server's see_global
(src/serializercoachstdv14.cpp, v7/v8: positions and velocities printed by an ostream with 6
significant digits; body angles in whole degrees, rounded by rint: src/visualsendercoach.h
`VisualSenderCoachV7::rad2Deg`, utility.h `Rad2IDegRound`).

Statistics (`compare`): one row per measured quantity, a per-repetition value on each side.
`inside_noise` is defined as follows, with n repetitions per side, sd the sample standard deviation
(ddof 1), se = sd / sqrt(n) and q the quantum of the logged value (1e-5 * max(1, |real mean|) for
the 6-digit numbers; for body angles 1 degree where both sides are noise-free, else 0, because the
simulator's angles are rounded the same way; 0 for counts):

- mean_ok: |sim mean - real mean| <= tol, tol = max(2 * sqrt(se_real^2 + se_sim^2), q);
- sd_ok (only where noise is the point, i.e. either sd > q): |sim sd - real sd| <= max(2 *
  sqrt(se_sd_real^2 + se_sd_sim^2), q), with the large-sample standard error of a sample sd from
  the fourth central moment m4: se_sd = sqrt(max(m4 - sd^4, 0) / (4 sd^2 n));
- inside_noise = mean_ok and (sd_ok where it applies).

`z` is the mean difference in combined standard errors (blank where neither side is noisy); `ks_d` / `ks_p` are the two-sample
Kolmogorov-Smirnov distance and its asymptotic p-value (reported, not part of inside_noise). With
about a hundred quantities at two standard errors, about five rows are expected outside the
noise by chance alone; a |z| far above 2 is a real difference.

    python -m keepaway_bench.validation.probes prefix=/work/rcss out=DIR [reps=200] [probes=ball,kick,...]
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import select
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..atomic import folder_beside, publish_folder
from ..options import float_option, int_option, parse_options
from ..task import ConfigError
from .server import READY_LINE, _alive, _stop

PROBES = ("ball", "kick", "dash", "turn", "collide", "referee")
TEAM = "probe"
# the players of each server mode, objects 1..N of an observation: (team, uniform number); the first team is left
ROSTERS = {"physics": ((TEAM, 1), (TEAM, 2)),
           "keepaway": (("keepers", 1), ("keepers", 2), ("keepers", 3), ("takers", 1), ("takers", 2))}
KA_HALF = 10.0  # the referee probe's region: keepaway_length = keepaway_width = 20
KA_RESET_BALL = (-KA_HALF + 4.0, -KA_HALF + 4.0)
KA_CORNERS = ((-KA_HALF, -KA_HALF), (KA_HALF, -KA_HALF), (KA_HALF, KA_HALF))  # keeper slots 0, 1, 2 (§6.3)
KA_TAKER_CORNER = (-KA_HALF, KA_HALF)
# observation columns: obs[rep, k, obj, col]; obj 0 = ball, 1..N = players by uniform number
X, Y, VX, VY, BODY = range(5)
BALL = 0
BALL_PARK = (45.0, -30.0)


def _park(unum: int) -> tuple[float, float]:
    """Parking spot of player `unum`: far from every scene and 4 m from the next spot."""
    return (-45.0 + 4.0 * unum, -30.0)


class ProbeError(RuntimeError):
    """A probe run that could not be completed, as one line (every started process stopped)."""


# ------------------------------------------------------------------------------------------------
# scenarios and quantities
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Quantity:
    """One measured number per repetition: `fn(obs)` -> (reps,) values; `quantum` of the logged value."""

    name: str
    unit: str
    fn: Callable[[np.ndarray], np.ndarray]
    kind: str = "num"  # "num": a 6-digit see_global number; "deg": a body angle in whole degrees


@dataclass(frozen=True)
class Scenario:
    """An initial state, one command per player per cycle, and what is measured after the steps.

    players[i] = (x, y, body, vx, vy) of uniform number i + 1; ball = (x, y, vx, vy) or None (parked);
    commands[k][i] = (name, a, b) with name in "", "kick", "dash", "turn", sent by player i + 1 before
    step k + 1 (cycles = len(commands)). moves[k] = trainer placements before step k + 1 (k >= 1), each
    (object, x, y, vx, vy) with object 0 the ball and i player i. mode: "physics" (coach mode, no referee,
    players of ROSTERS["physics"]) or "keepaway" (coach_w_referee, keepaway=1, 3 keepers and 2 takers).
    """

    probe: str
    name: str
    what: str
    source: str
    players: tuple[tuple[float, float, float, float, float], ...]
    ball: tuple[float, float, float, float] | None
    commands: tuple[tuple[tuple[str, float, float], ...], ...]
    quantities: tuple[Quantity, ...] = field(default_factory=tuple)
    mode: str = "physics"
    moves: tuple[tuple[tuple[int, float, float, float, float], ...], ...] = ()

    def moves_at(self, k: int) -> tuple[tuple[int, float, float, float, float], ...]:
        return self.moves[k] if k < len(self.moves) else ()

    @property
    def cycles(self) -> int:
        return len(self.commands)


def _num(v: float) -> str:
    """A number as the server's sscanf reads it."""
    return repr(float(v)) if not float(v).is_integer() else str(int(v))


def _speed(obj: int, k: int) -> Callable[[np.ndarray], np.ndarray]:
    return lambda o: np.hypot(o[:, k - 1, obj, VX], o[:, k - 1, obj, VY])


def _vdir(obj: int, k: int, ref: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """Direction of the velocity relative to `ref`, in (-180, 180] degrees."""
    def f(o: np.ndarray) -> np.ndarray:
        d = np.degrees(np.arctan2(o[:, k - 1, obj, VY], o[:, k - 1, obj, VX])) - ref
        return (d + 180.0) % 360.0 - 180.0
    return f


def _col(obj: int, k: int, col: int) -> Callable[[np.ndarray], np.ndarray]:
    return lambda o: o[:, k - 1, obj, col].copy()


def _gap(a: int, b: int, k: int) -> Callable[[np.ndarray], np.ndarray]:
    return lambda o: np.hypot(o[:, k - 1, a, X] - o[:, k - 1, b, X], o[:, k - 1, a, Y] - o[:, k - 1, b, Y])


def _decay(obj: int, k0: int, k1: int) -> Callable[[np.ndarray], np.ndarray]:
    """Per-cycle decay of the speed between cycles k0 and k1: (|v_k1| / |v_k0|) ** (1 / (k1 - k0))."""
    return lambda o: (_speed(obj, k1)(o) / _speed(obj, k0)(o)) ** (1.0 / (k1 - k0))


# modern (rcssserver 19) constants used only for the noise-free reference of the kick noise (§4.1, §5.3)
_KPR, _KM, _PS, _BS, _BSM, _BAM, _BD = 0.027, 0.7, 0.3, 0.085, 3.0, 2.7, 0.94


def nominal_kick_velocity(player: tuple[float, float, float], ball: tuple[float, float, float, float],
                          power: float, kdir: float) -> tuple[float, float]:
    """Noise-free ball velocity right after a kick, before decay (§5.3, §5.6; src/player.cpp `Player::kick`,
    src/object.cpp `MPObject::_inc`): ball velocity + the kick's acceleration (capped at ball_accel_max),
    capped at ball_speed_max. player = (x, y, body); ball = (x, y, vx, vy)."""
    px, py, body = player
    bx, by, bvx, bvy = ball
    rx, ry = bx - px, by - py
    d = math.hypot(rx, ry)
    if d > _PS + _BS + _KM:
        return bvx, bvy
    dir_diff = abs((math.degrees(math.atan2(ry, rx)) - body + 180.0) % 360.0 - 180.0)
    eff = power * _KPR * (1.0 - 0.25 * dir_diff / 180.0 - 0.25 * (d - _PS - _BS) / _KM)
    ax, ay = eff * math.cos(math.radians(body + kdir)), eff * math.sin(math.radians(body + kdir))
    a = math.hypot(ax, ay)
    if a > _BAM:
        ax, ay = ax * _BAM / a, ay * _BAM / a
    vx, vy = bvx + ax, bvy + ay
    v = math.hypot(vx, vy)
    if v > _BSM:
        vx, vy = vx * _BSM / v, vy * _BSM / v
    return vx, vy


def _kick_dev(player: tuple[float, float, float], ball: tuple[float, float, float, float], power: float,
              kdir: float) -> Callable[[np.ndarray], np.ndarray]:
    """|v_1 / ball_decay - nominal|: the kick noise plus the ball's motion noise of that step (§5.3, §5.6)."""
    nx, ny = nominal_kick_velocity(player, ball, power, kdir)
    return lambda o: np.hypot(o[:, 0, BALL, VX] / _BD - nx, o[:, 0, BALL, VY] / _BD - ny)


def _cmds(n_cycles: int, *per_player: tuple[str, float, float]) -> tuple:
    return tuple(tuple(per_player) for _ in range(n_cycles))


NONE = ("", 0.0, 0.0)


def _ball_scenarios() -> list[Scenario]:
    src = "§4.1, §5.6; src/object.cpp MPObject::_inc, MPObject::noise"
    out = []
    for name, ball, ks in (("roll_v2", (-20.0, 0.0, 2.0, 0.0), (1, 5, 10, 20)),
                           ("roll_v3_37deg", (-25.0, -10.0, 2.4, 1.8), (1, 10, 20))):
        ref = math.degrees(math.atan2(ball[3], ball[2]))
        q = [Quantity(f"speed after {k} cycles", "m/cycle", _speed(BALL, k)) for k in ks]
        q += [Quantity(f"direction after {k} cycles (rel. to start)", "deg", _vdir(BALL, k, ref)) for k in ks[1:]]
        q += [Quantity("decay per cycle, cycles 1..20", "1", _decay(BALL, 1, 20)),
              Quantity("x after 20 cycles", "m", _col(BALL, 20, X)),
              Quantity("y after 20 cycles", "m", _col(BALL, 20, Y))]
        out.append(Scenario("ball", name, f"ball at ({ball[0]:g}, {ball[1]:g}) with velocity ({ball[2]:g}, {ball[3]:g}), "
                            "no player near, 20 cycles", src, ((*_park(1), 0.0, 0.0, 0.0),), ball, _cmds(20, NONE), tuple(q)))
    return out


def _kick_scenarios() -> list[Scenario]:
    src = "§5.3, §5.6; src/player.cpp Player::kick, Player::ballKickable, src/object.cpp MPObject::_inc"
    rows = [  # name, ball (x, y, vx, vy) with the player at (0, 0) body 0, power, direction
        ("p100_ahead0.6", (0.6, 0.0, 0.0, 0.0), 100.0, 0.0),
        ("p50_ahead0.6", (0.6, 0.0, 0.0, 0.0), 50.0, 0.0),
        ("p100_dir60_ahead0.6", (0.6, 0.0, 0.0, 0.0), 100.0, 60.0),
        ("p100_side0.8", (0.0, 0.8, 0.0, 0.0), 100.0, 0.0),
        ("p100_behind1.0_dir180", (-1.0, 0.0, 0.0, 0.0), 100.0, 180.0),
        ("p100_edge1.08", (1.08, 0.0, 0.0, 0.0), 100.0, 0.0),
        ("p100_moving_ball_1.0_side", (0.5, 0.0, 0.0, 1.0), 100.0, 0.0),
        ("p100_moving_ball_2.0_cap", (0.5, 0.0, 2.0, 0.0), 100.0, 0.0),
    ]
    out = []
    for name, ball, power, kdir in rows:
        pl = (0.0, 0.0, 0.0)
        nx, ny = nominal_kick_velocity(pl, ball, power, kdir)
        ref = math.degrees(math.atan2(ny, nx))
        q = (Quantity("ball speed after 1 cycle", "m/cycle", _speed(BALL, 1)),
             Quantity("ball direction after 1 cycle (rel. to noise-free)", "deg", _vdir(BALL, 1, ref)),
             Quantity("|v1/decay - noise-free|: kick + motion noise", "m/cycle", _kick_dev(pl, ball, power, kdir)))
        out.append(Scenario("kick", name, f"player (0, 0) body 0, ball ({ball[0]:g}, {ball[1]:g}) velocity "
                            f"({ball[2]:g}, {ball[3]:g}), kick {power:g} {kdir:g}; noise-free result "
                            f"|v| {math.hypot(nx, ny) * _BD:.4f} after decay", src,
                            ((0.0, 0.0, 0.0, 0.0, 0.0),), ball, _cmds(1, ("kick", power, kdir)), q))
    # a ball just outside the kickable area: the kick does nothing (src/player.cpp Player::ballKickable)
    out.append(Scenario("kick", "p100_outside1.10", "player (0, 0) body 0, ball (1.1, 0) at rest, kick 100 0: "
                        "not kickable (1.1 > 1.085)", src, ((0.0, 0.0, 0.0, 0.0, 0.0),), (1.1, 0.0, 0.0, 0.0),
                        _cmds(1, ("kick", 100.0, 0.0)),
                        (Quantity("ball speed after 1 cycle", "m/cycle", _speed(BALL, 1)),
                         Quantity("ball x after 1 cycle", "m", _col(BALL, 1, X)))))
    return out


def _dash_scenarios() -> list[Scenario]:
    src = "§5.4, §5.6; src/player.cpp Player::dash, Player::applyDashEffect, src/leg.cpp Leg::calcDashAccel"
    P = 1
    out = [
        Scenario("dash", "p100_from_rest", "player (0, 0) body 0 at rest, dash 100 for 10 cycles", src,
                 ((0.0, 0.0, 0.0, 0.0, 0.0),), None, _cmds(10, ("dash", 100.0, 0.0)),
                 tuple([Quantity(f"speed after {k} cycles", "m/cycle", _speed(P, k)) for k in (1, 2, 3, 10)]
                       + [Quantity(f"x after {k} cycles", "m", _col(P, k, X)) for k in (1, 2, 3, 5, 10)]
                       + [Quantity("y after 10 cycles", "m", _col(P, 10, Y)),
                          Quantity("body after 10 cycles", "deg", _col(P, 10, BODY), "deg")])),
        Scenario("dash", "p50_from_rest", "player (0, 0) body 0 at rest, dash 50 for 5 cycles", src,
                 ((0.0, 0.0, 0.0, 0.0, 0.0),), None, _cmds(5, ("dash", 50.0, 0.0)),
                 (Quantity("speed after 1 cycle", "m/cycle", _speed(P, 1)),
                  Quantity("speed after 5 cycles", "m/cycle", _speed(P, 5)),
                  Quantity("x after 5 cycles", "m", _col(P, 5, X)))),
        Scenario("dash", "p100_from_0.8_cap", "player (0, 0) body 0 moving (0.8, 0), dash 100: 1.4 capped at "
                 "player_speed_max 1.05", src, ((0.0, 0.0, 0.0, 0.8, 0.0),), None, _cmds(1, ("dash", 100.0, 0.0)),
                 (Quantity("speed after 1 cycle", "m/cycle", _speed(P, 1)),
                  Quantity("x after 1 cycle", "m", _col(P, 1, X)))),
        Scenario("dash", "p-100_from_rest", "player (0, 0) body 0 at rest, dash -100: min_dash_power 0 in v19",
                 src, ((0.0, 0.0, 0.0, 0.0, 0.0),), None, _cmds(3, ("dash", -100.0, 0.0)),
                 (Quantity("speed after 3 cycles", "m/cycle", _speed(P, 3)),
                  Quantity("x after 3 cycles", "m", _col(P, 3, X)))),
        Scenario("dash", "p100_body45", "player (0, 0) body 45 at rest, dash 100 for 5 cycles", src,
                 ((0.0, 0.0, 45.0, 0.0, 0.0),), None, _cmds(5, ("dash", 100.0, 0.0)),
                 (Quantity("speed after 5 cycles", "m/cycle", _speed(P, 5)),
                  Quantity("direction after 5 cycles (rel. to 45)", "deg", _vdir(P, 5, 45.0)),
                  Quantity("x after 5 cycles", "m", _col(P, 5, X)),
                  Quantity("y after 5 cycles", "m", _col(P, 5, Y)))),
    ]
    return out


def _turn_scenarios() -> list[Scenario]:
    src = "§5.5; src/player.cpp Player::turn (moment / (1 + inertia_moment * |v|), noise 1 + U(-player_rand, player_rand))"
    out = []
    for speed, moment in ((0.0, 60.0), (0.0, 120.0), (0.0, -90.0), (0.2, 120.0), (0.4, 180.0), (1.0, 180.0)):
        nominal = moment / (1.0 + 5.0 * speed)
        out.append(Scenario("turn", f"m{moment:g}_v{speed:g}", f"player (0, 0) body 0 moving ({speed:g}, 0), turn "
                            f"{moment:g}: noise-free {nominal:g} deg", src, ((0.0, 0.0, 0.0, speed, 0.0),), None,
                            _cmds(1, ("turn", moment, 0.0)),
                            (Quantity("body after 1 cycle", "deg", _col(1, 1, BODY), "deg"),)))
    return out


def _collide_scenarios() -> list[Scenario]:
    src = "§5.7; src/stadium.cpp Stadium::collisions, calcCollisionPos, src/object.h MPObject::updateCollisionVel"
    return [
        Scenario("collide", "ball_into_player", "player (0, 0) at rest, ball (-1.5, 0) moving (1.3, 0): overlap "
                 "after the step", src, ((0.0, 0.0, 0.0, 0.0, 0.0),), (-1.5, 0.0, 1.3, 0.0), _cmds(1, NONE),
                 (Quantity("ball x", "m", _col(BALL, 1, X)), Quantity("ball vx", "m/cycle", _col(BALL, 1, VX)),
                  Quantity("player x", "m", _col(1, 1, X)), Quantity("player vx", "m/cycle", _col(1, 1, VX)),
                  Quantity("ball-player distance", "m", _gap(BALL, 1, 1)))),
        Scenario("collide", "player_into_player", "player 1 (0, 0) at rest, player 2 (1.0, 0) moving (-0.7, 0): "
                 "overlap after the step", src, ((0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 180.0, -0.7, 0.0)), None,
                 _cmds(1, NONE, NONE),
                 (Quantity("player 1 x", "m", _col(1, 1, X)), Quantity("player 2 x", "m", _col(2, 1, X)),
                  Quantity("player 1 vx", "m/cycle", _col(1, 1, VX)), Quantity("player 2 vx", "m/cycle", _col(2, 1, VX)),
                  Quantity("distance", "m", _gap(1, 2, 1)))),
        Scenario("collide", "head_on_offset", "player 1 (-0.5, 0) moving (0.5, 0), player 2 (0.5, 0.1) moving (-0.5, 0): "
                 "overlap after the step", src, ((-0.5, 0.0, 0.0, 0.5, 0.0), (0.5, 0.1, 180.0, -0.5, 0.0)), None,
                 _cmds(1, NONE, NONE),
                 (Quantity("player 1 y", "m", _col(1, 1, Y)), Quantity("player 2 y", "m", _col(2, 1, Y)),
                  Quantity("player 1 vx", "m/cycle", _col(1, 1, VX)), Quantity("player 2 vx", "m/cycle", _col(2, 1, VX)),
                  Quantity("distance", "m", _gap(1, 2, 1)))),
        Scenario("collide", "placed_overlap", "player 1 (0, 0), player 2 (0.3, 0), both at rest, placed overlapping "
                 "(the server separates them in the move, the simulator in the step)", src,
                 ((0.0, 0.0, 0.0, 0.0, 0.0), (0.3, 0.0, 0.0, 0.0, 0.0)), None, _cmds(1, NONE, NONE),
                 (Quantity("player 1 x", "m", _col(1, 1, X)), Quantity("player 2 x", "m", _col(2, 1, X)),
                  Quantity("distance", "m", _gap(1, 2, 1)))),
    ]


def _ended(o: np.ndarray) -> np.ndarray:
    """(reps, K) True where the see_global after step k shows the reset layout's ball: exactly
    (-L/2 + 4, -W/2 + 4) and at rest (src/referee.cpp KeepawayRef::resetField; never placed there by a probe)."""
    return ((o[:, :, BALL, X] == KA_RESET_BALL[0]) & (o[:, :, BALL, Y] == KA_RESET_BALL[1])
            & (o[:, :, BALL, VX] == 0.0) & (o[:, :, BALL, VY] == 0.0))


def _end_cycle(o: np.ndarray) -> np.ndarray:
    """The first step after which the episode had ended (1-based); K + 1 if none."""
    e = _ended(o)
    return np.where(e.any(axis=1), e.argmax(axis=1) + 1, e.shape[1] + 1).astype(float)


def _slot(o: np.ndarray, obj: int) -> np.ndarray:
    """Keeper slot (§6.3) of object `obj` after step 1: the nearest of the three keeper corners."""
    d = [np.hypot(o[:, 0, obj, X] - cx, o[:, 0, obj, Y] - cy) for cx, cy in KA_CORNERS]
    return np.argmin(np.stack(d, axis=1), axis=1)


def _corner_offset(obj: int, col: int, taker: bool = False) -> Callable[[np.ndarray], np.ndarray]:
    """|x - corner x| (col X) or |y - corner y| after step 1, the corner being the object's slot corner."""
    def f(o: np.ndarray) -> np.ndarray:
        if taker:
            c = np.full(len(o), KA_TAKER_CORNER[col])
        else:
            c = np.array([KA_CORNERS[s][col] for s in _slot(o, obj)])
        return np.abs(o[:, 0, obj, col] - c)
    return f


KEEPERS_FAR = ((5.0, 5.0, 0.0, 0.0, 0.0), (-5.0, 5.0, 0.0, 0.0, 0.0), (5.0, -5.0, 0.0, 0.0, 0.0))
TAKER2_FAR = (-5.0, -5.0, 0.0, 0.0, 0.0)
NONE5 = (NONE,) * 5


def _referee_scenarios() -> list[Scenario]:
    src = "§6.1, §6.3; src/referee.cpp KeepawayRef::analyse, ballInKeepawayArea, resetField"
    q_end = Quantity("cycles until the episode ends", "cycles", _end_cycle, "count")
    out = [Scenario(
        "referee", "reset_layout", "3 keepers (body 30) and 2 takers inside, ball placed at rest at (15, 0) outside "
        "the 20 x 20 region: the episode ends ('o') and the field is reset; state after the step",
        src, ((5.0, 5.0, 30.0, 0.0, 0.0), (-5.0, 5.0, 30.0, 0.0, 0.0), (5.0, -5.0, 30.0, 0.0, 0.0),
              (0.0, -5.0, 30.0, 0.0, 0.0), (3.0, -5.0, 30.0, 0.0, 0.0)),
        (15.0, 0.0, 0.0, 0.0), (NONE5,),
        (Quantity("episode ended", "share", lambda o: _ended(o)[:, 0].astype(float), "count"),
         Quantity("ball x after the reset", "m", _col(BALL, 1, X)), Quantity("ball y after the reset", "m", _col(BALL, 1, Y)),
         Quantity("keeper 1 in slot 0 (corner -L/2, -W/2)", "share", lambda o: (_slot(o, 1) == 0).astype(float), "count"),
         Quantity("keeper 1 in slot 1 (corner +L/2, -W/2)", "share", lambda o: (_slot(o, 1) == 1).astype(float), "count"),
         Quantity("keepers 2, 3 in the next slots (rotation)", "share",
                  lambda o: ((_slot(o, 2) == (_slot(o, 1) + 1) % 3) & (_slot(o, 3) == (_slot(o, 1) + 2) % 3)).astype(float),
                  "count"),
         Quantity("keeper 1 |x - corner x|", "m", _corner_offset(1, X)),
         Quantity("keeper 1 |y - corner y|", "m", _corner_offset(1, Y)),
         Quantity("keeper 3 |x - corner x|", "m", _corner_offset(3, X)),
         Quantity("taker 1 |x - corner x| (corner -L/2, +W/2)", "m", _corner_offset(4, X, True)),
         Quantity("taker 2 |y - corner y|", "m", _corner_offset(5, Y, True)),
         Quantity("taker 1 - taker 2 distance", "m", _gap(4, 5, 1)),
         Quantity("keeper 2 speed after the reset", "m/cycle", _speed(2, 1)),
         Quantity("keeper 1 body after the reset (the server keeps it; version 0 draws U(-180, 180), §6.3 / §17 Q14)",
                  "deg", _col(1, 1, BODY), "deg")),
        mode="keepaway")]
    cleanup = ((0, 15.0, 0.0, 0.0, 0.0),)  # the last cycle ends any episode still going: every repetition ends reset
    players = KEEPERS_FAR + ((0.0, -5.0, 0.0, 0.0, 0.0), (3.0, -5.0, 0.0, 0.0, 0.0))
    for name, ball in (("out_ball_at_rest_x9.99", (9.99, 0.0, 0.0, 0.0)), ("out_ball_at_rest_x10.0", (10.0, 0.0, 0.0, 0.0)),
                       ("out_ball_at_rest_y-9.99", (0.0, -9.99, 0.0, 0.0)), ("out_ball_at_rest_y-10.0", (0.0, -10.0, 0.0, 0.0)),
                       ("out_ball_rolling_out", (9.0, 2.0, 1.2, 0.0))):
        out.append(Scenario("referee", name, f"ball at ({ball[0]:g}, {ball[1]:g}) velocity ({ball[2]:g}, {ball[3]:g}), "
                            "nobody within 1.085; in the region while |x| < L/2 and |y| < W/2 (strict)", src, players,
                            ball, (NONE5, NONE5), (q_end,), mode="keepaway", moves=((), cleanup)))
    K = 9
    near = (0.0, 0.0, 0.0, 0.0, 0.0)
    away = (-3.0, 0.0, 0.0, 0.0, 0.0)
    base = {"taker_near_0.5": (KEEPERS_FAR + (near, TAKER2_FAR), (0.5, 0.0), (), "taker 1 at 0.5 m from the ball"),
            "taker_and_keeper_near": (((1.0, 0.0, 0.0, 0.0, 0.0),) + KEEPERS_FAR[1:] + (near, TAKER2_FAR), (0.5, 0.0), (),
                                      "taker 1 and keeper 1 both at 0.5 m (a taker counts even beside a keeper)"),
            "taker_at_1.08": (KEEPERS_FAR + (near, TAKER2_FAR), (1.08, 0.0), (), "taker 1 at 1.08 m (< 1.085)"),
            "taker_at_1.09": (KEEPERS_FAR + (near, TAKER2_FAR), (1.09, 0.0), (), "taker 1 at 1.09 m (not < 1.085)"),
            "keeper_only_near": ((near,) + KEEPERS_FAR[1:] + ((-5.0, 5.0, 0.0, 0.0, 0.0), TAKER2_FAR), (0.5, 0.0), (),
                                 "keeper 1 at 0.5 m, no taker near"),
            "taker_gap_nobody": (KEEPERS_FAR + (near, TAKER2_FAR), (0.5, 0.0),
                                 {2: ((4, *away[:2], 0.0, 0.0),), 3: ((4, *near[:2], 0.0, 0.0),)},
                                 "taker 1 near, moved 3 m away before step 3 (nobody near), back before step 4"),
            "taker_gap_keeper": (KEEPERS_FAR + (near, TAKER2_FAR), (0.5, 0.0),
                                 {2: ((4, *away[:2], 0.0, 0.0), (1, 1.0, 0.0, 0.0, 0.0)),
                                  3: ((1, *KEEPERS_FAR[0][:2], 0.0, 0.0), (4, *near[:2], 0.0, 0.0))},
                                 "taker 1 near; before step 3 it leaves and keeper 1 comes to 0.5 m; before step 4 they swap back")}
    for name, (pl, (bx, by), mv, what) in base.items():
        moves = [()] * K
        for k, m in (mv.items() if mv else ()):
            moves[k] = m
        moves[K - 1] = cleanup
        out.append(Scenario("referee", name, f"ball at rest at ({bx:g}, {by:g}); {what}; the episode ends 't' on the "
                            f"step after the 4th counted cycle; {K} cycles, the last one moves the ball out ({K} = no end "
                            "before it)", src, pl, (bx, by, 0.0, 0.0), (NONE5,) * K, (q_end,), mode="keepaway",
                            moves=tuple(moves)))
    return out


def scenarios(probes: tuple[str, ...] | list[str] | None = None) -> list[Scenario]:
    """The scenarios of the named probes (all of PROBES when None), in PROBES order."""
    chosen = _check_probes(probes)
    make = {"ball": _ball_scenarios, "kick": _kick_scenarios, "dash": _dash_scenarios, "turn": _turn_scenarios,
            "collide": _collide_scenarios, "referee": _referee_scenarios}
    return [s for p in PROBES if p in chosen for s in make[p]()]


def _check_probes(probes: tuple[str, ...] | list[str] | None) -> tuple[str, ...]:
    if probes is None:
        return PROBES
    probes = tuple(probes)
    bad = [p for p in probes if p not in PROBES]
    if bad or not probes:
        raise ValueError(f"probes={','.join(probes)!r}: expected a comma-separated subset of {','.join(PROBES)}")
    return probes


# ------------------------------------------------------------------------------------------------
# statistics
# ------------------------------------------------------------------------------------------------
def quantum(kind: str, real_mean: float, noisy: bool = False) -> float:
    """Allowance for the log's resolution: 6 significant digits (num); whole degrees (deg), needed only where
    both sides are noise-free (a noisy angle is rounded the same way on both sides)."""
    if kind == "deg":
        return 0.0 if noisy else 1.0
    if kind == "count":
        return 0.0
    return 1e-5 * max(1.0, abs(real_mean)) if math.isfinite(real_mean) else 0.0


def se_of_sd(x: np.ndarray) -> float:
    """Large-sample standard error of the sample sd, from the fourth central moment (0 for constant data)."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 2:
        return math.nan
    s = float(x.std(ddof=1))
    if s == 0.0:
        return 0.0
    m4 = float(np.mean((x - x.mean()) ** 4))
    return math.sqrt(max(m4 - s ** 4, 0.0) / (4.0 * s * s * n))


def ks_2samp(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Two-sample Kolmogorov-Smirnov distance and its asymptotic p-value (Kolmogorov's series)."""
    a, b = np.sort(np.asarray(a, dtype=float)), np.sort(np.asarray(b, dtype=float))
    if len(a) == 0 or len(b) == 0:
        return math.nan, math.nan
    grid = np.concatenate([a, b])
    d = float(np.max(np.abs(np.searchsorted(a, grid, side="right") / len(a)
                            - np.searchsorted(b, grid, side="right") / len(b))))
    ne = len(a) * len(b) / (len(a) + len(b))
    lam = (math.sqrt(ne) + 0.12 + 0.11 / math.sqrt(ne)) * d
    if lam < 1e-3:
        return d, 1.0
    p = 2.0 * sum((-1) ** (k - 1) * math.exp(-2.0 * k * k * lam * lam) for k in range(1, 101))
    return d, float(min(max(p, 0.0), 1.0))


COLUMNS = ("probe", "scenario", "quantity", "unit", "n_real", "n_sim", "real_mean", "real_sd", "sim_mean", "sim_sd",
           "diff", "tol", "z", "sd_ok", "ks_d", "ks_p", "inside_noise")


def compare(real: np.ndarray, sim: np.ndarray, kind: str = "num") -> dict:
    """Statistics of one quantity, real vs sim (per-repetition values); see the module docstring for inside_noise."""
    real, sim = np.asarray(real, dtype=float), np.asarray(sim, dtype=float)
    if real.ndim != 1 or sim.ndim != 1 or len(real) < 2 or len(sim) < 2:
        raise ValueError(f"compare: expected two 1-D samples of at least 2 values, got shapes {real.shape} and {sim.shape}")
    if not (np.all(np.isfinite(real)) and np.all(np.isfinite(sim))):
        raise ValueError("compare: non-finite values")
    if kind not in ("num", "deg", "count"):
        raise ValueError(f"compare: kind={kind!r}; expected num, deg or count")
    rm, sm = float(real.mean()), float(sim.mean())
    rs, ss = float(real.std(ddof=1)), float(sim.std(ddof=1))
    noisy = rs > quantum(kind, rm) or ss > quantum(kind, rm)
    q = quantum(kind, rm, noisy)
    se = math.sqrt(rs ** 2 / len(real) + ss ** 2 / len(sim))
    tol = max(2.0 * se, q)
    diff = sm - rm
    mean_ok = abs(diff) <= tol
    sd_ok: bool | None = None
    if noisy:
        sd_ok = abs(ss - rs) <= max(2.0 * math.hypot(se_of_sd(real), se_of_sd(sim)), q)
    ks_d, ks_p = ks_2samp(real, sim) if noisy else (math.nan, math.nan)
    return {"n_real": len(real), "n_sim": len(sim), "real_mean": rm, "real_sd": rs, "sim_mean": sm, "sim_sd": ss,
            "diff": diff, "tol": tol, "z": diff / se if noisy and se > 0 else math.nan,
            "sd_ok": sd_ok, "ks_d": ks_d, "ks_p": ks_p, "inside_noise": bool(mean_ok and (sd_ok is not False))}


def table(scs: list[Scenario], real: dict[str, np.ndarray], sim: dict[str, np.ndarray]) -> list[dict]:
    """One row per quantity of every scenario; real[name] / sim[name] are observation arrays (reps, K, 1+N, 5)."""
    rows = []
    for s in scs:
        for q in s.quantities:
            r = compare(q.fn(real[s.name]), q.fn(sim[s.name]), q.kind)
            rows.append({"probe": s.probe, "scenario": s.name, "quantity": q.name, "unit": q.unit, **r})
    return rows


def control_table(scs: list[Scenario], real: dict[str, np.ndarray]) -> list[dict]:
    """The same table for the real server against itself (odd vs even repetitions): the test's false-alarm rate."""
    return table(scs, {k: v[0::2] for k, v in real.items()}, {k: v[1::2] for k, v in real.items()})


# ------------------------------------------------------------------------------------------------
# sim side
# ------------------------------------------------------------------------------------------------
def quantise(obs: np.ndarray) -> np.ndarray:
    """The see_global's resolution: 6 significant digits for x, y, vx, vy; body in whole degrees (rint)."""
    out = np.array([float(f"{v:.6g}") for v in obs.ravel()]).reshape(obs.shape)
    out[..., BODY] = np.rint(obs[..., BODY])
    return out


def run_sim(scs: list[Scenario], reps: int, seed: int = 0, version: int = 1) -> dict[str, np.ndarray]:
    """Each scenario `reps` times through sim/physics.step (profile modern, dynamics `version`: TaskSpec.version),
    quantised like the see_global.

    `physics` scenarios: sim/physics.step alone (the real server runs no referee). `keepaway` scenarios: the
    engine's cycle order (sim/engine.run_field, §5.2): step, cycle + 1, ball-stuck referee, keepaway referee
    (sim/referee.judge), end_episode with the reset layout (sim/referee.reset_field), on a 3v2 20 x 20 task.
    Every scenario has its own field stream (`field_seeds(seed, 1, first=i)`, i its index in `scenarios()`),
    so its numbers do not depend on which other probes run. Objects of the roster that a scenario does not
    place stand parked and at rest on both sides.
    """
    from ..sim import params, physics, referee
    from ..sim.world import (BVX, BVY, BX, BY, CYCLE, EP_NUMBER, PBODY, PVX, PVY, PX, PY, STUCK_X, STUCK_Y, World,
                             field_seeds)
    from ..task import TaskSpec

    if reps < 2:
        raise ValueError(f"reps={reps}: expected at least 2")
    names = {"": physics.CMD_NONE, "kick": physics.CMD_KICK, "dash": physics.CMD_DASH, "turn": physics.CMD_TURN}
    task = TaskSpec(profile="modern", keepers=3, takers=2, length=2 * KA_HALF, width=2 * KA_HALF, version=version)
    prm = params.build(task)
    out: dict[str, np.ndarray] = {}
    every = [s.name for s in scenarios(None)]
    for i, sc in enumerate(scs):
        n = len(ROSTERS[sc.mode])
        w = World(task, field_seeds(seed, 1, first=every.index(sc.name) if sc.name in every else 1000 + i), prm)
        players, ball = w.players[0, :n], w.ball[0]
        cmds = np.zeros((n, 3))
        scratch = np.zeros((n + 1, 5))
        obs = np.zeros((reps, sc.cycles, 1 + n, 5))
        for r in range(reps):
            players[:] = 0.0
            for p in range(n):
                players[p, PX], players[p, PY] = _park(p + 1)
            for p, (x, y, body, vx, vy) in enumerate(sc.players):
                players[p, PX], players[p, PY], players[p, PBODY], players[p, PVX], players[p, PVY] = x, y, body, vx, vy
            ball[:] = (*BALL_PARK, 0.0, 0.0) if sc.ball is None else sc.ball
            w.fi[0, :] = 0
            w.fi[0, EP_NUMBER] = 1
            w.ff[0, STUCK_X], w.ff[0, STUCK_Y] = ball[BX], ball[BY]
            for k, row in enumerate(sc.commands):
                for obj, x, y, vx, vy in sc.moves_at(k) if k > 0 else ():
                    if obj == 0:
                        ball[:] = (x, y, vx, vy)
                    else:  # a trainer move (move (player ...) x y) keeps body and velocity; with a velocity, body 0
                        players[obj - 1, PX], players[obj - 1, PY] = x, y
                        if vx != 0.0 or vy != 0.0:
                            players[obj - 1, PVX], players[obj - 1, PVY], players[obj - 1, PBODY] = vx, vy, 0.0
                    if obj > 0:
                        physics.resolve_collisions(w.rng, 0, players, ball, scratch)  # Stadium::movePlayer
                cmds[:] = 0.0
                for p, (c, a, b) in enumerate(row):
                    cmds[p] = (names[c], a, b)
                physics.step(w.rng, 0, prm, players, ball, cmds, scratch)
                if sc.mode == "keepaway":
                    w.fi[0, CYCLE] += 1
                    if referee.ball_stuck_enabled(prm):
                        referee.ball_stuck_referee(0, w.prm, w.players, w.ball, w.fi, w.ff)
                    reason = referee.judge(0, prm, w.players, w.ball, w.fi)
                    if reason != 0:
                        referee.end_episode(0, prm, w.players, w.ball, w.fi, w.ff, w.kbook, w.mem, w.rng, reason)
                obs[r, k, BALL, :4] = ball[[BX, BY, BVX, BVY]]
                obs[r, k, 1:, :] = players[:, [PX, PY, PVX, PVY, PBODY]]
            obs[r, :, BALL, BODY] = np.nan
        out[sc.name] = quantise(obs)
    return out


# ------------------------------------------------------------------------------------------------
# real side: the UDP clients (run inside the network namespace by _worker_main)
# ------------------------------------------------------------------------------------------------
_NUM = r"(-?[0-9.]+(?:e[-+]?[0-9]+)?)"
_BALL_RE = re.compile(r"\(\(b\) " + " ".join([_NUM] * 4) + r"\)")
_PLAYER_RE = re.compile(r"\(\(p \"([^\"]+)\" (\d+)(?: goalie)?\) " + " ".join([_NUM] * 6))
_TIME_RE = re.compile(r"^\(see_global (\d+)")


def parse_see_global(msg: str, roster: tuple[tuple[str, int], ...]) -> tuple[int, np.ndarray]:
    """(time, state (1 + len(roster), 5)) from a trainer's see_global (src/visualsendercoach.cpp,
    serializercoachstdv*.cpp): row 0 the ball (x, y, vx, vy, nan), row i the player roster[i - 1] = (team, unum)
    (x, y, vx, vy, body); players not in the message nan."""
    m = _TIME_RE.match(msg)
    b = _BALL_RE.search(msg)
    if not m or not b:
        raise ProbeError(f"unreadable see_global: {msg[:120]!r}")
    st = np.full((1 + len(roster), 5), np.nan)
    st[0, :4] = [float(v) for v in b.groups()]
    row = {who: i + 1 for i, who in enumerate(roster)}
    for pm in _PLAYER_RE.finditer(msg):
        i = row.get((pm.group(1), int(pm.group(2))))
        if i is not None:
            x, y, vx, vy, body, _neck = (float(v) for v in pm.groups()[2:])
            st[i] = (x, y, vx, vy, body)
    return int(m.group(1)), st


class _Client:
    """One UDP client of the server; after the init reply it talks to the server's dedicated port."""

    def __init__(self, name: str, port: int) -> None:
        self.name = name
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.dest = ("127.0.0.1", port)
        self.inbox: list[str] = []

    def send(self, msg: str) -> None:
        self.sock.sendto(msg.encode() + b"\0", self.dest)

    def recv(self, timeout: float) -> str | None:
        r, _, _ = select.select([self.sock], [], [], max(timeout, 0.0))
        if not r:
            return None
        data, addr = self.sock.recvfrom(65536)
        self.dest = addr
        return data.split(b"\0", 1)[0].decode(errors="replace")

    def wait_for(self, pred: Callable[[str], bool], timeout: float, what: str) -> str:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            msg = self.recv(left) if left > 0 else None
            if msg is None:
                raise ProbeError(f"{self.name}: no {what} from rcssserver within {timeout:g} s")
            if msg.startswith("(error"):
                raise ProbeError(f"{self.name}: rcssserver answered {msg[:100]}")
            self.inbox.append(msg)
            if pred(msg):
                return msg

    def close(self) -> None:
        self.sock.close()


def _params(msg: str) -> dict[str, str]:
    return dict(re.findall(r"\((\w+) ([^()\s]+)\)", msg))


class RealSession:
    """A trainer and the scripted players of `roster` connected to a server in synch mode (inside its namespace)."""

    def __init__(self, port: int, roster: tuple[tuple[str, int], ...], msg_timeout: float = 10.0,
                 server_err: Path | None = None) -> None:
        self.roster, self.n, self.timeout = roster, len(roster), msg_timeout
        self.server_err, self.err_seen, self.missed = server_err, 0, 0
        self.coach = _Client("trainer", port + 1)
        self.players: list[_Client] = []
        self.time = -1
        self.info: dict = {}
        try:
            self._connect(port)
        except BaseException:
            self.close()
            raise

    def _connect(self, port: int) -> None:
        for attempt in range(int(self.timeout)):  # the server may still be opening its sockets
            self.coach.send("(init (version 15))")
            try:
                self.coach.wait_for(lambda m: m.startswith("(init ok"), 1.0, "(init ok)")
                break
            except ProbeError:
                if attempt == int(self.timeout) - 1:
                    raise ProbeError(f"trainer: no (init ok) from rcssserver within {self.timeout:g} s")
        sp = self.coach.wait_for(lambda m: m.startswith("(server_param"), self.timeout, "server_param")
        self.info["server_param"] = _params(sp)
        for u, (team, unum) in enumerate(self.roster, start=1):
            c = _Client(f"player {team} {unum}", port)
            self.players.append(c)
            c.send(f"(init {team} (version 15))")
            reply = c.wait_for(lambda m: m.startswith("(init "), self.timeout, "(init ...) reply")
            if not re.match(rf"\(init [lr] {unum} ", reply):
                raise ProbeError(f"player {team} {unum}: unexpected init reply {reply[:60]!r}")
            if u == 1:
                pt = c.wait_for(lambda m: m.startswith("(player_type (id 0)"), self.timeout, "player_type 0")
                self.info["player_type_0"] = _params(pt)
        self.coach.send("(eye on)")
        self.coach.wait_for(lambda m: m.startswith("(ok eye on"), self.timeout, "(ok eye on)")
        self._wait_think()

    def _wait_think(self) -> np.ndarray:
        """Wait for every client's (think); the trainer's last see_global before it is the state."""
        see: str | None = None
        while True:
            m = self.coach.wait_for(lambda m: m.startswith("(see_global") or m == "(think)", self.timeout,
                                    "(think) or see_global")
            if m == "(think)":
                break
            see = m
        for c in self.players:
            c.wait_for(lambda m: m == "(think)", self.timeout, "(think)")
        for c in [self.coach] + self.players:
            c.inbox.clear()
        if see is None:
            raise ProbeError("trainer: (think) without a see_global before it")
        t, st = parse_see_global(see, self.roster)
        self.time = t
        return st

    def cycle(self, moves: list[str], cmds: list[str]) -> tuple[int, np.ndarray]:
        """One cycle after a (think): trainer commands (each confirmed), player commands, every (done); then
        the next (think). Returns (see_global time, state after the step)."""
        for m in moves:
            self.coach.send(m)
        for m in moves:
            self.coach.wait_for(lambda r: r.startswith("(ok "), self.timeout, f"ok for {m}")
        for c, cmd in zip(self.players, cmds):
            if cmd:
                c.send(cmd)
            c.send("(done)")
        self.coach.send("(done)")
        st = self._wait_think()
        return self.time, st

    def placement(self, sc: Scenario) -> list[str]:
        """Trainer commands for the scenario's initial state: `(recover)` (stamina, effort, recovery and the
        stamina capacity back to their start values, src/stadium.cpp `Stadium::recoveryPlayers`, as at every
        keepaway reset), park the ball and every player, then place."""
        mv = ["(recover)", f"(move (ball) {BALL_PARK[0]:g} {BALL_PARK[1]:g} 0 0 0)"]
        mv += [f"(move (player {t} {u}) {_park(i)[0]:g} {_park(i)[1]:g} 0 0 0)" for i, (t, u) in enumerate(self.roster, 1)]
        for (t, u), (x, y, body, vx, vy) in zip(self.roster, sc.players):
            mv.append(f"(move (player {t} {u}) {_num(x)} {_num(y)} {_num(body)} {_num(vx)} {_num(vy)})")
        if sc.ball is not None:
            mv.append(self._move(0, *sc.ball))
        return mv

    def _move(self, obj: int, x: float, y: float, vx: float, vy: float) -> str:
        """A trainer move of the ball (obj 0) or of player roster[obj - 1], keeping a player's body angle."""
        if obj == 0:
            return f"(move (ball) {_num(x)} {_num(y)} 0 {_num(vx)} {_num(vy)})"
        t, u = self.roster[obj - 1]
        return f"(move (player {t} {u}) {_num(x)} {_num(y)})" if vx == vy == 0.0 else \
            f"(move (player {t} {u}) {_num(x)} {_num(y)} 0 {_num(vx)} {_num(vy)})"

    def _new_misses(self) -> int:
        """'Someone missed a cycle' lines the server wrote since the last call (src/stadium.cpp doSendThink: it
        stepped without some client's (done) after 1.25 s, so that cycle's commands landed one step late)."""
        if self.server_err is None:
            return 0
        try:
            size = self.server_err.stat().st_size
        except FileNotFoundError:
            return 0
        if size <= self.err_seen:
            return 0
        with open(self.server_err, "rb") as f:
            f.seek(self.err_seen)
            text = f.read(size - self.err_seen).decode(errors="replace")
        self.err_seen = size
        n = text.count("Someone missed a cycle")
        self.missed += n
        return n

    def _resync(self) -> None:
        """After a missed cycle every client has one (think) more queued than it answered: read everything
        queued, so that the next cycle answers the server's latest (think)."""
        time.sleep(0.3)
        see = None
        for c in [self.coach] + self.players:
            while (m := c.recv(0.0)) is not None:
                if c is self.coach and m.startswith("(see_global"):
                    see = m
        if see is not None:
            self.time = parse_see_global(see, self.roster)[0]

    def run(self, sc: Scenario, reps: int, max_redo: int = 20) -> tuple[np.ndarray, int]:
        """`reps` repetitions of one scenario; (observations (reps, K, 1 + n, 5), repetitions redone).

        A repetition is repeated when its see_global times are not consecutive or the server logged a missed
        cycle during it (a client's (done) came after 1.25 s: the commands of that cycle were applied a step late).
        """
        obs = np.full((reps, sc.cycles, 1 + self.n, 5), np.nan)
        redo = 0
        r = 0
        self._new_misses()
        while r < reps:
            t0 = self.time
            ok = True
            for k, row in enumerate(sc.commands):
                cmds = [_command(*c) for c in row] + [""] * (self.n - len(row))
                moves = self.placement(sc) if k == 0 else [self._move(*m) for m in sc.moves_at(k)]
                t, st = self.cycle(moves, cmds)
                ok = ok and t == t0 + k + 1
                obs[r, k] = st
            if self._new_misses():
                ok = False
                self._resync()
            if ok:
                r += 1
            else:
                redo += 1
                if redo > max_redo:
                    raise ProbeError(f"{sc.name}: more than {max_redo} repetitions with a missed cycle (a late client)")
        return obs, redo

    def close(self) -> None:
        for c in [self.coach] + self.players:
            try:
                c.send("(bye)")
            except OSError:
                pass
            c.close()


def _command(name: str, a: float, b: float) -> str:
    if name == "":
        return ""
    if name == "kick":
        return f"(kick {_num(a)} {_num(b)})"
    return f"({name} {_num(a)})"


def server_command(server: str | Path, port: int = 6000, mode: str = "physics") -> list[str]:
    """The probe server's command line: synch mode, keepaway.sh's stamina_inc_max, no logs, everything else
    rcssserver 19's defaults. `physics`: coach mode without referees, keepaway=0. `keepaway`: coach mode with the
    referees (coach_w_referee=1) and keepaway=1 on a 20 x 20 region, started by the trainer (keepaway_start=-1),
    with keepaway.sh's half_time=-1, use_offside=0 and forbid_kick_off_offside=0."""
    opts: dict[str, object] = {"port": port, "coach_port": port + 1, "olcoach_port": port + 2, "coach": 1,
                               "synch_mode": 1, "stamina_inc_max": 3500, "game_logging": 0, "text_logging": 0,
                               "keepaway_logging": 0}
    if mode == "physics":
        opts["keepaway"] = 0
    elif mode == "keepaway":
        opts.update({"coach_w_referee": 1, "keepaway": 1, "keepaway_length": int(2 * KA_HALF),
                     "keepaway_width": int(2 * KA_HALF), "keepaway_start": -1, "half_time": -1, "use_offside": 0,
                     "forbid_kick_off_offside": 0})
    else:
        raise ValueError(f"mode={mode!r}: expected physics or keepaway")
    return [str(server)] + [f"server::{k}={v}" for k, v in opts.items()]


def _start_server(job: dict, mode: str, work: Path) -> subprocess.Popen:
    """Start rcssserver for `mode` (PID appended to work/pids) and wait for its ready line."""
    out, err = work / f"server-{mode}.out", work / f"server-{mode}.err"
    cmd = ["stdbuf", "-oL", "-eL"] + server_command(job["server"], job["port"], mode)
    srv = subprocess.Popen(cmd, cwd=work, env={**os.environ, "HOME": str(work / "home")}, stdin=subprocess.DEVNULL,
                           stdout=open(out, "w"), stderr=open(err, "w"))
    with open(work / "pids", "a") as f:
        f.write(f"server-{mode} {srv.pid}\n")
    deadline = time.monotonic() + job["startup_s"]
    while READY_LINE not in out.read_text(errors="replace"):
        if srv.poll() is not None:
            lines = err.read_text(errors="replace").strip().splitlines()
            raise ProbeError(f"rcssserver exited at start-up ({srv.returncode})" + (f": {lines[-1][:200]}" if lines else ""))
        if time.monotonic() > deadline:
            raise ProbeError(f"rcssserver not up within {job['startup_s']:g} s")
        time.sleep(0.05)
    return srv


def _worker_main(argv: list[str] | None = None) -> int:
    """Inside the network namespace: one server per mode, run the job, write the observations (job.json -> obs.npz)."""
    job = json.loads(Path((sys.argv[1:] if argv is None else argv)[0]).read_text())
    work = Path(job["work"])
    scs = scenarios(job["probes"])
    arrays: dict[str, np.ndarray] = {}
    info: dict = {"redone": {}, "modes": {}}
    try:
        for mode in ("physics", "keepaway"):
            of_mode = [s for s in scs if s.mode == mode]
            if not of_mode:
                continue
            srv: subprocess.Popen | None = None
            sess: RealSession | None = None
            try:
                srv = _start_server(job, mode, work)
                sess = RealSession(job["port"], ROSTERS[mode], job["msg_timeout_s"], work / f"server-{mode}.err")
                sess.cycle(["(change_mode play_on)"], [""] * sess.n)
                t0, cycles0 = time.monotonic(), sess.time
                for sc in of_mode:
                    arrays[sc.name], info["redone"][sc.name] = sess.run(sc, job["reps"])
                wall = time.monotonic() - t0
                info.update({k: v for k, v in sess.info.items() if k not in info})
                info["modes"][mode] = {"cycles": sess.time - cycles0, "wall_s": wall, "missed_cycles": sess.missed,
                                       "cycles_per_s": (sess.time - cycles0) / wall if wall > 0 else math.nan,
                                       "server_command": shlex.join(server_command(job["server"], job["port"], mode))}
            finally:
                if sess is not None:
                    sess.close()
                if srv is not None:
                    _stop([srv.pid])
                    srv.wait(timeout=10)
        modes = info["modes"].values()
        info["cycles"] = sum(m["cycles"] for m in modes)
        info["real_wall_s"] = sum(m["wall_s"] for m in modes)
        info["cycles_per_s"] = info["cycles"] / info["real_wall_s"] if info["real_wall_s"] > 0 else math.nan
        info["server_command"] = "; ".join(m["server_command"] for m in modes)
        np.savez_compressed(work / "obs.npz", **arrays)
        (work / "real.json").write_text(json.dumps(info, indent=1))
        return 0
    except ProbeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def run_real(prefix: str | Path, scs: list[Scenario], reps: int, work: Path, *, port: int = 6000,
             timeout_s: float = 1800.0, startup_s: float = 20.0, msg_timeout_s: float = 10.0,
             netns: bool = True) -> tuple[dict[str, np.ndarray], dict]:
    """The scenarios on the real server (`<prefix>/bin/rcssserver`), run by a worker in its own network namespace.

    One-line ProbeError, every started process stopped, when the binary is missing, the server does not come
    up within `startup_s`, a message does not come within `msg_timeout_s`, or the run exceeds `timeout_s`.
    """
    server = Path(prefix).resolve() / "bin" / "rcssserver"
    if not (server.is_file() and os.access(server, os.X_OK)):
        raise ProbeError(f"missing binary: {server}; build with python -m keepaway_bench.validation.build ...")
    if netns and shutil.which("unshare") is None:
        raise ProbeError("unshare not found (util-linux); pass netns=False to probe on the host's loopback")
    (work / "home").mkdir(exist_ok=True)
    names = sorted({s.probe for s in scs}, key=PROBES.index)
    if [s.name for s in scenarios(names)] != [s.name for s in scs]:
        raise ValueError("run_real: scs must be scenarios(probes) for some probes")
    job = {"work": str(work), "server": str(server), "probes": names, "reps": reps, "port": port,
           "startup_s": startup_s, "msg_timeout_s": msg_timeout_s}
    (work / "job.json").write_text(json.dumps(job))
    code = "import sys; from keepaway_bench.validation.probes import _worker_main; raise SystemExit(_worker_main())"
    argv = [sys.executable, "-c", code, str(work / "job.json")]
    if netns:
        argv = ["unshare", "-n", "sh", "-c", 'ip link set lo up || { echo "error: ip link set lo up failed" >&2; exit 97; }; '
                'exec "$@"', "sh"] + argv
    pkg_root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": pkg_root + os.pathsep + os.environ.get("PYTHONPATH", "")}
    w = subprocess.Popen(argv, cwd=work, env=env, stdin=subprocess.DEVNULL, stdout=open(work / "worker.out", "w"),
                         stderr=open(work / "worker.err", "w"), start_new_session=True)
    try:
        try:
            rc = w.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise ProbeError(f"real probes exceeded timeout_s={timeout_s:g}")
    finally:
        pids = [int(p) for ln in (work / "pids").read_text().splitlines() if (p := ln.split()[-1]).isdigit()] \
            if (work / "pids").is_file() else []
        _stop([p for p in pids if _alive(p)])
        if w.poll() is None:
            _stop([w.pid])
        try:
            os.killpg(w.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        w.wait(timeout=10)
    if rc != 0:
        err = [ln for ln in (work / "worker.err").read_text(errors="replace").splitlines() if ln.strip()]
        line = next((ln for ln in reversed(err) if ln.startswith("error: ")), err[-1] if err else f"exit {rc}")
        raise ProbeError(line.removeprefix("error: ")[:300])
    with np.load(work / "obs.npz") as z:
        obs = {k: z[k] for k in z.files}
    return obs, json.loads((work / "real.json").read_text())


# ------------------------------------------------------------------------------------------------
# the whole run and its files
# ------------------------------------------------------------------------------------------------
def _fmt(v: object) -> str:
    if isinstance(v, bool) or v is None:
        return "" if v is None else ("yes" if v else "no")
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        if math.isinf(v):
            return "inf"
        return f"{v:.6g}"
    return str(v)


def _markdown(rows: list[dict], command: str, meta: dict) -> str:
    cols = ("probe", "scenario", "quantity", "unit", "n_real", "real_mean", "real_sd", "sim_mean", "sim_sd", "diff",
            "tol", "z", "sd_ok", "ks_p", "inside_noise")
    out = ["# Physics probes: rcssserver 19 vs the simulator (task.profile=modern)", "",
           f"Made by `{command}` ({meta['wall_s']:.0f} s wall; real server {meta['real'].get('cycles_per_s', math.nan):.0f} "
           f"cycles/s; {meta['reps']} repetitions per scenario on each side; sim seed {meta['seed']}).", "",
           f"Server: rcssserver {meta.get('server_version') or '?'} ({meta.get('server_flags') or '?'}), "
           f"`{meta['real'].get('server_command', '')}`.", "",
           "Each repetition starts from the same initial state. inside_noise: |sim mean - real mean| <= tol = "
           "max(2 combined standard errors, the log's quantum), and where there is noise |sim sd - real sd| <= "
           "2 combined standard errors of the sd (sd_ok); z = difference / combined standard error; ks_p = two-sample "
           "Kolmogorov-Smirnov p-value (information only). Details: keepaway_bench/validation/probes.py.", "",
           f"Outside the noise: {sum(not r['inside_noise'] for r in rows)} of {len(rows)} rows. Control, the same test "
           f"on the real server against itself (odd vs even repetitions, half the sample each): "
           f"{meta['control_outside_noise']} of {len(rows)} rows outside; that many are expected by chance.", "",
           "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        out.append("| " + " | ".join(_fmt(r[c]) if c != "inside_noise" else ("yes" if r[c] else "**no**") for c in cols) + " |")
    out += ["", "## Scenarios", ""]
    for s in meta["scenarios"]:
        out.append(f"- `{s['name']}` ({s['probe']}): {s['what']}. Source: {s['source']}.")
    return "\n".join(out) + "\n"


def run_probes(prefix: str | Path, out: str | Path, reps: int = 200, probes: list[str] | tuple[str, ...] | None = None,
               *, seed: int = 0, port: int = 6000, timeout_s: float = 1800.0, startup_s: float = 20.0,
               msg_timeout_s: float = 10.0, netns: bool = True, command: str | None = None,
               version: int = 1) -> list[dict]:
    """Run the probes on both sides and write out/physics.{csv,md,json} and out/real_probes.npz; returns the rows.
    The simulator runs the dynamics `version` (TaskSpec.version; 1, the real server's where measured, by default).

    Everything is written into a temporary folder beside `out` and renamed to `out` at the end (an existing
    `out` is replaced only then); on any error the temporary folder is removed and `out` is untouched.
    """
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 4:  # the control halves need 2 each
        raise ValueError(f"reps={reps!r}: expected an integer >= 4")
    scs = scenarios(probes)
    out = Path(out).resolve()
    tmp = folder_beside(out)
    t0 = time.monotonic()
    complete = False
    try:
        real_dir = tmp / "real"
        real_dir.mkdir()
        real, info = run_real(prefix, scs, reps, real_dir, port=port, timeout_s=timeout_s, startup_s=startup_s,
                              msg_timeout_s=msg_timeout_s, netns=netns)
        # real_probes.npz keeps float32, which holds the see_global's 6 significant digits exactly: quantise() of
        # the stored values gives back the parsed numbers, and the table is made from exactly those
        real = {k: quantise(v.astype(np.float32).astype(np.float64)) for k, v in real.items()}
        sim = run_sim(scs, reps, seed=seed, version=version)
        rows = table(scs, real, sim)
        control = control_table(scs, real)
        build_json = Path(prefix).resolve() / "build.json"
        build = json.loads(build_json.read_text()) if build_json.is_file() else None
        command = command or ("python -m keepaway_bench.validation.probes " + " ".join(
            [f"prefix={prefix}", f"out={out}", f"reps={reps}"] + ([f"probes={','.join(probes)}"] if probes else [])
            + ([f"seed={seed}"] if seed else []) + [f"version={version}"]))
        meta = {"command": command, "reps": reps, "seed": seed, "probes": sorted({s.probe for s in scs}, key=PROBES.index),
                "wall_s": time.monotonic() - t0, "server_version": (build or {}).get("server_version"),
                "server_flags": (build or {}).get("server_flags"), "build": build, "real": info,
                "sim": {"profile": "modern", "version": version, "seed": seed, "quantised_like_see_global": True},
                "outside_noise": sum(not r["inside_noise"] for r in rows), "rows": len(rows),
                "control_outside_noise": sum(not r["inside_noise"] for r in control),
                "scenarios": [{"probe": s.probe, "name": s.name, "what": s.what, "source": s.source,
                               "players": s.players, "ball": s.ball, "commands": s.commands[0],
                               "cycles": s.cycles} for s in scs]}
        with open(tmp / "physics.csv", "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=COLUMNS)
            wr.writeheader()
            for r in rows:
                wr.writerow({c: ("" if r[c] is None else r[c]) for c in COLUMNS})
        (tmp / "physics.md").write_text(_markdown(rows, command, meta))
        (tmp / "physics.json").write_text(json.dumps({**meta, "table": rows}, indent=1, default=float) + "\n")
        np.savez_compressed(tmp / "real_probes.npz", **{k: v.astype(np.float32) for k, v in real.items()})
        shutil.rmtree(real_dir)
        publish_folder(tmp, out)
        complete = True
        return rows
    finally:
        if not complete:
            shutil.rmtree(tmp, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    """`python -m keepaway_bench.validation.probes prefix=DIR out=DIR [reps=200] [probes=ball,kick,...] [seed=0]
    [version=1]`"""
    args = sys.argv[1:] if argv is None else argv
    try:
        opts = parse_options(args, {"reps": "200", "probes": "", "seed": "0", "port": "6000", "timeout_s": "1800",
                                    "version": "1"},
                             "probes", required={"prefix": "DIR", "out": "DIR"})
        kw: dict = {"reps": int_option("probes", "reps", opts["reps"]), "seed": int_option("probes", "seed", opts["seed"], lo=0),
                    "version": int_option("probes", "version", opts["version"]),
                    "port": int_option("probes", "port", opts["port"], lo=1),
                    "timeout_s": float_option("probes", "timeout_s", opts["timeout_s"], above=0)}
        if opts["probes"]:
            kw["probes"] = [p for p in opts["probes"].split(",") if p]
            _check_probes(kw["probes"])
        rows = run_probes(opts["prefix"], opts["out"], command="python -m keepaway_bench.validation.probes "
                          + " ".join(args), **kw)
    except (ProbeError, ValueError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    bad = [r for r in rows if not r["inside_noise"]]
    print(f"{len(rows)} quantities, {len(bad)} outside the noise")
    for r in bad:
        print(f"  {r['probe']}/{r['scenario']}: {r['quantity']}: real {r['real_mean']:.6g} +- {r['real_sd']:.3g}, "
              f"sim {r['sim_mean']:.6g} +- {r['sim_sd']:.3g} (z {r['z']:.3g}, sd_ok {r['sd_ok']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
