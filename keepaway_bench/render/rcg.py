"""rcssserver game logs (rcg): read the real server's logs, write the project's episodes in the same format.

The format is the text game log of rcssserver 19.0.0, read from its source:

- ``game_log_version`` defaults to 6 (``src/types.h``: ``DEFAULT_REC_VERSION = REC_VERSION_6``;
  ``src/serverparam.cpp``: ``GAME_LOG_VERSION``); versions 4 and 5 are the same text with fewer fields,
  -1 is JSON, 1-3 are binary. A log with ``game_log_compression`` > 0 is gzipped and named ``.rcg.gz``
  (``src/logger.cpp``: ``Logger::openGameLog``).
- The header line is ``ULG4`` / ``ULG5`` / ``ULG6`` (``src/initsenderlogger.cpp``: ``InitSenderLoggerV4..V6::
  sendHeader``), then one ``(server_param (name value)...)`` line, one ``(player_param ...)`` line and one
  ``(player_type (id i)(name value)...)`` line per type (``src/logger.cpp``: ``Logger::openGameLog``;
  ``src/initsender.cpp``: ``InitSenderCommonV8::sendServerParams``, ``sendPlayerTypes``); strings are quoted,
  booleans print as 0/1 (``src/serializercommonstdv8.cpp``: ``serializeParam``).
- Every simulated cycle outside ``before_kick_off`` writes, in this order, ``(playmode <time> <name>)`` when
  the play mode changed, ``(team <time> <left> <right> <score_l> <score_r> [<penalties>])`` when a name or
  score changed, and one ``(show <time> ...)`` line (``src/logger.cpp``: ``Logger::writeGameLogImpl``;
  ``src/serializermonitor.cpp``: ``SerializerMonitorStdv3::serializePlayMode``, ``serializeTeam``).
- A show line (``src/dispsender.cpp``: ``DispSenderLoggerV4::sendShow``, used for versions 4-6 with the
  monitor serializer of version ``game_log_version - 1``, ``src/logger.cpp``: ``Logger::setSenders``) is
  ``(show <time> ((b) x y vx vy) <player>...)`` with one ``<player>`` per connected player (``Stadium::
  players()``), each ``((<l|r> <unum>) <type> <state> x y vx vy body neck [point_x point_y] (v <h|l>
  <view width>) [(fp <dist> <dir>)] (s <stamina> <effort> <recovery> [<capacity>]) [(f <l|r> <unum>)]
  (c <11 or 12 command counts>))`` (``src/serializermonitor.cpp``: ``SerializerMonitorStdv3::
  serializePlayerBegin`` .. ``serializePlayerCounts``): state in hexadecimal with ``0x`` (0 prints ``0``),
  positions and velocities ``Quantize(v, 0.0001)``, body and neck in degrees ``Quantize(v, 0.001)`` (neck
  relative to the body), all printed with the stream's default 6 significant digits; ``(fp ..)`` and the
  12th count are new in version 6 (``SerializerMonitorStdv5``), the stamina capacity in version 5
  (``SerializerMonitorStdv4::serializePlayerStamina``). The point-to pair appears only while pointing.
- Messages are ``(msg <time> <board> "<text>")`` with newlines made spaces (``src/dispsender.cpp``:
  ``DispSenderLoggerV4::sendMsg``); the text may hold quotes (team graphics), so it runs to the last ``")``.

**Coordinates.** The project's global frame *is* the server's field frame (spec §2.1): metres, origin at the
pitch centre, x along the length, y across it and pointing down the monitor's screen (scene.py draws the
same way), the keepaway region centred on the origin (``src/referee.cpp``: ``KeepawayRef::resetField``
places the keepers' corners at (±length/2, ±width/2)); body angles are degrees, neck angles degrees relative
to the body in both. So positions, velocities and angles are written and read unchanged; the one mapping is
of players, in :func:`player_ids`: the keepers are the server's left team (uniform numbers 1..n), the
takers its right team (1..m), as in the keepaway server (``KeepawayRef::analyse``).

**Time.** ``(show t)`` holds the state the step into cycle t left, before the commands of cycle t act, which
is the project's frame of cycle t (replay.py), so a written show's time is the frame's global cycle.
"""

