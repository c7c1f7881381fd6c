"""Play one keepaway game on the real rcssserver with keepaway-0.6 players (issue 15; optional, never in CI).

`play_real` follows keepaway.sh: the server first, the keepers 2 s later, the takers 2 s after
them, with keepaway.sh's server options (`server_command`). Each game runs in its own
loopback-only network namespace (`unshare -n`, then `ip link set lo up`), so games run side by
side on the same fixed ports; every process runs under `nice -n 19`, is started by a small
shell script that records its PID, and is stopped by that PID. The game is written into a
hidden temporary folder beside `out` and renamed to `out` only when it is complete.

Episode 1 is dropped from every statistic (the clients are still settling); the game runs until
the .kwy log holds `episodes + 1` episodes. "Someone missed a cycle" in the server's output is a
lost-wakeup race in the player: synch mode then waits 1.25 s, which costs wall time but almost no
behaviour; it is counted, not treated as an error. Illegal commands are the server's "Error
parsing >...<" lines (the player was sent "(error illegal_command_form)"); with the say-buffer fix
(see build.py) a game must log none.

rcssserver 19 takes no random seed on its command line (`random_seed` is commented out in
serverparam.cpp), so a game cannot be seeded; the seed the server picked is recorded in game.json.
"""
from __future__ import annotations

import json
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import folder_beside, publish_folder
from ..options import bool_option, float_option, int_option, parse_options
from ..experiment.records import read_kwy
from ..stats import normal_mean_ci
from ..task import CYCLES_PER_SECOND, ConfigError

POLICIES = ("hand", "hold", "rand")
READY_LINE = "Hit CTRL-C to exit"  # rcssserver's main.cpp prints it once the server is up
LOG_NAME = "keepaway"  # keepaway_log_fixed_name: must not begin with a digit (the server refuses the line)


class GameError(RuntimeError):
    """A game that could not be played, as one line; `pids` are the processes it started (all stopped)."""

    def __init__(self, msg: str, pids: list[int] | None = None) -> None:
        super().__init__(msg)
        self.pids = list(pids or [])


@dataclass
class RealGame:
    """What one game left in its folder, and how it ran."""

    out: Path
    kwy: Path
    rcg: Path | None
    episodes: int  # episodes kept (episode 1 dropped)
    cycles_per_s: float  # simulated cycles per wall second, from the kept episodes
    illegal_commands: int  # server "Error parsing" lines
    missed_cycles: int  # server "Someone missed a cycle" lines
    wall_s: float
    server_seed: int | None
    commands: dict[str, str] = field(default_factory=dict)

    def durations(self) -> np.ndarray:
        """Episode durations in cycles, episode 1 dropped."""
        return kept_durations(self.kwy, self.episodes)


def server_command(server: str | Path, *, length: float = 20, width: float = 20, vision: int = 360,
                   port: int = 5800, log_dir: str | Path = ".", log_name: str = LOG_NAME,
                   rcg: bool = True, rcg_version: int = 5, fullstate: bool = False) -> list[str]:
    """keepaway.sh's server command line (issue 15), with fixed log names and synch mode on.

    `vision=360` adds server::visible_angle=360 (keepaway.sh's unrestricted_vision); 90 leaves the
    default. `fullstate` adds server::fullstate_l=1 and fullstate_r=1 (noise-free full state to both
    teams, which the keepaway-0.6 player parses in SenseHandler::analyzeFullStateMessage). The .kwy (and with `rcg` the .rcg, version `rcg_version`) go to `log_dir` as
    `<log_name>.kwy` / `.rcg`; no text (.rcl) log.
    """
    if vision not in (90, 360):
        raise ValueError(f"vision={vision}: expected 360 or 90")
    if not log_name or log_name[0].isdigit():
        raise ValueError(f"log_name={log_name!r}: must be non-empty and not begin with a digit (rcssserver refuses it)")
    s = "server"
    opts = {
        "port": port, "coach_port": port + 1, "olcoach_port": port + 2,
        "half_time": -1, "forbid_kick_off_offside": 0, "use_offside": 0, "stamina_inc_max": 3500,
        "synch_mode": 1, "synch_offset": 80,
        "keepaway": 1, "keepaway_start": 8, "keepaway_width": _num(width), "keepaway_length": _num(length),
        "keepaway_logging": 1, "keepaway_log_dir": log_dir, "keepaway_log_fixed": 1, "keepaway_log_fixed_name": log_name,
        "game_logging": int(rcg), "text_logging": 0,
    }
    if rcg:
        opts.update({"game_log_dir": log_dir, "game_log_compression": 0, "game_log_version": rcg_version,
                     "game_log_fixed": 1, "game_log_fixed_name": log_name})
    if vision == 360:
        opts["visible_angle"] = 360
    if fullstate:
        opts.update({"fullstate_l": 1, "fullstate_r": 1})
    opts["coach"] = 0
    return [str(server)] + [f"{s}::{k}={v}" for k, v in opts.items()]


