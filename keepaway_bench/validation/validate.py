"""``keepaway-bench validate``: the simulator beside the real rcssserver (issue 15).

    keepaway-bench validate rcss=<prefix> suite=physics|policies|all out=<folder> [key=value ...]

``suite=physics`` runs the scripted physics probes (probes.py) into ``out/physics``. ``suite=policies``
plays the benchmark policies on the real server and on the simulator, 3v2 20x20 with hand-coded takers,
under three perceptions (cells, :data:`CELLS`): the server's 360-degree view (``visible_angle=360``;
the simulator's ``unrestricted``), its default 90-degree view (``narrow``) and full state
(``fullstate_l/r=1``; ``full``). Each cell is ``games`` real games of ``episodes`` kept episodes
(server.py: episode 1 dropped) and as many simulated episodes split over ``fields`` fields of ``seed``
(task.profile=modern: rcssserver 19's parameters; ``version`` the dynamics, TaskSpec.version, 1 by default). Both sides go through the same logs, parser and
statistics (behaviour.py). Games already played can be taken from ``real=<folder>`` (folders
``<cell>-g<k>`` as this command writes them under ``out/real``); missing ones are played with ``rcss``.

Intervals: each quantity is averaged per game (real) or per field (simulator), and the 95% interval is a
t interval over those means, so that it counts the draw of each game or field (the see phases, §7.2)
as well as the episodes; ``differs`` marks a difference larger than the two half-widths combined
(sqrt(h_real^2 + h_sim^2)). KS distances are over the pooled values.

What ``out`` holds (written into a temporary folder beside it and renamed when complete): ``policies.md``
and ``policies.csv`` (the behaviour table), ``histograms/<cell>.png``, ``real/<cell>-g<k>/`` (each game's
.kwy, game.json and its rcg log cut to the first ``excerpt`` kept episodes, gzipped: the full logs are
10^5-10^6 shows a game), ``sim/<cell>/`` (each field's .kwy and field 0's rcg excerpt), ``validate.json``
(the command, the server build, real cycles/s per game beside the simulator's: the same episodes
played again at full speed, all fields in one call, after the recording), and
with the physics suite ``physics/``.
"""

from __future__ import annotations

import gzip
import json
import math
import shutil
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic import folder_beside, publish_folder
from ..experiment.evaluate import play_fields
from ..experiment.run_folder import acknowledge_interrupt, sigterm_interrupts
from ..options import int_option, parse_options
from ..render.rcg import open_log
from ..sim import params as prm_mod
from ..stats import mean_ci
from ..task import CYCLES_PER_SECOND, VERSIONS, ConfigError, TaskSpec
from . import behaviour as bh

SUITES = ("physics", "policies", "all")
POLICIES = {"rand": "random", "hold": "always_hold", "hand": "handcoded"}  # the player's -q code -> the project's
VISIONS = {"360": "unrestricted", "90": "narrow", "full": "full"}  # the cell's view -> task.perception
CELLS = tuple(f"{p}{v}" for v in VISIONS for p in POLICIES)
DEFAULTS = {"rcss": "", "suite": "all", "out": "", "cells": ",".join(CELLS), "games": "3", "episodes": "340",
            "fields": "20", "seed": "0", "version": "1", "real": "", "parallel": "2", "reps": "200", "excerpt": "10",
            "timeout_s": "7200"}


def cell_parts(cell: str) -> tuple[str, str]:
    """('hand', '360') of 'hand360'."""
    for p in POLICIES:
        if cell.startswith(p) and cell[len(p):] in VISIONS:
            return p, cell[len(p):]
    raise ConfigError(f"validate: cells: {cell!r} is unknown; allowed: {', '.join(CELLS)}")


def cell_task(cell: str, version: int = 1) -> TaskSpec:
    """The simulator's task of a cell: 3v2 20x20, task.profile=modern, its perception, dynamics ``version``."""
    return TaskSpec.from_mapping({"keepers": 3, "takers": 2, "length": 20, "width": 20, "profile": "modern",
                                  "perception": VISIONS[cell_parts(cell)[1]], "version": version})