from __future__ import annotations

import gzip
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..sim import params as prm
from ..sim.world import N_PCOLS, PBODY, PNECK, PVX, PVY, PX, PY
from ..task import ConfigError
from .replay import Replay

__all__ = ["RcgError", "RcgLog", "read_rcg", "write_rcg", "write_trace_rcg", "trace_lines", "player_ids", "server_params", "VERSIONS"]

VERSIONS = (4, 5, 6)  # text game logs; 6 is the server's default
WRITE_VERSION = 6
MAX_PLAYER = 11  # per side (src/param.h: MAX_PLAYER)
PREC, DPREC = 0.0001, 0.001  # src/serializermonitor.cpp: SerializerMonitorStdv3::PREC, DPREC
STAND = 0x1  # src/types.h: player state flag of an enabled player
# src/types.h: PLAYMODE_STRINGS, indexed by the PlayMode enum ((pm <id>) of the monitor protocol)
PLAYMODES = (
    "", "before_kick_off", "time_over", "play_on", "kick_off_l", "kick_off_r", "kick_in_l", "kick_in_r",
    "free_kick_l", "free_kick_r", "corner_kick_l", "corner_kick_r", "goal_kick_l", "goal_kick_r", "goal_l",
    "goal_r", "drop_ball", "offside_l", "offside_r", "penalty_kick_l", "penalty_kick_r", "first_half_over",
    "pause", "human_judge", "foul_charge_l", "foul_charge_r", "foul_push_l", "foul_push_r",
    "foul_multiple_attack_l", "foul_multiple_attack_r", "foul_ballout_l", "foul_ballout_r", "back_pass_l",
    "back_pass_r", "free_kick_fault_l", "free_kick_fault_r", "catch_fault_l", "catch_fault_r",
    "indirect_free_kick_l", "indirect_free_kick_r", "penalty_setup_l", "penalty_setup_r", "penalty_ready_l",
    "penalty_ready_r", "penalty_taken_l", "penalty_taken_r", "penalty_miss_l", "penalty_miss_r",
    "penalty_score_l", "penalty_score_r", "illegal_defense_l", "illegal_defense_r",
)
KEEPERS, TAKERS = "keepers", "takers"  # the team names write_rcg gives
# the (c ...) command counts (src/serializermonitor.cpp: SerializerMonitorStdv3::serializePlayerCounts)
COUNT_KICK, COUNT_DASH, COUNT_TURN, COUNT_CATCH, COUNT_MOVE, COUNT_TURN_NECK = range(6)
N_COUNTS = 12


class RcgError(ValueError):
    """A file that is not a readable text rcg; the message is one line naming the file and the line."""


@dataclass
class RcgLog:
    """A game log, one row per show line. ``ball`` (T, 4): x, y, vx, vy; ``players`` (T, P, 6): columns PX,
    PY, PVX, PVY, PBODY, PNECK as in :class:`replay.Replay`, NaN where player p is not in the show;
    ``side`` (P,) 'l' / 'r' and ``unum`` (P,): the players, left team then right, each by uniform number
    (state 0 is a slot not in the game, which the server prints too: its values are NaN, its state 0, and
    a player that is never in the game is left out);
    ``state`` (T, P) the state flags (-1 absent); ``stamina`` (T, P, 4): stamina, effort, recovery,
    capacity (NaN where not logged); ``counts`` (T, P, 12): the player's command counts since the game began
    (kick, dash, turn, catch, move, turn_neck, change_view, say, tackle, pointto, attentionto and, from
    version 6, the 12th; -1 where not logged; ``COUNT_KICK``.. name the columns); ``cycles`` (T,) the show times; ``playmode`` (T,) the play mode in
    force at each show; ``playmodes``: every (time, play mode) line; ``teams``: every (time, left name,
    right name, left score, right score) line; ``messages``: (time, board, text)."""

    path: str
    version: int
    server_params: dict[str, Any]
    player_params: dict[str, Any]
    player_types: dict[int, dict[str, Any]]
    cycles: np.ndarray
    ball: np.ndarray
    players: np.ndarray
    side: np.ndarray
    unum: np.ndarray
    ptype: np.ndarray
    state: np.ndarray
    stamina: np.ndarray
    counts: np.ndarray
    playmode: np.ndarray
    playmodes: list[tuple[int, str]] = field(default_factory=list)
    teams: list[tuple[int, str, str, int, int]] = field(default_factory=list)
    messages: list[tuple[int, int, str]] = field(default_factory=list)

    @property
    def frames(self) -> int:
        return len(self.cycles)

    def team(self, side: str) -> np.ndarray:
        """Column indices of the players of side 'l' or 'r', by uniform number."""
        return np.flatnonzero(self.side == side)


