"""How much of a framework learner's training time is not the network (issue 18's fourth target: at most 20%).

    python benchmarks/profile_learners.py [learners=dqn,ppo,torchrl_dqn,torchrl_ppo] [sim_hours=0.5] [perception=full]

Trains each learner with `keepaway-bench train` (3v2 20x20, default settings, one core, seed 0) under
cProfile, and splits the wall time into the network's own work and the rest. The network's work is
the time inside ``torch.nn.Module.__call__`` (every forward pass, acting and learning), inside
``torch.autograd.backward`` and inside the optimisers' ``step``. The rest is env stepping, observation
scaling, replay buffers, rollouts and bookkeeping; of it, the project's envs (the ``step`` and ``reset``
of the gymnasium and vector envs, the simulation included) and the simulation alone (the engine's
compiled kernels) are printed too, and every part per decision, from the run's decision count.
cProfile adds a cost to every Python call and none inside torch's C++ kernels, so it inflates the
Python-heavy rest. The shares printed are therefore an upper bound of the time outside the network.
"""

from __future__ import annotations

import contextlib
import cProfile
import io
import json
import pstats
import sys
import tempfile
import time
from pathlib import Path

from keepaway_bench.cli import main as cli
from keepaway_bench.options import float_option, parse_options
from keepaway_bench.task import ConfigError

LEARNERS = ("dqn", "ppo", "torchrl_dqn", "torchrl_ppo")
# (file suffix, function name) of the calls whose cumulative time is the network's own work
NETWORK = (("torch/nn/modules/module.py", "_call_impl"), ("torch/autograd/__init__.py", "backward"),
           ("torch/optim/optimizer.py", "wrapper"))
# the project's envs (outermost calls: none of them calls another) and the simulation inside them
ENV = (("keepaway_bench/envs/gym_env.py", "step"), ("keepaway_bench/envs/gym_env.py", "reset"),
       ("keepaway_bench/envs/vector_env.py", "step"), ("keepaway_bench/envs/vector_env.py", "reset"))
SIM = (("keepaway_bench/sim/engine.py", "_advance_serial"), ("keepaway_bench/sim/engine.py", "_advance_parallel"))


def cumulative_seconds(stats: pstats.Stats, calls: tuple[tuple[str, str], ...]) -> dict[str, float]:
    """Cumulative seconds of each (file suffix, function) entry, by function name (cProfile counts a
    recursive call's outermost frame only)."""
    out = {name: 0.0 for _, name in calls}
    for (file, _, func), (_, _, _, cum, _) in stats.stats.items():  # type: ignore[attr-defined]
        for suffix, name in calls:
            if func == name and file.replace("\\", "/").endswith(suffix):
                out[name] += cum
    return out


def main(args: list[str]) -> int:
    try:
        opts = parse_options(args, {"learners": ",".join(LEARNERS), "sim_hours": "0.5", "perception": "full"},
                             "profile_learners")
        learners = [x for x in opts["learners"].split(",") if x]
        bad = [x for x in learners if x not in LEARNERS]
        if bad:
            raise ConfigError(f"profile_learners: learners: {bad[0]!r} is not allowed; allowed: {', '.join(LEARNERS)}")
        hours = float_option("profile_learners", "sim_hours", opts["sim_hours"], above=0)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"framework learners on 3v2 20x20 {opts['perception']}, {hours:g} simulated hours each, under cProfile")
    print(f"{'learner':12s} {'wall s':>7s} {'decisions':>10s} {'forward':>8s} {'backward':>9s} {'optim':>6s} "
          f"{'not the network':>16s} {'of it: env':>11s} {'sim':>6s}   us/decision: network, env, rest")
    for name in learners:
        over = ["train", f"algorithm={name}", f"task.perception={opts['perception']}", "progress=false", "seed=0"]
        with tempfile.TemporaryDirectory() as d, contextlib.redirect_stdout(io.StringIO()):
            cli([*over, "budget.sim_hours=null", "budget.episodes=3", f"out={d}/warm"])  # compile and import first
            prof = cProfile.Profile()
            t0 = time.perf_counter()
            prof.enable()
            rc = cli([*over, f"budget.sim_hours={hours}", f"out={d}/run"])
            prof.disable()
            wall = time.perf_counter() - t0
            decisions = json.loads((Path(d) / "run" / "run.json").read_text())["decisions"] if rc == 0 else 0
        if rc != 0:
            print(f"error: profile_learners: training {name} failed", file=sys.stderr)
            return 1
        stats = pstats.Stats(prof)
        net = cumulative_seconds(stats, NETWORK)
        env = sum(cumulative_seconds(stats, ENV).values())
        sim = sum(cumulative_seconds(stats, SIM).values())
        network = sum(net.values())
        rest = wall - network

        def share(x: float) -> str:
            return f"{100 * x / wall:.1f}%"

        def per_decision(x: float) -> str:
            return f"{1e6 * x / decisions:.0f}"
        print(f"{name:12s} {wall:7.1f} {decisions:10,d} {share(net['_call_impl']):>8s} {share(net['backward']):>9s} "
              f"{share(net['wrapper']):>6s} {share(rest):>16s} {share(env):>11s} {share(sim):>6s}   "
              f"{per_decision(network)}, {per_decision(env)}, {per_decision(rest - env)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
