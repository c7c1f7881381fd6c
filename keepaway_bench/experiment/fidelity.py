"""The fidelity tables of docs/validation.md: benchmark policies beside the reference numbers of spec §16.

    python -m keepaway_bench.experiment.fidelity [episodes=2000] [fields=20] [seed=0] [out=results/fidelity]
                                                 [profile=modern] [version=1]

Runs `keepaway-bench eval` for random, always_hold and handcoded on 3v2-20x20 (``profile`` and dynamics
``version``: task.profile, task.version; the defaults are TaskSpec's) under each perception mode (run folders out/<mode>/<policy>, the episodes split over ``fields`` fields, intervals
over the field means) and writes results/fidelity/fidelity.md: the `full` table beside R8, the table of
the three modes, and the pass times of R7.
"""

from __future__ import annotations

import bisect
import sys
from pathlib import Path

import numpy as np

from ..algorithms.baselines import HandCodedAgent
from ..game import Game
from ..options import int_or_text, parse_options
from ..sim import engine
from ..sim.native_policy import POLICY_EXTERNAL, POLICY_HANDCODED
from ..sim.params import KICKABLE_R
from ..sim.skills import BALL_USABLE_AGE, PLAYER_USABLE_AGE
from ..sim.world import CYCLE, World, field_seeds
from ..task import PERCEPTIONS, ConfigError, TaskSpec
from .config import compose_config, to_container
from .evaluate import check_counts, field_quotas, run_eval
from .records import Summary
from .run_folder import remove_run_folder

# spec §16, R8: aabayomi/keepaway FS logs (different fork, newer server; not comparable)
REFERENCE_R8 = {"random": "6.6 / 6.4, 3% o", "always_hold": "16.7 / 12.3, 25% o", "handcoded": "32.9 / 24.8, 28% o"}
POLICIES = ("random", "always_hold", "handcoded")


def pass_times(task: TaskSpec, episodes: int, seed: int, fields: int = 1) -> tuple[float, int, float, int]:
    """Mean cycles from a hand-coded pass decision to the next decision of another keeper in the same
    episode, for passes to the nearest (action 1) and to the farthest teammate (action n-1), over
    ``episodes`` episodes split over ``fields`` fields (field_quotas); spec §16 R7."""
    near: list[int] = []
    far: list[int] = []
    for f, quota in enumerate(field_quotas(episodes, fields)):
        log: list[tuple[int, int, int]] = []
        game = Game(task, seed, first_field=f)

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

        starts: list[int] = []
        game.run([[Logged(k) for k in range(task.keepers)]], POLICY_EXTERNAL,
                 lambda ep: (starts.append(ep.start), len(starts) < quota)[1])
        for (t, k, a), (t2, k2, _) in zip(log, log[1:]):
            same = bisect.bisect_right(starts, t) == bisect.bisect_right(starts, t2)
            if a > 0 and k2 != k and same:
                (near if a == 1 else far if a == task.keepers - 1 else []).append(t2 - t)
    return float(np.mean(near)), len(near), float(np.mean(far)), len(far)


def belief_stats(task: TaskSpec, cycles: int, seed: int) -> tuple[float, float]:
    """Hand-coded keepers of one field followed cycle by cycle in a noisy mode: the share of keeper
    cycles in which the keeper's ball is unusable (age > 10, §7.4), and the share of cycles with the
    ball believed kickable in which some other player is unusable (age > 12), so that the keeper holds
    without a state vector (§9.2, §10)."""
    w = World(task, field_seeds(seed, 1))
    engine.reset(w)
    n, P = task.keepers, task.n_players
    lost = with_ball = blind = 0
    for t in range(1, cycles + 1):
        engine.advance(w, POLICY_HANDCODED, until=t)  # beliefs of the update of cycle t - 1
        for k in range(n):
            pl, bl, age = w.bpl[0, k], w.bball[0, k], w.bage[0, k]
            lost += int(age[P, 0] > BALL_USABLE_AGE)
            if np.hypot(*(bl[:2] - pl[k, :2])) < KICKABLE_R:
                with_ball += 1
                blind += int(np.any(np.delete(age[:P, 0], k) > PLAYER_USABLE_AGE))
    return lost / (cycles * n), blind / max(1, with_ball)