# --- reading -----------------------------------------------------------------------------------------------

_TOKEN = re.compile(r'\(|\)|"[^"]*"|[^\s()"]+')
_MSG = re.compile(r'\(msg\s+(-?\d+)\s+(-?\d+)\s+"(.*)"\)\s*$')


class _Bad(Exception):
    """A format error inside a line; read_rcg adds the file and the line number."""


def _sexp(line: str) -> list:
    """The line's one s-expression as nested lists of atoms (strings)."""
    stack: list[list] = [[]]
    for tok in _TOKEN.findall(line):
        if tok == "(":
            stack.append([])
        elif tok == ")":
            if len(stack) == 1:
                raise _Bad("unbalanced ')'")
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    if len(stack) != 1:
        raise _Bad(f"truncated line ({len(stack) - 1} unclosed '(')")
    top = stack[0]
    if len(top) != 1 or not isinstance(top[0], list) or not top[0] or isinstance(top[0][0], list):
        raise _Bad("not one '(name ...)' record")
    return top[0]


def _num(tok: Any, what: str) -> float:
    try:
        return float(tok)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _Bad(f"{what}: {tok!r} is not a number") from None


def _int(tok: Any, what: str, base: int = 10) -> int:
    try:
        return int(tok, base)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _Bad(f"{what}: {tok!r} is not an integer") from None


def _value(tok: Any) -> Any:
    """A parameter value: int, float or (quoted) string, as serializeParam prints them."""
    if isinstance(tok, list):
        raise _Bad(f"parameter value {tok!r} is a list")
    if tok.startswith('"'):
        return tok[1:-1]
    for conv in (int, float):
        try:
            return conv(tok)
        except ValueError:
            pass
    return tok


def _params(rec: list) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in rec[1:]:
        if not isinstance(item, list) or len(item) != 2 or isinstance(item[0], list):
            raise _Bad(f"{rec[0]}: expected (name value), got {item!r}")
        out[item[0]] = _value(item[1])
    return out


def _player(item: Any) -> tuple[tuple[str, int], int, int, list[float], list[float], list[int]]:
    """((side unum) type state x y vx vy body neck [px py] (v ..) [(fp ..)] (s ..) [(f ..)] (c ..)):
    (side, unum), type, state, the six numbers, stamina/effort/recovery/capacity (NaN if absent), the
    command counts (-1 if absent)."""
    if not isinstance(item, list) or not item or not isinstance(item[0], list) or len(item[0]) != 2:
        raise _Bad(f"expected a player ((side unum) ...), got {str(item)[:60]}")
    side, unum_tok = item[0]
    if side not in ("l", "r"):
        raise _Bad(f"player side {side!r}; allowed: l, r")
    unum = _int(unum_tok, "player unum")
    if not 1 <= unum <= MAX_PLAYER:
        raise _Bad(f"player unum {unum}; allowed: 1..{MAX_PLAYER}")
    who = f"player ({side} {unum})"
    atoms = [t for t in item[1:] if not isinstance(t, list)]
    if len(atoms) not in (8, 10):
        raise _Bad(f"{who}: {len(atoms)} values; expected type state x y vx vy body neck [point_x point_y]")
    if any(isinstance(t, list) for t in item[1:1 + len(atoms)]):
        raise _Bad(f"{who}: a list among type state x y vx vy body neck")
    ptype = _int(atoms[0], f"{who} type")
    state = _int(atoms[1], f"{who} state", 16)
    nums = [_num(t, f"{who} x y vx vy body neck") for t in atoms[2:8]]
    stam = [math.nan] * 4
    counts = [-1] * N_COUNTS
    for sub in item[1 + len(atoms):]:
        if not isinstance(sub, list) or not sub or isinstance(sub[0], list):
            raise _Bad(f"{who}: unexpected {sub!r}")
        if sub[0] == "s":
            if len(sub) not in (4, 5):
                raise _Bad(f"{who}: (s stamina effort recovery [capacity]) has {len(sub) - 1} values")
            stam[:len(sub) - 1] = [_num(t, f"{who} stamina") for t in sub[1:]]
        elif sub[0] == "c":
            if len(sub) - 1 not in (N_COUNTS - 1, N_COUNTS):
                raise _Bad(f"{who}: (c ...) has {len(sub) - 1} counts; expected {N_COUNTS - 1} or {N_COUNTS}")
            counts[:len(sub) - 1] = [_int(t, f"{who} count") for t in sub[1:]]
        elif sub[0] not in ("v", "fp", "f"):
            raise _Bad(f"{who}: unknown field ({sub[0]} ...)")
    return (side, unum), ptype, state, nums, stam, counts


