"""keepaway-bench command line: a small dispatcher, one function per subcommand (DESIGN.md §1, §7).

    keepaway-bench eval task=3v2 algorithm=handcoded episodes=1000 [fields=20] seed=0
    keepaway-bench eval run=<train run folder> episodes=1000
    keepaway-bench train task=3v2 algorithm=sarsa budget.sim_hours=40 seed=0
    keepaway-bench tune task.perception=full
    keepaway-bench bench [cycles=300000] [batch=64] [compile=true]
    keepaway-bench leaderboard results/ [threshold=handcoded] [last_hours=5] [nested=true] [out=results/leaderboard]
    keepaway-bench plot results/ out=results/plots [kind=all] [window=1000]
    keepaway-bench render run=<run folder> [episode=1] out=<file.gif|file.html> [fps=10]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Callable

from .task import ConfigError

USAGE = """usage: keepaway-bench <command> [key=value ...]

commands:
  eval    run a benchmark policy, or the saved agents of a train run, for N episodes split over fields=F
          fields (default 20: see-phase draws; the 95% CI is a t interval over the field means); writes a
          run folder (run.json, episodes.kwy, episodes.parquet)
          e.g. keepaway-bench eval task=3v2 algorithm=handcoded episodes=1000 seed=0
               keepaway-bench eval run=outputs/train/3v2-20x20/sarsa/<time> episodes=1000
  train   train one learner per keeper for a budget of simulated hours; writes a run folder with
          checkpoints (resume=<run folder> continues one)
          e.g. keepaway-bench train task=3v2 algorithm=sarsa budget.sim_hours=40 seed=0
  tune    the tuning sweep of the hand-coded keepers for one configuration (spec §11: 343 settings x 1000
          episodes, the 5 best x 5000, the selected one x 10000); writes a tune folder and prints the line
          for configs/algorithm/handcoded_tuned.yaml
          e.g. keepaway-bench tune task=3v2 task.perception=unrestricted
  eval -m, train -m, tune -m  a sweep (Hydra multirun): one run folder per job in the sweep folder
          e.g. keepaway-bench train -m seed=0,1,2 task.perception=full,unrestricted
               keepaway-bench train -m +study=vision
  bench   print simulated cycles per second per perception mode (3v2, hand-coded keepers)
          e.g. keepaway-bench bench cycles=300000 batch=64
  leaderboard  a table per task x algorithm from run folders (Markdown on stdout; out=<prefix> also writes
          <prefix>.md and <prefix>.csv; nested=false skips the runs inside a run)
          e.g. keepaway-bench leaderboard results/ threshold=handcoded last_hours=5 out=results/leaderboard
  plot    figures from run folders into out=<folder>: curves.png (learning curves), histograms.png (episode
          durations of eval runs), summary.png (leaderboard scores); kind=all|curves|histograms|summary
          e.g. keepaway-bench plot results/sarsa_3v2_200h results/fidelity out=results/plots window=1000
  render  replay an episode of an eval or train run folder (re-simulated) as an animated GIF or a
          self-contained HTML player
          e.g. keepaway-bench render run=outputs/eval/3v2-20x20/handcoded/<time> episode=2 out=ep2.html
"""


def _run(config_name: str, args: list[str], runner: Callable, what: str) -> int:
    """Compose the Hydra config, run, and print the summary of the run folder's own run.json."""
    from .experiment.config import compose_config, to_container

    out, summary = runner(to_container(compose_config(config_name, args)))
    algorithm = json.loads((Path(out) / "run.json").read_text())["algorithm"]
    print(f"{algorithm} on {summary.task}{what.format(n=summary.episodes)}:")
    print(summary.line())
    print(f"run folder: {out}")
    return 0


def _multirun(args: list[str]) -> tuple[bool, list[str]]:
    """Whether -m / --multirun is among the arguments, and the arguments without it."""
    from .experiment.sweep import MULTIRUN_FLAGS

    rest = [a for a in args if a not in MULTIRUN_FLAGS]
    return len(rest) != len(args), rest


def cmd_eval(args: list[str]) -> int:
    from .experiment.evaluate import check_eval, run_eval

    multirun, args = _multirun(args)
    if multirun:
        from .experiment.sweep import run_multirun

        return run_multirun("eval", "eval", args, run_eval, check_eval)
    if any(a.startswith("run=") for a in args):
        other = [a for a in args if a.startswith(("task", "algorithm", "native="))]
        if other:
            raise ConfigError(f"run: a saved agent is evaluated on its own task with its own algorithm; remove {other[0]!r}")
    return _run("eval", args, run_eval, "")


def cmd_train(args: list[str]) -> int:
    from .experiment.train import run_train, validate

    multirun, args = _multirun(args)
    if multirun:
        from .experiment.sweep import run_multirun

        return run_multirun("train", "train", args, run_train, validate)
    resume = [a for a in args if a.startswith("resume=")]
    others = [a for a in args if not a.startswith(("resume=", "progress="))]
    if resume and others:
        raise ConfigError(f"resume: a resumed run keeps its own configuration; remove {others[0]!r}")
    return _run("train", args, run_train, ", last {n} episodes")


def cmd_tune(args: list[str]) -> int:
    from .experiment.tune import run_tuning, validate

    multirun, args = _multirun(args)
    if multirun:
        from .experiment.sweep import run_multirun

        return run_multirun("tune", "tune", args, run_tuning, validate)
    from .experiment.config import compose_config, to_container
    from .experiment.tune import yaml_entry

    out, summary = run_tuning(to_container(compose_config("tune", args)))
    meta = json.loads((Path(out) / "run.json").read_text())
    print(f"{meta['label']} on {summary.task}: {meta['selected']}")
    print(f"final evaluation, {summary.line()}")
    print(f"tune folder: {out}")
    print("configs/algorithm/handcoded_tuned.yaml, under params:")
    print(yaml_entry(summary.task, meta["selected"], Path(out)))
    return 0


def cmd_bench(args: list[str]) -> int:
    from .bench import main as bench_main

    return bench_main(args)


def cmd_leaderboard(args: list[str]) -> int:
    from .analysis.leaderboard import main as leaderboard_main

    return leaderboard_main(args)


def cmd_plot(args: list[str]) -> int:
    from .analysis.plots import main as plot_main

    return plot_main(args)


def cmd_render(args: list[str]) -> int:
    from .render import main as render_main

    return render_main(args)


COMMANDS = {"eval": cmd_eval, "train": cmd_train, "tune": cmd_tune, "bench": cmd_bench, "leaderboard": cmd_leaderboard,
            "plot": cmd_plot, "render": cmd_render}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"error: command {name!r} is unknown; allowed: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    try:
        return COMMANDS[name](rest)
    except (ConfigError, FileExistsError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (PermissionError, NotADirectoryError, IsADirectoryError) as e:  # writing an out= folder
        print(f"error: out: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        print(str(e) or "interrupted", file=sys.stderr)
        return getattr(e, "exit_code", 130)


if __name__ == "__main__":
    sys.exit(main())
