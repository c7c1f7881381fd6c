"""The README fidelity table: benchmark policies beside the reference numbers of spec §16.

    python -m keepaway_bench.experiment.fidelity [episodes=2000] [seed=0] [out=results/fidelity]

Runs `keepaway-bench eval` for random, always_hold and handcoded on 3v2-20x20/classic/full and
writes a Markdown table (results/fidelity/fidelity.md) built from the run folders.
"""

from __future__ import annotations

import bisect
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from ..algorithms.baselines import POLICY_EXTERNAL, HandCodedAgent
from ..game import Game
from ..sim.world import CYCLE
from ..task import TaskSpec
from .config import compose_config, to_container
from .evaluate import run_eval

# spec §16, R8: aabayomi/keepaway FS logs (different fork, newer server; not comparable)
REFERENCE_R8 = {"random": "6.6 / 6.4, 3% o", "always_hold": "16.7 / 12.3, 25% o", "handcoded": "32.9 / 24.8, 28% o"}
POLICIES = ("random", "always_hold", "handcoded")


def pass_times(task: TaskSpec, episodes: int, seed: int) -> tuple[float, int, float, int]:
    """Mean cycles from a hand-coded pass decision to the next decision of another keeper in the same
    episode, for passes to the nearest (action 1) and to the farthest teammate (action n-1); spec §16 R7."""
    log: list[tuple[int, int, int]] = []

    class Logged(HandCodedAgent):
        def __init__(self, k: int) -> None:
            super().__init__(task.keepers, task.takers)
            self.k = k

        def start_episode(self, obs: np.ndarray) -> int:
            return self.step(0.0, obs)

        def step(self, reward: float, obs: np.ndarray) -> int:
            a = self.act(obs)
            log.append((int(game.world.fi[0, CYCLE]), self.k, a))
            return a

    game = Game(task, seed)
    starts: list[int] = []
    game.run([[Logged(k) for k in range(task.keepers)]], POLICY_EXTERNAL,
             lambda ep: (starts.append(ep.start), len(starts) < episodes)[1])
    near: list[int] = []
    far: list[int] = []
    for (t, k, a), (t2, k2, _) in zip(log, log[1:]):
        same = bisect.bisect_right(starts, t) == bisect.bisect_right(starts, t2)
        if a > 0 and k2 != k and same:
            (near if a == 1 else far if a == task.keepers - 1 else []).append(t2 - t)
    return float(np.mean(near)), len(near), float(np.mean(far)), len(far)


def main(args: list[str]) -> int:
    opts = {"episodes": "2000", "seed": "0", "out": "results/fidelity"}
    for a in args:
        k, _, v = a.partition("=")
        if k not in opts:
            print(f"error: {a!r} is not allowed; allowed: episodes=, seed=, out=", file=sys.stderr)
            return 2
        opts[k] = v
    root = Path(opts["out"])
    rows = []
    for name in POLICIES:
        run_dir = root / name
        if run_dir.exists():
            shutil.rmtree(run_dir)
        cfg = to_container(compose_config("eval", [f"algorithm={name}", f"episodes={opts['episodes']}",
                                                   f"seed={opts['seed']}", f"out={run_dir}", "progress=false"]))
        _, s = run_eval(cfg)
        rows.append((name, s))
    task = json.loads((root / POLICIES[0] / "run.json").read_text())["task"]
    lines = [
        f"Configuration `{task}`, {opts['episodes']} episodes per policy, seed {opts['seed']}; "
        f"command: `python -m keepaway_bench.experiment.fidelity episodes={opts['episodes']} seed={opts['seed']}`.",
        "",
        "| policy | mean (s) | 95% CI | median (s) | sd (s) | out / taken | reference R8 mean / median (s), out |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in rows:
        lines.append(f"| {name} | {s.mean_s:.2f} | ±{s.ci95_s:.2f} | {s.median_s:.2f} | {s.sd_s:.2f} | "
                     f"{100 * s.frac_out:.0f}% / {100 * s.frac_taken:.0f}% | {REFERENCE_R8[name]} |")
    task25 = TaskSpec(length=25, width=25)
    near, n_near, far, n_far = pass_times(task25, 500, int(opts["seed"]))
    lines += [
        "",
        f"Pass times, hand-coded keepers, `{task25.name}`, 500 episodes: {near:.1f} cycles to the nearest "
        f"teammate ({n_near} passes), {far:.1f} to the farthest ({n_far}); spec §16 R7 (ICML07, 25x25, "
        "rcssserver 9.4.5 with keepaway-0.6 players): 7.4 and 9.5 cycles.",
    ]
    text = "\n".join(lines) + "\n"
    (root / "fidelity.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