def open_log(path: str | os.PathLike) -> IO[bytes]:
    """A game log opened for reading bytes, gunzipped if it is gzipped (by its first two bytes)."""
    with open(path, "rb") as f:
        gz = f.read(2) == b"\x1f\x8b"
    return gzip.open(path, "rb") if gz else open(path, "rb")


def _header(path: Path, raw: bytes) -> int:
    """The version of the header line (src/initsenderlogger.cpp: InitSender*::sendHeader)."""
    if raw[:1] == b"[":
        raise RcgError(f"{path}:1: a JSON game log (game_log_version -1) is not supported; "
                       f"supported: text versions {', '.join(map(str, VERSIONS))}")
    if raw[:3] != b"ULG" or len(raw) < 4:
        raise RcgError(f"{path}:1: not an rcg game log (header {raw[:8]!r}; expected ULG<version>)")
    v = raw[3:].strip()
    if raw[3] < 0x20:  # ULG\x01..\x03: the binary formats
        raise RcgError(f"{path}:1: binary game log version {raw[3]} is not supported; "
                       f"supported: text versions {', '.join(map(str, VERSIONS))}")
    if not v.isdigit() or int(v) not in VERSIONS:
        raise RcgError(f"{path}:1: unknown game log version {v.decode(errors='replace')!r}; "
                       f"supported: {', '.join(map(str, VERSIONS))}")
    return int(v)


