"""Episode lengths of the simulator against recorded real games, from their .kwy logs alone (issue 16).

    python -m keepaway_bench.validation.lengths real=<folder>[,<folder> ...] [cells=...] [fields=20]
        [seed=0] [version=1] [episodes=340]

Unlike ``keepaway-bench validate``, which needs each real game's full rcg log for the behaviour
statistics, this reads only the ``<cell>-g<k>/keepaway.kwy`` of every folder in ``real`` (as
results/validation/*/policies/real and results/validation/v1/real_* keep them), so it reruns from the
committed records without a server. Each game contributes its first ``episodes`` kept episodes
(episode 1 dropped, as server.py does); the simulator plays as many on ``fields`` fields of ``seed``
(validate.cell_task: 3v2 20x20, profile modern, dynamics ``version``). Per cell it prints the mean
length with its 95% t interval over the game means (real) and the field means (simulator), p10 / p50 / p90
of the pooled episodes, and issue 16's test: the mean inside the real interval or within 5% of the real
mean, whichever is wider, and each percentile within 10%.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..experiment.evaluate import play_fields
from ..experiment.records import read_kwy
from ..options import int_option, parse_options
from ..sim import params as prm_mod
from ..stats import mean_ci
from ..task import CYCLES_PER_SECOND, VERSIONS, ConfigError
from .validate import CELLS, POLICIES, cell_parts, cell_task, native_policy

DEFAULTS = {"real": "", "cells": ",".join(CELLS), "fields": "20", "seed": "0", "version": "1", "episodes": "340"}
MEAN_TOLERANCE, PERCENTILE_TOLERANCE = 0.05, 0.10  # issue 16


def real_lengths(folders: list[Path], cell: str, episodes: int) -> list[np.ndarray]:
    """Each real game's kept episode lengths (s) of ``cell``, game folders ``<cell>-g<k>`` of every folder."""
    games = []
    for folder in folders:
        for game in sorted(folder.glob(f"{cell}-g*")):
            try:
                log = read_kwy(game / "keepaway.kwy")
            except (OSError, ValueError) as e:
                raise ConfigError(f"lengths: real: {game / 'keepaway.kwy'} cannot be read ({e})") from None
            games.append(log.episodes["duration"].to_numpy()[1:episodes + 1] / CYCLES_PER_SECOND)
    if not games:
        raise ConfigError(f"lengths: real: no {cell}-g<k>/keepaway.kwy in {', '.join(map(str, folders))}")
    return games


def compare_cell(cell: str, games: list[np.ndarray], fields: int, seed: int, version: int) -> dict:
    """The simulator's episodes of ``cell`` beside the real games, and issue 16's test."""
    task = cell_task(cell, version)
    policy, prm_kw = native_policy(POLICIES[cell_parts(cell)[0]])
    real = np.concatenate(games)
    played = play_fields(task, seed, len(real), fields, policy=policy, prm=prm_mod.build(task, **prm_kw))
    sim = np.array([e.duration / CYCLES_PER_SECOND for f in played for e in f])
    real_mean, real_h = mean_ci([g.mean() for g in games])
    sim_mean, sim_h = mean_ci([np.mean([e.duration for e in f]) / CYCLES_PER_SECOND for f in played])
    q_real, q_sim = np.percentile(real, [10, 50, 90]), np.percentile(sim, [10, 50, 90])
    mean_ok = abs(sim_mean - real_mean) <= max(real_h, MEAN_TOLERANCE * real_mean)
    q_ok = bool(np.all(np.abs(q_sim - q_real) <= PERCENTILE_TOLERANCE * q_real + 1e-9))
    return {"cell": cell, "task": task.name, "games": len(games), "real_episodes": len(real),
            "sim_episodes": len(sim), "real": (real_mean, real_h, *q_real), "sim": (sim_mean, sim_h, *q_sim),
            "passes": mean_ok and q_ok}


def row(r: dict) -> str:
    """One markdown table row of a compared cell."""
    rm, rh, r10, r50, r90 = r["real"]
    sm, sh, s10, s50, s90 = r["sim"]
    return (f"| {r['cell']} | {r['games']} x {r['real_episodes'] // r['games']} | {rm:.2f} ± {rh:.2f} "
            f"({r10:.1f} / {r50:.1f} / {r90:.1f}) | {sm:.2f} ± {sh:.2f} ({s10:.1f} / {s50:.1f} / {s90:.1f}) | "
            f"{100 * (sm / rm - 1):+.1f}% | {'yes' if r['passes'] else 'no'} |")


def main(args: list[str]) -> int:
    """Print the table; 2 with one line on stderr for bad options or an unreadable log."""
    try:
        opts = parse_options(args, DEFAULTS, "lengths")
        if not opts["real"]:
            raise ConfigError("lengths: real: required; allowed: comma-separated folders of <cell>-g<k> game folders")
        folders = [Path(p) for p in opts["real"].split(",")]
        for f in folders:
            if not f.is_dir():
                raise ConfigError(f"lengths: real: {f} is not a folder")
        cells = opts["cells"].split(",")
        for c in cells:
            cell_parts(c)
        ints = {k: int_option("lengths", k, opts[k], lo=lo) for k, lo in (("fields", 1), ("seed", 0), ("version", None),
                                                                         ("episodes", 1))}
        if ints["version"] not in VERSIONS:
            raise ConfigError(f"lengths: version: {ints['version']} is unknown; allowed: "
                              f"{', '.join(map(str, VERSIONS))}")
        print(f"Episode length (s), mean ± 95% t interval over game / field means (p10 / p50 / p90); simulator: "
              f"{ints['fields']} fields of seed {ints['seed']}, version {ints['version']}; `passes`: issue 16's test.")
        print("\n| cell | real games x episodes | real | simulator | difference | passes |\n|---|---|---|---|---|---|")
        for c in cells:
            games = real_lengths(folders, c, ints["episodes"])
            print(row(compare_cell(c, games, ints["fields"], ints["seed"], ints["version"])), flush=True)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