def player_command(player: str | Path, team: str, *, keepers: int = 3, takers: int = 2, port: int = 5800,
                   policy: str = "hand") -> list[str]:
    """keepaway.sh's player command line: `-p PORT -k K -j T -x -1 -y -1 -t TEAM -e 0 -q POLICY` (no learning)."""
    if team not in ("keepers", "takers"):
        raise ValueError(f"team={team!r}: expected keepers or takers")
    return [str(player), "-p", str(port), "-k", str(keepers), "-j", str(takers), "-x", "-1", "-y", "-1",
            "-t", team, "-e", "0", "-q", policy]


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else str(x)


def kept_durations(kwy: str | os.PathLike, episodes: int | None = None) -> np.ndarray:
    """Durations (cycles) of episodes 2 .. episodes+1 of a .kwy log (episode 1 dropped)."""
    df = read_kwy(kwy).episodes
    d = df["duration"].to_numpy()[1:]
    return d if episodes is None else d[:episodes]


def _script(cmds: list[tuple[str, list[str]]], work: Path, netns: bool, ready_s: float) -> str:
    """The shell script that starts server, keepers, takers (2 s apart) and records each PID.

    The server's stdout is line-buffered (stdbuf): its ready line has no flush of its own."""
    q = shlex.quote
    lines = ["set -u", f"cd {q(str(work))}"]
    if netns:
        lines.append("ip link set lo up || { echo 'ip link set lo up failed' >&2; exit 97; }")
    name, cmd = cmds[0]
    lines += [f"nice -n 19 stdbuf -oL -eL {shlex.join(cmd)} > server.out 2> server.err &", f"spid=$!; echo \"{name} $spid\" >> pids",
              f"n=0; until grep -q {q(READY_LINE)} server.out 2>/dev/null; do",
              "  case \"$(cat /proc/$spid/stat 2>/dev/null)\" in '') exit 96;; *') Z '*) exit 96;; esac",
              f"  n=$((n+1)); [ $n -gt {int(ready_s * 10)} ] && exit 98; sleep 0.1; done",
              "sleep 2"]
    prev = None
    for name, cmd in cmds[1:]:
        team = name.rstrip("0123456789")
        if prev is not None and team != prev:
            lines.append("sleep 2")
        prev = team
        lines += [f"nice -n 19 {shlex.join(cmd)} > {name}.out 2>&1 &", f"echo \"{name} $!\" >> pids"]
    lines += ["echo started >> pids", "wait"]
    return "\n".join(lines) + "\n"