def read_rcg(path: str | os.PathLike, until: int | None = None) -> RcgLog:
    """Read a text game log (.rcg, or gzipped .rcg.gz) of versions 4-6 (module docstring). Anything else,
    a truncated or malformed line, raises :class:`RcgError` naming the file and the line number.

    ``until``: stop after the first show of a cycle later than ``until``; the lines after it are not read
    (the tail of a real game's log that the server was writing when the game was stopped)."""
    path = Path(path)
    try:
        f = open_log(path)
    except OSError as e:
        raise RcgError(f"{path}: cannot be read ({type(e).__name__}: {e.strerror or e})") from None
    sp: dict[str, Any] = {}
    pp: dict[str, Any] = {}
    types: dict[int, dict[str, Any]] = {}
    cycles: list[int] = []
    balls: list[list[float]] = []
    shows: list[dict] = []
    pm_at: list[str] = []
    playmodes: list[tuple[int, str]] = []
    teams: list[tuple[int, str, str, int, int]] = []
    messages: list[tuple[int, int, str]] = []
    pm = ""
    n = 1
    try:
        with f:
            try:
                version = _header(path, f.readline())
                for n, raw in enumerate(f, start=2):
                    if until is not None and cycles and cycles[-1] > until:
                        break
                    line = raw.decode("utf-8", errors="replace").strip()
                    if not line:
                        continue
                    if line.startswith("(msg"):
                        m = _MSG.match(line)
                        if not m:
                            raise _Bad('malformed or truncated (msg <time> <board> "<text>")')
                        messages.append((int(m[1]), int(m[2]), m[3]))
                        continue
                    if line.startswith("(show ") and _fast_show(line, cycles, balls, shows):
                        pm_at.append(pm)
                        continue
                    rec = _sexp(line)
                    head = rec[0]
                    if head == "show":
                        pm = _show(rec, cycles, balls, shows, pm)
                        pm_at.append(pm)
                    elif head == "playmode":
                        if len(rec) != 3 or isinstance(rec[2], list):
                            raise _Bad("expected (playmode <time> <name>)")
                        pm = rec[2]
                        playmodes.append((_int(rec[1], "playmode time"), pm))
                    elif head == "team":
                        if len(rec) not in (6, 10) or any(isinstance(t, list) for t in rec):
                            raise _Bad("expected (team <time> <left> <right> <score_l> <score_r> [penalties])")
                        teams.append((_int(rec[1], "team time"), rec[2], rec[3],
                                      _int(rec[4], "team score"), _int(rec[5], "team score")))
                    elif head == "server_param":
                        sp.update(_params(rec))
                    elif head == "player_param":
                        pp.update(_params(rec))
                    elif head == "player_type":
                        t = _params(rec)
                        if not isinstance(t.get("id"), int):
                            raise _Bad("player_type without an integer (id ...)")
                        types[t.pop("id")] = t
                    else:
                        raise _Bad(f"unknown record ({head} ...); expected show, playmode, team, msg, "
                                   "server_param, player_param or player_type")
            except (OSError, EOFError, gzip.BadGzipFile) as e:  # a cut or damaged .gz
                raise RcgError(f"{path}:{n}: cannot be read ({type(e).__name__}: {e})") from None
    except _Bad as e:
        raise RcgError(f"{path}:{n}: {e}") from None
    return _arrays(path, version, sp, pp, types, cycles, balls, shows, pm_at, playmodes, teams, messages)

# The fast path for the show lines of versions 4-6 as the server prints them (one space between fields,
# no (pm ..) / (tm ..)); a line it does not take whole goes through _sexp / _show, which name the error.
_F = r"(-?[0-9.e+-]+)"
_FAST_BALL = re.compile(rf"\(show (\d+) \(\(b\) {_F} {_F} {_F} {_F}\)")
_FAST_OFF = re.compile(r" \(\(([lr]) (\d+)\) \d+ 0 ")  # state 0: a slot not in the game
_FAST_PLAYER = re.compile(
    rf" \(\(([lr]) (\d+)\) (\d+) (0x[0-9a-f]+|0) {_F} {_F} {_F} {_F} {_F} {_F}(?: {_F} {_F})?"
    rf" \(v [hl] {_F}\)(?: \(fp {_F} {_F}\))? \(s {_F} {_F} {_F}(?: {_F})?\)(?: \(f [lr] \d+\))?"
    rf" \(c ((?:\d+ ){{10,11}}\d+)\)\)")


def _fast_show(line: str, cycles: list, balls: list, shows: list) -> bool:
    """Parse a show line the regular way the server writes it; False (nothing appended) if it is not."""
    m = _FAST_BALL.match(line)
    if not m:
        return False
    t = int(m[1])
    if cycles and t < cycles[-1]:
        return False
    pos, end = m.end(), len(line) - 1
    players: dict[tuple[str, int], tuple | int] = {}
    try:
        ball = [float(m[i]) for i in range(2, 6)]
        while pos < end:
            off = _FAST_OFF.match(line, pos)
            if off:  # a disabled slot: only its end is looked for
                c = line.find(" (c ", off.end())
                stop = line.find("))", c) + 2 if c > 0 else 1
                if stop < 2 or line[pos:stop].count("(") != line[pos:stop].count(")"):
                    return False
                key, pos = (off[1], int(off[2])), stop
                if key in players or not 1 <= key[1] <= MAX_PLAYER:
                    return False
                players[key] = 0  # disabled: its state only
                continue
            pm = _FAST_PLAYER.match(line, pos)
            if not pm:
                return False
            pos = pm.end()
            g = pm.groups()
            # g: side unum type state x y vx vy body neck [px py] view_width [fp fp] stamina effort
            # recovery [capacity] counts
            key = (g[0], int(g[1]))
            if key in players or not 1 <= key[1] <= MAX_PLAYER:
                return False
            stam = [float(v) for v in g[15:18]] + [float(g[18]) if g[18] is not None else math.nan]
            counts = [int(v) for v in g[19].split()]
            counts += [-1] * (N_COUNTS - len(counts))
            players[key] = (int(g[2]), int(g[3], 16), [float(v) for v in g[4:10]], stam, counts)
    except ValueError:
        return False
    if pos != end or line[end] != ")":
        return False
    cycles.append(t)
    balls.append(ball)
    shows.append(players)
    return True