def _run(root: Path, mode: str, name: str, episodes: str, fields: str, seed: str, dynamics: list[str]) -> Summary:
    run_dir = root / mode / name
    remove_run_folder(run_dir)
    cfg = to_container(compose_config("eval", [f"task.perception={mode}", *dynamics, f"algorithm={name}",
                                               f"episodes={episodes}", f"fields={fields}", f"seed={seed}",
                                               f"out={run_dir}", "progress=false"]))
    return run_eval(cfg)[1]


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"episodes": "2000", "fields": "20", "seed": "0", "out": "results/fidelity",
                                    "profile": TaskSpec().profile, "version": str(TaskSpec().version)}, "fidelity")
        check_counts({"episodes": int_or_text(opts["episodes"]), "fields": int_or_text(opts["fields"]),
                      "seed": int_or_text(opts["seed"])})
        base = TaskSpec(profile=opts["profile"], version=int_or_text(opts["version"]))
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    root = Path(opts["out"])
    dynamics = [f"task.profile={base.profile}", f"task.version={base.version}"]
    runs = {(mode, name): _run(root, mode, name, opts["episodes"], opts["fields"], opts["seed"], dynamics)
            for mode in PERCEPTIONS for name in POLICIES}
    command = (f"`python -m keepaway_bench.experiment.fidelity episodes={opts['episodes']} fields={opts['fields']} "
               f"seed={opts['seed']} profile={base.profile} version={base.version}`")
    full = runs["full", POLICIES[0]].task
    per = f"{opts['episodes']} episodes per policy on {opts['fields']} fields (seed {opts['seed']})"
    lines = [
        f"Configuration `{full}`, {per}; command: {command}. 95% CI: a t interval over the field means.",
        "",
        "| policy | mean (s) | 95% CI | between-field sd (s) | median (s) | sd (s) | out / taken | reference R8 mean / median (s), out |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in POLICIES:
        s = runs["full", name]
        lines.append(f"| {name} | {s.mean_s:.2f} | ±{s.ci95_s:.2f} | {s.field_sd_s:.2f} | {s.median_s:.2f} | {s.sd_s:.2f} | "
                     f"{100 * s.frac_out:.0f}% / {100 * s.frac_taken:.0f}% | {REFERENCE_R8[name]} |")
    lines += [
        "",
        f"Perception modes (§7.1), 3v2-20x20/{base.profile}" + (f" (dynamics v{base.version})" if base.version else "")
        + f", {per} per cell; same command. Mean episode duration in "
        "seconds ± 95% CI over the field means (median; out-of-bounds share; sd of the field means):",
        "",
        "| policy | " + " | ".join(PERCEPTIONS) + " |",
        "|---|" + "---|" * len(PERCEPTIONS),
    ]
    for name in POLICIES:
        cells = [f"{s.mean_s:.2f} ± {s.ci95_s:.2f} ({s.median_s:.2f}; {100 * s.frac_out:.0f}% o; field sd {s.field_sd_s:.2f})"
                 for s in (runs[mode, name] for mode in PERCEPTIONS)]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Beliefs of the hand-coded keepers, 20,000 cycles of one field per mode, seed "
              f"{opts['seed']}: share of keeper cycles with the ball unusable (age > 10) / share of with-ball "
              "cycles without a state vector (another player unusable, age > 12):"]
    for mode in ("unrestricted", "narrow"):
        lost, blind = belief_stats(TaskSpec(profile=base.profile, version=base.version, perception=mode), 20000,
                                   int(opts["seed"]))
        lines.append(f"- `{mode}`: {100 * lost:.1f}% / {100 * blind:.1f}%")
    lines.append("")
    for mode in ("full", "unrestricted"):
        task25 = TaskSpec(length=25, width=25, profile=base.profile, version=base.version, perception=mode)
        near, n_near, far, n_far = pass_times(task25, 500, int(opts["seed"]), min(int(opts["fields"]), 500))
        lines.append(f"Pass times, hand-coded keepers, `{task25.name}`, 500 episodes on {min(int(opts['fields']), 500)} "
                     f"fields: {near:.1f} cycles to the "
                     f"nearest teammate ({n_near} passes), {far:.1f} to the farthest ({n_far}).")
    lines.append("Spec §16 R7 (ICML07, 25x25, rcssserver 9.4.5 with keepaway-0.6 players): 7.4 and 9.5 cycles.")
    text = "\n".join(lines) + "\n"
    (root / "fidelity.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