def _read_pids(work: Path) -> dict[str, int]:
    pids: dict[str, int] = {}
    try:
        for line in (work / "pids").read_text().splitlines():
            parts = line.split()
            if len(parts) == 2 and parts[1].isdigit():
                pids[parts[0]] = int(parts[1])
    except FileNotFoundError:
        pass
    return pids


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie child of ours counts as stopped
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _stop(pids: list[int], grace_s: float = 5.0) -> None:
    """SIGTERM each PID (the server then closes its logs), SIGKILL what is left after `grace_s`."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    for pid in pids:
        if _alive(pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def _count_complete_lines(path: Path) -> int:
    """Episode lines of a .kwy being written (complete lines only)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return 0
    return sum(1 for ln in data.split(b"\n")[:-1] if ln and not ln.startswith(b"#"))


def _last_line(path: Path) -> str:
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except FileNotFoundError:
        return ""
    return lines[-1][:200] if lines else ""


STOPPED = "stopped: the validation was interrupted"  # play_real's error when its ``stop`` event is set


def play_real(prefix: str | Path, keepers: int = 3, takers: int = 2, length: float = 20, width: float = 20,
              keeper_policy: str = "hand", vision: int = 360, episodes: int = 10, out: str | Path = "real_game",
              timeout_s: float = 3600.0, *, player: str = "keepaway_player", port: int = 5800, rcg: bool = True,
              netns: bool = True, startup_s: float = 30.0, stall_s: float = 60.0,
              min_episodes: int | None = None, fullstate: bool = False,
              stop: threading.Event | None = None) -> RealGame:
    """Play one game until its .kwy holds `episodes + 1` episodes; returns the logs and how it ran.

    Binaries come from `<prefix>/bin` (`rcssserver`, and `player`: `keepaway_player`, or the
    unfixed `keepaway_player_stock`). Takers always play `-q hand`. One-line GameError, every
    started process stopped and `out` untouched, when a binary is missing, the server is not up
    within `startup_s`, no new episode ends within `stall_s` (the first within `stall_s` + 8 s
    keepaway_start + 4 s of client start-up), the server exits, or the game exceeds `timeout_s`.
    With `min_episodes`, a game that reaches `timeout_s` with at least that many kept episodes
    ends normally with the episodes it has (game.json says `stopped_at_timeout`). `fullstate`: see
    `server_command`. `stop` (set by another thread: the validation was interrupted) ends the game the
    same way, within 0.1 s, with the GameError STOPPED.
    """
    if keeper_policy not in POLICIES:
        raise ValueError(f"keeper_policy={keeper_policy!r}: expected one of {POLICIES}")
    if episodes < 1:
        raise ValueError(f"episodes={episodes}: expected at least 1")
    prefix, out = Path(prefix).resolve(), Path(out).resolve()
    if out.exists():
        raise GameError(f"out={out} exists; give a new folder")
    server, client = prefix / "bin" / "rcssserver", prefix / "bin" / player
    missing = [str(p) for p in (server, client) if not (p.is_file() and os.access(p, os.X_OK))]
    if missing:
        raise GameError(f"missing binary: {', '.join(missing)}; build with "
                        f"python -m keepaway_bench.validation.build server_src=DIR player_src=DIR prefix={prefix}")
    if netns and shutil.which("unshare") is None:
        raise GameError("unshare not found (util-linux); pass netns=False to play on the host's loopback")

    work = folder_beside(out)
    (work / "home").mkdir()  # rcssserver writes ~/.rcssserver/*.conf: keep it inside the game
    cmds: list[tuple[str, list[str]]] = [("server", server_command(server, length=length, width=width, vision=vision,
                                                                     port=port, log_dir=work, rcg=rcg,
                                                                     fullstate=fullstate))]
    cmds += [(f"keeper{i}", player_command(client, "keepers", keepers=keepers, takers=takers, port=port,
                                           policy=keeper_policy)) for i in range(1, keepers + 1)]
    cmds += [(f"taker{i}", player_command(client, "takers", keepers=keepers, takers=takers, port=port,
                                          policy="hand")) for i in range(1, takers + 1)]
    (work / "game.sh").write_text(_script(cmds, work, netns, startup_s))
    argv = (["unshare", "-n"] if netns else []) + ["sh", str(work / "game.sh")]
    env = {**os.environ, "HOME": str(work / "home")}
    kwy = work / f"{LOG_NAME}.kwy"
    t0 = time.monotonic()
    sh = subprocess.Popen(argv, cwd=work, env=env, stdin=subprocess.DEVNULL, stdout=open(work / "game.out", "w"),
                          stderr=subprocess.STDOUT, start_new_session=True)
    error: str | None = None
    stopped_at_timeout = False
    complete = False  # any exception (KeyboardInterrupt included) removes the temporary folder
    mark: tuple[float, int] | None = None  # (wall time, end cycle) when episode 1 ended
    last = (0.0, 0)
    try:
        # 1. the server comes up and the clients start
        while error is None:
            if stop is not None and stop.is_set():
                error = STOPPED
                break
            if (work / "pids").is_file() and "started" in (work / "pids").read_text():
                break
            if sh.poll() is not None:
                why = {96: "rcssserver exited at start-up", 97: "ip link set lo up failed in the network namespace",
                       98: f"rcssserver not up within {startup_s:g} s"}.get(sh.returncode)
                detail = _last_line(work / "server.err") or _last_line(work / "game.out")
                error = why or f"the game script exited ({sh.returncode}) before the clients started"
                if detail:
                    error += f": {detail}"
            elif time.monotonic() - t0 > startup_s + 10:
                error = f"rcssserver not up within {startup_s:g} s"
            time.sleep(0.1)
        # 2. episodes end until episodes + 1
        t_start = time.monotonic()
        server_pid = _read_pids(work).get("server")
        while error is None:
            if stop is not None and stop.is_set():
                error = STOPPED
                break
            n = _count_complete_lines(kwy)
            now = time.monotonic()
            if n > last[1]:
                last = (now, n)
                if mark is None and n >= 1:
                    mark = (now, int(read_kwy(kwy).episodes["end"].iloc[0]))
            if n >= episodes + 1:
                break
            bound = stall_s if n else stall_s + 12.0
            if now - (last[0] if n else t_start) > bound:
                error = (f"game stalled: no new episode within {bound:g} s after episode {n}"
                         + (f"; server: {_last_line(work / 'server.err')}" if _last_line(work / "server.err") else ""))
            elif now - t0 > timeout_s and min_episodes is not None and n - 1 >= max(min_episodes, 1):
                episodes, stopped_at_timeout = n - 1, True
                break
            elif now - t0 > timeout_s:
                error = f"game exceeded timeout_s={timeout_s:g} with {max(n - 1, 0)} of {episodes} episodes"
            elif server_pid is None or not _alive(server_pid):
                error = f"rcssserver exited after episode {n}: {_last_line(work / 'server.err') or 'no message'}"
            time.sleep(0.1)
        t_end = time.monotonic()
        complete = error is None
    finally:
        started = list(_read_pids(work).values())
        _stop(started[1:] + started[:1])  # players first, then the server (SIGTERM: it closes its logs)
        try:
            os.killpg(sh.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        sh.wait(timeout=10)
        if not complete:
            shutil.rmtree(work, ignore_errors=True)
    if error is not None:
        raise GameError(error, started)

    err = (work / "server.err").read_text(errors="replace")
    sout = (work / "server.out").read_text(errors="replace")
    illegal = sum(1 for ln in err.splitlines() if ln.startswith("Error parsing"))
    missed = (err + sout).count("Someone missed a cycle")
    seed = re.search(r"Simulator Random Seed: (-?\d+)", sout)
    ep = read_kwy(kwy).episodes
    end_cycle = int(ep["end"].iloc[episodes])
    cps = (end_cycle - mark[1]) / (t_end - mark[0]) if mark and t_end > mark[0] else math.nan
    has_rcg = (work / f"{LOG_NAME}.rcg").is_file()
    d = kept_durations(kwy, episodes)
    mean_s, ci_s = normal_mean_ci(np.asarray(d, dtype=float) / CYCLES_PER_SECOND)
    info = {
        "keepers": keepers, "takers": takers, "length": length, "width": width, "keeper_policy": keeper_policy,
        "taker_policy": "hand", "vision": vision, "fullstate": fullstate, "player": player, "episodes": episodes,
        "mean_episode_s": mean_s, "ci95_s": ci_s, "cycles_per_s": cps, "illegal_commands": illegal,
        "missed_cycles": missed, "stopped_at_timeout": stopped_at_timeout, "wall_s": t_end - t0, "server_seed": int(seed.group(1)) if seed else None,
        "netns": netns, "commands": {k: shlex.join(v).replace(str(work), str(out)) for k, v in cmds},
        "build": json.loads((prefix / "build.json").read_text()) if (prefix / "build.json").is_file() else None,
    }
    (work / "game.json").write_text(json.dumps(info, indent=2) + "\n")
    shutil.rmtree(work / "home", ignore_errors=True)
    shutil.rmtree(work / "~", ignore_errors=True)  # rcssserver 19 writes its .conf files under a literal "~/" in cwd
    (work / "pids").unlink(missing_ok=True)
    publish_folder(work, out)  # complete: rename into place
    return RealGame(out=out, kwy=out / kwy.name, rcg=out / f"{LOG_NAME}.rcg" if has_rcg else None,
                    episodes=episodes, cycles_per_s=cps, illegal_commands=illegal, missed_cycles=missed,
                    wall_s=t_end - t0, server_seed=info["server_seed"], commands=info["commands"])


def main(argv: list[str] | None = None) -> int:
    """`python -m keepaway_bench.validation.server prefix=DIR out=DIR [episodes=N] [keeper_policy=hand] ...`"""
    import sys

    T = "server"
    try:
        opts = parse_options(sys.argv[1:] if argv is None else argv,
                             {"keepers": "3", "takers": "2", "length": "20", "width": "20", "keeper_policy": "hand",
                              "vision": "360", "episodes": "10", "timeout_s": "3600", "player": "keepaway_player",
                              "port": "5800", "rcg": "true", "stall_s": "60", "min_episodes": "", "fullstate": "false"},
                             T, required={"prefix": "DIR", "out": "DIR"})
        g = play_real(opts["prefix"], keepers=int_option(T, "keepers", opts["keepers"], lo=1),
                      takers=int_option(T, "takers", opts["takers"], lo=1),
                      length=float_option(T, "length", opts["length"], above=0),
                      width=float_option(T, "width", opts["width"], above=0), keeper_policy=opts["keeper_policy"],
                      vision=int_option(T, "vision", opts["vision"]), episodes=int_option(T, "episodes", opts["episodes"], lo=1),
                      out=opts["out"], timeout_s=float_option(T, "timeout_s", opts["timeout_s"], above=0),
                      player=opts["player"], port=int_option(T, "port", opts["port"], lo=1),
                      rcg=bool_option(T, "rcg", opts["rcg"]), stall_s=float_option(T, "stall_s", opts["stall_s"], above=0),
                      min_episodes=int_option(T, "min_episodes", opts["min_episodes"], lo=1) if opts["min_episodes"] else None,
                      fullstate=bool_option(T, "fullstate", opts["fullstate"]))
    except (GameError, ValueError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    m, ci = normal_mean_ci(np.asarray(g.durations(), dtype=float) / CYCLES_PER_SECOND)
    print(f"{g.out}: {g.episodes} episodes (episode 1 dropped), mean {m:.2f} s +- {ci:.2f} (95% CI), "
          f"{g.cycles_per_s:.0f} cycles/s, {g.illegal_commands} illegal commands, {g.missed_cycles} missed cycles")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