def native_policy(name: str) -> tuple[int, np.ndarray | None]:
    """The native code of a benchmark policy and, for handcoded, its default parameters (baselines.py)."""
    from ..algorithms.baselines import HandCodedAgent
    from ..sim.native_policy import POLICY_ALWAYS_HOLD, POLICY_HANDCODED, POLICY_RANDOM

    code = {"random": POLICY_RANDOM, "always_hold": POLICY_ALWAYS_HOLD, "handcoded": POLICY_HANDCODED}[name]
    return code, (HandCodedAgent(3, 2).native_params() if name == "handcoded" else {})


# --- the quantities of the table --------------------------------------------------------------------------

@dataclass
class Quantity:
    """One row of the behaviour table: per-group values (a group: a game or a field) and pooled values."""

    name: str
    unit: str
    per_group: dict[str, np.ndarray]

    def pooled(self) -> np.ndarray:
        parts = [v for v in self.per_group.values() if len(v)]
        return np.concatenate(parts) if parts else np.zeros(0)

    def interval(self) -> tuple[float, float, int]:
        """Mean over the group means, its 95% t half-width, and the number of values."""
        means = [float(np.mean(v)) for v in self.per_group.values() if len(v)]
        if not means:
            return math.nan, math.nan, 0
        m, h = mean_ci(means)
        return m, h, int(sum(len(v) for v in self.per_group.values()))


def quantities(st: bh.Stats, keepers: int = 3) -> list[Quantity]:
    """The table's rows from the statistics of one side (module docstring of behaviour.py)."""
    ep, ps = st.episodes, st.passes
    g_ep = {g: d for g, d in ep.groupby("group", sort=False)}
    g_ps = {g: d for g, d in ps.groupby("group", sort=False)}
    empty = pd.DataFrame(columns=ps.columns)

    def per(fn, frames):
        return {g: np.asarray(fn(frames.get(g, empty)), dtype=float) for g in st.groups}

    rows = [
        Quantity("episode length", "s", per(lambda d: d["duration"] / CYCLES_PER_SECOND, g_ep)),
        Quantity("ball out of the region", "% of episodes", per(lambda d: 100.0 * (d["reason"] == "o"), g_ep)),
        Quantity("first taker possession", "cycles from the start", per(lambda d: d["first_taker"].dropna(), g_ep)),
        Quantity("passes", "per episode", per(lambda d: d["passes"], g_ep)),
        Quantity("pass travel, nearest teammate", "cycles", per(lambda d: d.loc[d["receiver_rank"] == 0, "travel"], g_ps)),
        Quantity("pass travel, farthest teammate", "cycles",
                 per(lambda d: d.loc[d["receiver_rank"] == keepers - 2, "travel"], g_ps)),
        Quantity("ball speed after a pass kick", "m/cycle", per(lambda d: d["pass_speed"].dropna(), g_ps)),
    ]
    rows += [Quantity("ball speed after a kick", "m/cycle", dict(st.kick_speed)),
             Quantity("keeper-ball distance while holding", "m", dict(st.hold_distance)),
             Quantity("taker speed", "m/cycle", dict(st.taker_speed)),
             Quantity("taker cycles turning", "% of taker cycles",
                      {g: 100.0 * v.astype(float) for g, v in st.taker_turned.items()})]
    return rows


def compare(cell: str, real: bh.Stats, sim: bh.Stats) -> list[dict]:
    """The behaviour table's rows of one cell (module docstring: intervals, ``differs``, KS)."""
    out = []
    for rq, sq in zip(quantities(real), quantities(sim)):
        r, rh, rn = rq.interval()
        s, sh, sn = sq.interval()
        d, p = bh.ks_distance(rq.pooled(), sq.pooled())
        diff = s - r
        halves = [h for h in (rh, sh) if math.isfinite(h)]
        out.append({"cell": cell, "quantity": rq.name, "unit": rq.unit, "real": r, "real_ci95": rh, "n_real": rn,
                    "sim": s, "sim_ci95": sh, "n_sim": sn, "difference": diff,
                    "differs": bool(halves and abs(diff) > math.sqrt(sum(h * h for h in halves))),
                    "ks_d": d, "ks_p": p})
    return out


def length_summary(st: bh.Stats) -> dict:
    """Episode length in seconds: pooled p10/p50/p90, the group means and their sd."""
    d = st.episodes["duration"].to_numpy() / CYCLES_PER_SECOND
    means = st.episodes.groupby("group", sort=False)["duration"].mean().to_numpy() / CYCLES_PER_SECOND
    p10, p50, p90 = np.percentile(d, [10, 50, 90]) if len(d) else (math.nan,) * 3
    return {"p10": float(p10), "p50": float(p50), "p90": float(p90), "group_means": [round(float(m), 3) for m in means],
            "group_sd": float(np.std(means, ddof=1)) if len(means) > 1 else math.nan}