def _show(rec: list, cycles: list, balls: list, shows: list, pm: str) -> str:
    """Parse one show record into the lists; returns the play mode in force ((pm id) if the show has one)."""
    if len(rec) < 3:
        raise _Bad("expected (show <time> ((b) x y vx vy) <players>...)")
    t = _int(rec[1], "show time")
    if cycles and t < cycles[-1]:
        raise _Bad(f"show time {t} goes back (previous {cycles[-1]})")
    rest = rec[2:]
    while rest and isinstance(rest[0], list) and rest[0] and rest[0][0] in ("pm", "tm"):  # monitor protocol
        if rest[0][0] == "pm":
            k = _int(rest[0][1] if len(rest[0]) > 1 else None, "(pm id)")
            if not 0 <= k < len(PLAYMODES):
                raise _Bad(f"(pm {k}) is not a play mode")
            pm = PLAYMODES[k]
        rest = rest[1:]
    b = rest[0] if rest else None
    if not isinstance(b, list) or len(b) != 5 or b[0] != ["b"]:
        raise _Bad(f"expected the ball ((b) x y vx vy), got {str(b)[:60]}")
    ball = [_num(v, "ball x y vx vy") for v in b[1:]]
    players: dict[tuple[str, int], tuple] = {}
    for item in rest[1:]:
        key, ptype, state, nums, stam, counts = _player(item)
        if key in players:
            raise _Bad(f"player ({key[0]} {key[1]}) twice in one show")
        players[key] = (ptype, state, nums, stam, counts) if state else 0  # state 0: not in the game
    cycles.append(t)
    balls.append(ball)
    shows.append(players)
    return pm


def _arrays(path, version, sp, pp, types, cycles, balls, shows, pm_at, playmodes, teams, messages) -> RcgLog:
    # ('l', u) before ('r', u); a slot whose state is 0 in every show never joined (the server prints all 22)
    keys = sorted({k for s in shows for k, v in s.items() if v != 0})
    col = {k: i for i, k in enumerate(keys)}
    T, P = len(shows), len(keys)
    players = np.full((T, P, N_PCOLS), np.nan)
    stamina = np.full((T, P, 4), np.nan)
    counts = np.full((T, P, N_COUNTS), -1, dtype=np.int64)
    state = np.full((T, P), -1, dtype=np.int64)
    ptype = np.full(P, -1, dtype=np.int64)
    cols = [PX, PY, PVX, PVY, PBODY, PNECK]
    for k, j in col.items():  # one player at a time: whole columns, not T x P small assignments
        rows = [(i, s[k]) for i, s in enumerate(shows) if s.get(k, 0) != 0]
        state[[i for i, s in enumerate(shows) if s.get(k) == 0], j] = 0
        at = np.array([i for i, _ in rows], dtype=np.int64)
        players[at[:, None], j, cols] = np.array([r[2] for _, r in rows], dtype=np.float64)
        stamina[at, j] = np.array([r[3] for _, r in rows], dtype=np.float64)
        counts[at, j] = np.array([r[4] for _, r in rows], dtype=np.int64)
        state[at, j] = [r[1] for _, r in rows]
        ptype[j] = rows[-1][1][0]
    return RcgLog(
        path=str(path), version=version, server_params=sp, player_params=pp, player_types=types,
        cycles=np.array(cycles, dtype=np.int64), ball=np.array(balls, dtype=np.float64).reshape(T, 4),
        players=players, side=np.array([k[0] for k in keys], dtype="<U1"),
        unum=np.array([k[1] for k in keys], dtype=np.int64), ptype=ptype, state=state, stamina=stamina, counts=counts,
        playmode=np.array(pm_at, dtype=object), playmodes=playmodes, teams=teams, messages=messages)