def _fmt(m: float, h: float, digits: int = 2) -> str:
    if not math.isfinite(m):
        return "-"
    return f"{m:.{digits}f} ± {h:.{digits}f}" if math.isfinite(h) else f"{m:.{digits}f}"


def histograms(path: Path, cell: str, real: bh.Stats, sim: bh.Stats) -> Path:
    """Six panels, real beside simulator: episode length, first taker possession, pass travel, ball speed
    after a kick, keeper-ball distance while holding, taker speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("episode length (s)", lambda q: q[0]), ("first taker possession (cycles)", lambda q: q[2]),
              ("pass travel, nearest (cycles)", lambda q: q[4]), ("ball speed after a kick (m/cycle)", lambda q: q[7]),
              ("keeper-ball distance while holding (m)", lambda q: q[8]), ("taker speed (m/cycle)", lambda q: q[9])]
    rq, sq = quantities(real), quantities(sim)
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, (title, pick) in zip(axes.ravel(), panels):
        a, b = pick(rq).pooled(), pick(sq).pooled()
        both = np.concatenate([a, b])
        if len(both):
            hi = float(np.percentile(both, 99)) if len(both) > 10 else float(both.max())
            bins = np.linspace(float(both.min()), max(hi, float(both.min()) + 1e-6), 40)
            for v, colour, who in ((a, "black", "real"), (b, "tab:orange", "simulator")):
                if len(v):
                    ax.hist(v, bins=bins, density=True, histtype="step", lw=1.6, color=colour, label=f"{who} (n={len(v)})")
            ax.legend(fontsize=8)
        ax.set_title(title, fontsize=10)
    fig.suptitle(f"{cell}: 3v2 20x20, rcssserver 19 + keepaway-0.6 (real) vs keepaway-bench task.profile=modern")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def excerpt_rcg(src: Path, dst: Path, first: int, end: int) -> Path:
    """``dst`` (gzipped): the game log ``src`` with only the shows of cycles [first, end) (and the play mode,
    team and message lines of that range, after the last ones before it); header and parameters kept."""
    timed = ("(show ", "(playmode ", "(team ", "(msg ")
    before: dict[str, bytes] = {}
    with open_log(src) as f, gzip.open(dst, "wb") as g:
        for raw in f:
            head = next((h for h in timed if raw.startswith(h.encode())), None)
            if head is None:
                g.write(raw)
                continue
            t = int(raw.split(None, 2)[1])
            if t < first:
                if head != "(show ":
                    before[head] = raw
                continue
            if t >= end:
                if head == "(show ":
                    break
                continue
            for k in list(before):
                g.write(before.pop(k))
            g.write(raw)
    return dst


# --- the policies suite -----------------------------------------------------------------------------------

def _game_dirs(cell: str, games: int) -> list[str]:
    return [f"{cell}-g{k}" for k in range(1, games + 1)]


def _log_of(folder: Path) -> Path:
    for name in ("keepaway.rcg", "keepaway.rcg.gz"):
        if (folder / name).is_file():
            return folder / name
    raise ConfigError(f"validate: real: {folder} has no keepaway.rcg (or .rcg.gz): a game folder of "
                      f"keepaway_bench.validation.server holds one")


def _check_game(folder: Path, cell: str) -> None:
    """A game folder of ``real=`` must have been played in the cell's configuration (its game.json)."""
    pol, view = cell_parts(cell)
    try:
        g = json.loads((folder / "game.json").read_text())
    except (OSError, ValueError) as e:
        raise ConfigError(f"validate: real: {folder / 'game.json'} cannot be read ({type(e).__name__})") from None
    want = {"keepers": 3, "takers": 2, "length": 20, "width": 20, "keeper_policy": pol, "taker_policy": "hand",
            "vision": 360 if view == "full" else int(view), "fullstate": view == "full"}
    got = {k: g.get(k, False if k == "fullstate" else None) for k in want}
    bad = [f"{k}={got[k]!r} (cell {cell} needs {v!r})" for k, v in want.items() if got[k] != v]
    if bad:
        raise ConfigError(f"validate: real: {folder} was played with {', '.join(bad)}")