# --- writing -----------------------------------------------------------------------------------------------


def player_ids(keepers: int, takers: int) -> list[tuple[str, int]]:
    """(side, unum) of the project's players 0..n+m-1: keepers left 1..n, takers right 1..m (module docstring)."""
    if keepers > MAX_PLAYER or takers > MAX_PLAYER:
        raise ConfigError(f"rcg: {keepers}v{takers} does not fit a game log; allowed: at most {MAX_PLAYER} a side")
    return [("l", k + 1) for k in range(keepers)] + [("r", j + 1) for j in range(takers)]


def server_params(task) -> dict[str, Any]:
    """The server parameters the project uses for ``task`` (sim/params.py, spec §4.1), by rcssserver 19.0.0
    names (``src/serverparam.cpp``: ``ServerParam::addParams``)."""
    bsm, psm, dmin, krand, stuck = prm.PROFILE_VALUES[task.profile]
    modern = task.profile == "modern"
    vis = prm.VISIBLE_ANGLE_NARROW if task.perception == "narrow" else 360.0
    return {
        "keepaway": 1, "keepaway_length": task.length, "keepaway_width": task.width,
        "game_log_version": WRITE_VERSION, "simulator_step": 100,
        "ball_size": prm.BALL_SIZE, "ball_decay": prm.BALL_DECAY, "ball_rand": prm.BALL_RAND,
        "ball_speed_max": bsm, "ball_accel_max": prm.BALL_ACCEL_MAX,
        "player_size": prm.PLAYER_SIZE, "player_decay": prm.PLAYER_DECAY, "player_rand": prm.PLAYER_RAND,
        "player_speed_max": psm, "player_accel_max": prm.PLAYER_ACCEL_MAX, "inertia_moment": prm.INERTIA_MOMENT,
        "kickable_margin": prm.KICKABLE_MARGIN, "kick_power_rate": prm.KICK_POWER_RATE,
        "dash_power_rate": prm.DASH_POWER_RATE, "kick_rand": krand,
        "maxpower": prm.POWER_MAX, "minpower": -prm.POWER_MAX,
        "max_dash_power": prm.POWER_MAX, "min_dash_power": dmin,
        "maxmoment": prm.MOMENT_MAX, "minmoment": -prm.MOMENT_MAX,
        "maxneckmoment": prm.MOMENT_MAX, "minneckmoment": -prm.MOMENT_MAX,
        "maxneckang": prm.NECK_MAX, "minneckang": -prm.NECK_MAX,
        "visible_angle": vis, "visible_distance": prm.VISIBLE_DISTANCE,
        "stamina_max": 8000.0 if modern else 4000.0, "stamina_inc_max": 3500.0,
        "extra_stamina": 50.0 if modern else 0.0, "effort_init": prm.EFFORT,
        # the ball-stuck referee is off where ball_stuck_area <= 0 (src/referee.cpp: BallStuckRef::analyse)
        "ball_stuck_area": prm.BALL_STUCK_AREA if stuck else 0.0, "drop_ball_time": prm.DROP_BALL_TIME,
        "use_offside": 0, "forbid_kick_off_offside": 0, "half_time": -1,
    }


def _param_text(v: Any) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _pairs(params: dict[str, Any]) -> str:
    """(name value)(name value)... as InitSenderCommonV8 writes them."""
    return "".join(f"({k} {_param_text(v)})" for k, v in params.items())


def rcg_lines(replay: Replay) -> list[str]:
    """The game log of ``replay``: the header, parameters, a play_on playmode and team line at the first
    cycle, a message naming the source, and one show per frame (module docstring)."""
    src = replay.source
    note = (f"keepaway-bench {replay.task.name}: episode {replay.episode.number} of "
            f"{src.get('run', '?')} ({src.get('algorithm', '?')}), cycles {replay.episode.start}.."
            f"{replay.episode.end}, ends {replay.episode.reason}")
    return trace_lines(replay.task, replay.cycles, replay.ball, replay.players, note)