def real_games(cells: list[str], games: int, episodes: int, rcss: str, real: str, work: Path, parallel: int,
               timeout_s: float) -> dict[str, list[Path]]:
    """Every cell's game folders: taken from ``real`` where it has them, else played into ``work/played``
    (``parallel`` games at a time, each in its own network namespace)."""
    from .server import play_real

    found: dict[str, list[Path | None]] = {}
    to_play = []
    for cell in cells:
        found[cell] = []
        for i, name in enumerate(_game_dirs(cell, games)):
            src = Path(real) / name if real else None
            if src is not None and src.is_dir():
                _log_of(src)
                _check_game(src, cell)
                found[cell].append(src)
            else:
                found[cell].append(None)
                to_play.append((cell, i, name))
    if to_play and not rcss:
        names = ", ".join(n for _, _, n in to_play[:4]) + (" ..." if len(to_play) > 4 else "")
        raise ConfigError(f"validate: rcss: required to play the games that real={real or '(none)'} lacks: {names}")
    (work / "played").mkdir(parents=True, exist_ok=True)
    stop = threading.Event()  # set when this thread is interrupted: every game stops its processes

    def play(job):
        cell, i, name = job
        pol, view = cell_parts(cell)
        g = play_real(rcss, keeper_policy=pol, vision=360 if view == "full" else int(view), fullstate=view == "full",
                      episodes=episodes, out=work / "played" / name, timeout_s=timeout_s,
                      min_episodes=max(1, episodes // 2), stop=stop)
        print(f"validate: {name}: {g.episodes} episodes, {g.cycles_per_s:.0f} cycles/s", file=sys.stderr)
        return cell, i, g.out

    pool = ThreadPoolExecutor(max_workers=max(1, parallel))
    try:
        for cell, i, path in pool.map(play, to_play):
            found[cell][i] = path
    except BaseException as e:  # Ctrl-C, SIGTERM or a failed game: stop the others, wait for their clean-up
        acknowledge_interrupt(e)
        stop.set()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return {c: [p for p in v if p is not None] for c, v in found.items()}


def run_policies(cells: list[str], games: int, episodes: int, fields: int, seed: int, rcss: str, real: str,
                 out: Path, parallel: int, excerpt: int, timeout_s: float, command: str = "", version: int = 1) -> dict:
    """The policies suite into ``out`` (module docstring); returns what validate.json records of it."""
    played = real_games(cells, games, episodes, rcss, real, out / ".work", parallel, timeout_s)
    rows, summary = [], {}
    (out / "histograms").mkdir(parents=True, exist_ok=True)
    for cell in cells:
        t0 = time.perf_counter()
        dirs = played[cell]
        real_json = [json.loads((d / "game.json").read_text()) if (d / "game.json").is_file() else {} for d in dirs]
        traces = [bh.read_trace(_log_of(d), d / "keepaway.kwy", episodes=g.get("episodes"))
                  for d, g in zip(dirs, real_json)]
        names = [d.name for d in dirs]
        real_st = bh.episode_stats(traces, names)
        kicks = bh.kick_detection(traces)
        for d, tr in zip(dirs, traces):  # the kept record of each game: .kwy, game.json, an rcg excerpt
            dst = out / "real" / d.name
            dst.mkdir(parents=True, exist_ok=True)
            for f in ("keepaway.kwy", "game.json"):
                if (d / f).is_file():
                    shutil.copy2(d / f, dst / f)
            e = tr.episodes.iloc[:excerpt]
            excerpt_rcg(_log_of(d), dst / "keepaway-excerpt.rcg.gz", int(e["start"].min()), int(e["end"].max()))
        del traces
        policy, prm_kw = native_policy(POLICIES[cell_parts(cell)[0]])
        task = cell_task(cell, version)
        n_sim = int(real_st.episodes.shape[0])
        with tempfile.TemporaryDirectory(prefix="kab-validate-", dir=out / ".work") as tmp:
            run = bh.simulate(task, policy, n_sim, fields, seed, tmp, prm_mod.build(task, **prm_kw))
            sim_traces = [bh.read_trace(p, p.with_suffix(".kwy"), drop_first=False) for p in run.paths]
            sim_st = bh.episode_stats(sim_traces, [f"field{f}" for f in range(fields)])
            dst = out / "sim" / cell
            dst.mkdir(parents=True, exist_ok=True)
            for p in run.paths:
                shutil.copy2(p.with_suffix(".kwy"), dst / p.with_suffix(".kwy").name)
            e = sim_traces[0].episodes.iloc[:excerpt]
            excerpt_rcg(run.paths[0], dst / "field0-excerpt.rcg.gz", int(e["start"].min()), int(e["end"].max()))
        del sim_traces
        t_sim = time.perf_counter()  # the same episodes at full speed: all fields in one batched call
        played_sim = play_fields(task, seed, n_sim, fields, policy=policy, prm=prm_mod.build(task, **prm_kw))
        sim_cps = sum(e.duration for f in played_sim for e in f) / (time.perf_counter() - t_sim)
        rows += compare(cell, real_st, sim_st)
        histograms(out / "histograms" / f"{cell}.png", cell, real_st, sim_st)
        summary[cell] = {
            "task": task.name, "policy": POLICIES[cell_parts(cell)[0]], "games": names,
            "real_episodes": n_sim, "sim_episodes": int(sim_st.episodes.shape[0]), "fields": fields, "seed": seed,
            "real_length": length_summary(real_st), "sim_length": length_summary(sim_st), "kick_detection": kicks,
            "real_cycles_per_s": [g.get("cycles_per_s") for g in real_json],
            "sim_cycles_per_s": sim_cps, "sim_recording_cycles_per_s": run.cycles_per_s,
            "seconds": time.perf_counter() - t0,
        }
        print(f"validate: {cell}: real {n_sim} episodes in {len(dirs)} games, simulator {fields} fields "
              f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    pd.DataFrame(rows).to_csv(out / "policies.csv", index=False, float_format="%.4g")
    (out / "policies.md").write_text(policies_markdown(rows, summary, command))
    return summary


def policies_markdown(rows: list[dict], summary: dict, command: str = "") -> str:
    """policies.md: the summary of episode lengths over the cells, then each cell's table."""
    lines = ["# Benchmark policies: the real server beside the simulator", "",
             f"Made by `{command or 'keepaway-bench validate suite=policies ...'}` (keepaway_bench/validation/validate.py: "
             "intervals are t intervals over the game means (real) and the field means (simulator); `differs`: the "
             "difference exceeds the two half-widths combined; KS over the pooled values).", "",
             "| cell | real: mean length s (games x episodes) | game means | simulator (fields x episodes) | field sd "
             "| difference | KS D (p) | out % real / sim |", "|---|---|---|---|---|---|---|---|"]
    by = {(r["cell"], r["quantity"]): r for r in rows}
    for cell, s in summary.items():
        r, o = by[(cell, "episode length")], by[(cell, "ball out of the region")]
        lines.append(f"| {cell} | {_fmt(r['real'], r['real_ci95'])} ({len(s['games'])} x ~{s['real_episodes'] // max(len(s['games']), 1)}) "
                     f"| {', '.join(f'{m:.2f}' for m in s['real_length']['group_means'])} "
                     f"| {_fmt(r['sim'], r['sim_ci95'])} ({s['fields']} x ~{s['sim_episodes'] // max(s['fields'], 1)}) "
                     f"| {s['sim_length']['group_sd']:.2f} | {r['difference']:+.2f}{' *' if r['differs'] else ''} "
                     f"| {r['ks_d']:.3f} ({r['ks_p']:.2g}) | {o['real']:.0f} / {o['sim']:.0f} |")
    lines += ["", "`*`: differs (outside the combined intervals).", ""]
    for cell, s in summary.items():
        rl, sl = s["real_length"], s["sim_length"]
        k = s["kick_detection"]
        lines += [f"## {cell} ({s['task']}, {s['policy']})", "",
                  f"Real: games {', '.join(s['games'])}, {s['real_episodes']} episodes; simulator: {s['fields']} fields "
                  f"of seed {s['seed']}, {s['sim_episodes']} episodes. Episode length p10 / p50 / p90: real "
                  f"{rl['p10']:.1f} / {rl['p50']:.1f} / {rl['p90']:.1f} s, simulator {sl['p10']:.1f} / {sl['p50']:.1f} / "
                  f"{sl['p90']:.1f} s. Kick rule against the real logs' kick counts: precision {k['precision']:.3f}, "
                  f"recall {k['recall']:.3f} ({k['logged']} logged kicks). Speed in this run: the real server "
                  f"{', '.join(f'{c:.0f}' for c in s['real_cycles_per_s'] if c)} cycles/s (its games), the simulator "
                  f"{s['sim_cycles_per_s']:.0f} cycles/s ({s['fields']} fields in one call, the same episodes).", "",
                  f"![{cell}](histograms/{cell}.png)", "",
                  "| quantity | unit | real (n) | simulator (n) | difference | differs | KS D (p) |",
                  "|---|---|---|---|---|---|---|"]
        for r in rows:
            if r["cell"] == cell:
                lines.append(f"| {r['quantity']} | {r['unit']} | {_fmt(r['real'], r['real_ci95'])} ({r['n_real']}) "
                             f"| {_fmt(r['sim'], r['sim_ci95'])} ({r['n_sim']}) | {r['difference']:+.2f} "
                             f"| {'yes' if r['differs'] else 'no'} | {r['ks_d']:.3f} ({r['ks_p']:.2g}) |")
        lines.append("")
    return "\n".join(lines)


def validate(args: list[str]) -> Path:
    """Run the command's suites into ``out`` (module docstring); ConfigError (one line) for bad options."""
    opts = parse_options(args, DEFAULTS, "validate")
    if opts["suite"] not in SUITES:
        raise ConfigError(f"validate: suite: {opts['suite']!r} is unknown; allowed: {', '.join(SUITES)}")
    if not opts["out"]:
        raise ConfigError("validate: out: required (a folder that does not exist yet)")
    out = Path(opts["out"]).resolve()
    if out.exists():
        raise ConfigError(f"validate: out: {out} exists; give a new folder")
    cells = [c for c in opts["cells"].split(",") if c]
    for c in cells:
        cell_parts(c)
    ints = {k: int_option("validate", k, opts[k], lo=lo) for k, lo in (
        ("games", 1), ("episodes", 1), ("fields", 1), ("seed", 0), ("version", 0), ("parallel", 1), ("reps", 4),
        ("excerpt", 1), ("timeout_s", 1))}
    games, episodes, fields, seed, version = (ints[k] for k in ("games", "episodes", "fields", "seed", "version"))
    if version not in VERSIONS:
        raise ConfigError(f"validate: version: {version} is unknown; allowed: {', '.join(map(str, VERSIONS))}")
    parallel, reps, excerpt, timeout_s = ints["parallel"], ints["reps"], ints["excerpt"], float(ints["timeout_s"])
    rcss = opts["rcss"]
    if rcss and not (Path(rcss) / "bin" / "rcssserver").is_file():
        raise ConfigError(f"validate: rcss: {rcss}/bin/rcssserver is missing; build it with python -m "
                          f"keepaway_bench.validation.build server_src=DIR player_src=DIR prefix={rcss}")
    if opts["suite"] in ("physics", "all") and not rcss:
        raise ConfigError("validate: rcss: required for suite=physics|all (the prefix of a built rcssserver)")
    if opts["real"] and not Path(opts["real"]).is_dir():
        raise ConfigError(f"validate: real: {opts['real']!r} is not a folder")
    command = "keepaway-bench validate " + " ".join(args)
    tmp = folder_beside(out)
    t0 = time.perf_counter()
    try:
        record: dict = {"command": command, "options": opts}
        if rcss and (Path(rcss) / "build.json").is_file():
            record["build"] = json.loads((Path(rcss) / "build.json").read_text())
        if opts["suite"] in ("physics", "all"):
            from .probes import run_probes

            run_probes(rcss, tmp / "physics", reps=reps, seed=seed, command=command, version=version)
        if opts["suite"] in ("policies", "all"):
            record["policies"] = run_policies(cells, games, episodes, fields, seed, rcss, opts["real"], tmp,
                                              parallel, excerpt, timeout_s, command, version)
        record["wall_s"] = time.perf_counter() - t0
        shutil.rmtree(tmp / ".work", ignore_errors=True)
        (tmp / "validate.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
        publish_folder(tmp, out)
    except BaseException as e:
        acknowledge_interrupt(e)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def main(args: list[str]) -> int:
    """The command: 0 on success, 2 (one line on stderr) for bad options, 1 (one line) for a game, a probe
    or a log that failed."""
    from .probes import ProbeError
    from .server import GameError

    try:
        with sigterm_interrupts():  # SIGTERM: the games' processes stopped, the temporary folder removed
            out = validate(args)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (GameError, ProbeError, bh.TraceError) as e:
        print(f"error: validate: {e}", file=sys.stderr)
        return 1
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