def trace_lines(task, cycles: np.ndarray, ball: np.ndarray, players: np.ndarray, note: str) -> list[str]:
    """The game log of frames ``cycles`` (T,), ``ball`` (T, 4), ``players`` (T, n + m, 6) of ``task``, one
    episode or many one after another: header, parameters, play_on and team lines at the first cycle,
    the message ``note``, one show per frame."""
    ids = player_ids(task.keepers, task.takers)
    sp = server_params(task)
    stamina = f"(s {sp['stamina_max']:.6g} 1 1 130600)"  # stamina_inc_max 3500 refills every cycle (§4.2)
    view = f"(v h {sp['visible_angle']:.6g})"
    tail = f" {view} (fp 0 0) {stamina} (c 0 0 0 0 0 0 0 0 0 0 0 0))"
    ptype = {"player_speed_max": sp["player_speed_max"], "player_decay": prm.PLAYER_DECAY,
             "inertia_moment": prm.INERTIA_MOMENT, "dash_power_rate": prm.DASH_POWER_RATE,
             "player_size": prm.PLAYER_SIZE, "kickable_margin": prm.KICKABLE_MARGIN, "kick_rand": sp["kick_rand"],
             "extra_stamina": sp["extra_stamina"], "effort_max": prm.EFFORT, "effort_min": prm.EFFORT,
             "kick_power_rate": prm.KICK_POWER_RATE}
    t0 = int(cycles[0]) if len(cycles) else 0
    lines = [f"ULG{WRITE_VERSION}", f"(server_param {_pairs(sp)})", "(player_param (player_types 1))",
             f"(player_type (id 0){_pairs(ptype)})", f"(playmode {t0} play_on)",
             f"(team {t0} {KEEPERS} {TAKERS} 0 0)", f'(msg {t0} 1 "{note.replace(chr(34), chr(39))}")']
    # Quantize(v, q) for all frames at once (the same numbers _g prints), then printed as %g
    qb = (np.rint(np.asarray(ball, dtype=np.float64) / PREC) * PREC).tolist()
    pl = np.asarray(players, dtype=np.float64)[..., [PX, PY, PVX, PVY, PBODY, PNECK]]
    qp = np.concatenate([np.rint(pl[..., :4] / PREC) * PREC, np.rint(pl[..., 4:] / DPREC) * DPREC], axis=-1).tolist()
    heads = [f" (({side} {unum}) 0 0x{STAND:x} " for side, unum in ids]
    for i, t in enumerate(np.asarray(cycles).tolist()):
        bx, by, bvx, bvy = qb[i]
        parts = [f"(show {int(t)} ((b) {bx:.6g} {by:.6g} {bvx:.6g} {bvy:.6g})"]
        for head, (x, y, vx, vy, body, neck) in zip(heads, qp[i]):
            parts.append(f"{head}{x:.6g} {y:.6g} {vx:.6g} {vy:.6g} {body:.6g} {neck:.6g}{tail}")
        parts.append(")")
        lines.append("".join(parts))
    return lines


def write_trace_rcg(path: str | os.PathLike, task, cycles: np.ndarray, ball: np.ndarray, players: np.ndarray,
                    note: str) -> Path:
    """Write frames of ``task`` as a version-6 game log (:func:`trace_lines`), gzipped if the path ends in .gz."""
    return _write_text(Path(path), trace_lines(task, cycles, ball, players, note), None)


def _write_text(path: Path, lines: list[str], gz: bool | None) -> Path:
    text = ("\n".join(lines) + "\n").encode()
    if gz if gz is not None else path.name.lower().endswith(".gz"):
        with gzip.open(path, "wb") as f:
            f.write(text)
    else:
        path.write_bytes(text)
    return path


def write_rcg(path: str | os.PathLike, replay: Replay, gz: bool | None = None) -> Path:
    """Write ``replay`` (its frames, one show per simulated cycle) as a version-6 game log that
    :func:`read_rcg` and rcssmonitor read; gzipped if ``gz`` (default: the path ends in .gz)."""
    return _write_text(Path(path), rcg_lines(replay), gz)
