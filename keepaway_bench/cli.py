"""keepaway-bench command line: a small dispatcher, one function per subcommand (docs/layout.md).

    keepaway-bench eval task=3v2 algorithm=handcoded episodes=1000 [fields=20] seed=0
    keepaway-bench eval run=<train run folder> episodes=1000
    keepaway-bench train task=3v2 algorithm=sarsa budget.sim_hours=40 seed=0
    keepaway-bench tune task.perception=full
    keepaway-bench optimize algorithm=dqn trials=16 budget.sim_hours=10
    keepaway-bench bench [cycles=300000] [batch=64] [compile=true]
    keepaway-bench leaderboard results/ [threshold=handcoded] [last_hours=5] [nested=true] [out=results/leaderboard]
    keepaway-bench plot results/ out=results/plots [kind=all] [window=1000]
    keepaway-bench render run=<run folder> [episode=1] out=<file.gif|file.html> [fps=10]
    keepaway-bench <command> --help | keepaway-bench --version | keepaway-bench --completion bash
    keepaway-bench eval|train|tune|optimize --cfg job [key=value ...]   the resolved config; nothing runs
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import re
import sys
import textwrap
import typing
from pathlib import Path
from typing import Any, Callable

from . import __version__
from .experiment.sweep import MULTIRUN_FLAGS
from .task import PERCEPTIONS, ConfigError

WIDTH = 110
HYDRA_ARGS = "[-m] [--cfg job] [key=value ...]"
# what each command does, and examples (the overview and each command's --help)
ABOUT: dict[str, tuple[str, list[str]]] = {
    "eval": ("run a benchmark policy, or the saved agents of a train run, for N episodes split over fields=F fields "
             "(default 20: see-phase draws; the 95% CI is a t interval over the field means); writes a run folder "
             "(run.json, episodes.kwy, episodes.parquet)",
             ["keepaway-bench eval task=3v2 algorithm=handcoded episodes=1000 seed=0",
              "keepaway-bench eval run=outputs/train/3v2-20x20/sarsa/<time> episodes=1000"]),
    "train": ("train one learner per keeper for a budget of simulated hours; writes a run folder with checkpoints "
              "(resume=<run folder> continues one)",
              ["keepaway-bench train task=3v2 algorithm=sarsa budget.sim_hours=40 seed=0"]),
    "tune": ("the tuning sweep of the hand-coded keepers for one configuration (spec §11: 343 settings x 1000 "
             "episodes, the 5 best x 5000, the selected one x 10000); writes a tune folder and prints the line for "
             "configs/algorithm/handcoded_tuned.yaml",
             ["keepaway-bench tune task=3v2 task.perception=unrestricted"]),
    "optimize": ("an Optuna search over a learner's settings (TPE sampler, median pruner on the frozen evaluations): "
                 "trials=N train runs of budget.sim_hours each from configs/search_space/<algorithm>.yaml, in a search "
                 "folder with study.db (SQLite; the same out= goes on with a killed search); prints the best "
                 "settings as the train command that uses them",
                 ["keepaway-bench optimize algorithm=dqn task.perception=full trials=16 budget.sim_hours=10",
                  "keepaway-bench optimize out=outputs/optimize/3v2-20x20/dqn/<time> trials=24"]),
    "bench": ("print simulated cycles per second per perception mode (3v2, hand-coded keepers)",
              ["keepaway-bench bench cycles=300000 batch=64"]),
    "leaderboard": ("a table per task x algorithm from run folders, with scores normalised per task (0 = random, "
                    "1 = hand-coded), their aggregates over tasks (IQM, median, mean, optimality gap) and the "
                    "probability of improvement between learners (rliable; Markdown on stdout; out=<prefix> also "
                    "writes <prefix>.md, <prefix>.csv, <prefix>_aggregates.csv and <prefix>_improvement.csv; "
                    "nested=false skips the runs inside a run)",
                    ["keepaway-bench leaderboard results/ threshold=handcoded last_hours=5 out=results/leaderboard"]),
    "plot": ("figures from run folders into out=<folder>: curves.png (learning curves), histograms.png (episode "
             "durations of eval runs), summary.png (leaderboard scores), intervals.png (aggregates of normalised "
             "scores over tasks), improvement.png (probability of improvement), profiles.png (performance "
             "profiles); kind=all|curves|histograms|summary|intervals|improvement|profiles",
             ["keepaway-bench plot results/sarsa_3v2_200h results/fidelity out=results/plots window=1000"]),
    "render": ("replay an episode of an eval or train run folder (re-simulated) as an animated GIF, a "
               "self-contained HTML player or an rcssserver game log (.rcg)",
               ["keepaway-bench render run=outputs/eval/3v2-20x20/handcoded/<time> episode=2 out=ep2.html"]),
    "validate": ("the simulator beside the real rcssserver with the keepaway-0.6 players (a built prefix, see "
                 "docs/validation.md): physics probes from identical initial states, and the benchmark policies' "
                 "behaviour statistics (3v2 20x20; 360-degree, 90-degree and full-state vision); writes tables, "
                 "histograms and the logs' excerpts into out=<folder>",
                 ["keepaway-bench validate rcss=/work/rcss suite=all out=results/validation/run"]),
}
# the small tools' arguments and options (their defaults: the DEFAULTS of their modules)
TOOLS: dict[str, tuple[str, str | None, dict[str, str]]] = {  # name -> (arguments, module, option meanings)
    "bench": ("[key=value ...]", None, {
        "cycles": "simulated cycles per timing (the many-field timing runs twice as many)",
        "batch": "fields simulated side by side in the many-field timing",
        "compile": "also time the first call (import + compile with an empty numba cache)",
        "perception": "the perception modes to time, comma-separated"}),
    "leaderboard": ("FOLDER ... [key=value ...]", "keepaway_bench.analysis.leaderboard", {
        "threshold": "the score hours_to_threshold counts to: handcoded (each task's handcoded eval row) or seconds",
        "last_hours": "a train run's score: its mean episode duration over its last N simulated hours",
        "bootstrap": "bootstrap resamples of the 95% intervals over runs and of the aggregates over tasks (>= 100)",
        "seed": "the bootstrap's seed",
        "out": "also write <prefix>.md, <prefix>.csv, <prefix>_aggregates.csv and <prefix>_improvement.csv",
        "nested": "false: leave out the runs inside a run (teammates/, source/)"}),
    "plot": ("FOLDER ... out=<folder> [key=value ...]", "keepaway_bench.analysis.plots", {
        "out": "the folder the figures are written to (required)",
        "kind": "all | curves | histograms | summary | intervals | improvement | profiles",
        "window": "episodes in a learning curve's moving mean",
        "last_hours": "a train run's score: its last N simulated hours",
        "bootstrap": "bootstrap resamples of the intervals (>= 100; the profiles' bands use at most 2000)",
        "seed": "the bootstrap's seed"}),
    "render": ("run=<run folder> out=<file.gif|file.html> [key=value ...]", "keepaway_bench.render", {
        "run": "the eval or train run folder (required)",
        "episode": "the episode to replay (1 = the first)",
        "out": "the file written: .gif or .html (required)",
        "fps": "frames per second, at most 50 (10 is real time)"}),
    "validate": ("rcss=<prefix> suite=physics|policies|all out=<folder> [key=value ...]",
                 "keepaway_bench.validation.validate", {
        "rcss": "the prefix of the built server and players (python -m keepaway_bench.validation.build)",
        "suite": "physics | policies | all",
        "out": "the folder written (required; must not exist)",
        "cells": "the policies suite's cells: <rand|hold|hand><360|90|full>, comma-separated",
        "games": "real games per cell (each its own see-phase draw)",
        "episodes": "kept episodes per real game (episode 1 is dropped); the simulator plays as many in all",
        "fields": "the simulator's fields per cell",
        "seed": "the simulator's seed (the real server takes none)",
        "version": "the simulator's dynamics (task.version): 1 the real server's where measured, 0 the spec's",
        "real": "a folder of games already played (<cell>-g<k>, as out/real holds them): used instead of playing",
        "parallel": "real games played at a time (each in its own network namespace)",
        "reps": "repetitions of each physics probe",
        "excerpt": "episodes of each log kept as an rcg excerpt in out",
        "timeout_s": "the longest a real game may take"}),
}
BENCH_DEFAULTS = {"cycles": "300000", "batch": "64", "compile": "true", "perception": ",".join(PERCEPTIONS)}
FOLDERS = ("FOLDER", "a run folder, or a folder of run folders (one or more)")
GROUPS = {"task": "the task (configs/task/)", "algorithm": "the keepers' policy or learner (configs/algorithm/, plugins)"}
HELP_FLAGS = ("-h", "--help")
HYDRA_FLAGS = (*MULTIRUN_FLAGS, "--cfg", "--hydra-help", *HELP_FLAGS)
NO_SWEEP = {"optimize"}  # Hydra-composed commands without -m (a search runs its trials one after another)
NO_SWEEP_FLAGS = ("--cfg", *HELP_FLAGS)
HELP_ROW = ("-h, --help", "this help")
FLAG_ROWS = [
    ("-m, --multirun", "a sweep (Hydra multirun): a,b and range(a,b) values, one run folder per job in the sweep folder"),
    ("--cfg job", "print the resolved config as YAML and run nothing (with -m: every sweep at its first value)"),
    ("--hydra-help", "the Hydra overrides of a sweep: sweep folder, studies, launchers"),
]


def _table(rows: list[tuple[str, str]]) -> str:
    """``  left  meaning`` rows, the meanings in a column and wrapped."""
    width = min(max(len(left) for left, _ in rows), 28)
    return "".join(textwrap.fill(f"  {left:<{width}}  {meaning}", WIDTH, subsequent_indent=" " * (width + 4),
                                 break_long_words=False, break_on_hyphens=False) + "\n" for left, meaning in rows)


def _examples(examples: list[str], indent: str = "") -> str:
    return "".join(f"{indent}{'e.g.' if i == 0 else '    '} {e}\n" for i, e in enumerate(examples))


def _about(name: str) -> str:
    what, examples = ABOUT[name]
    lines = textwrap.wrap(f"{name:<6}  {what}", WIDTH, initial_indent="  ", subsequent_indent=" " * 10,
                          break_on_hyphens=False)
    return "\n".join(lines) + "\n" + _examples(examples, " " * 10)


USAGE = f"""usage: keepaway-bench <command> [key=value ...]
       keepaway-bench <command> --help      the command's options with their defaults
       keepaway-bench --version | --completion bash

commands:
{"".join(_about(name) for name in ABOUT)}  eval -m, train -m, tune -m  a sweep (Hydra multirun): one run folder per job in the sweep folder
          e.g. keepaway-bench train -m seed=0,1,2 task.perception=full,unrestricted
               keepaway-bench train -m +study=vision
  eval|train|tune|optimize --cfg job [key=value ...]  print the resolved config and run nothing
"""


def show_value(v: Any) -> str:
    """A default as it is written on the command line (null, true, [1,2], text as it is)."""
    return v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))


def _composed(config_name: str, groups: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, str], dict[str, list[str]]]:
    """The default config of ``config_name`` (resolved, without Hydra's part), its default group choices, and the
    options of ``groups``, found as compose_config finds them (configs/ and the plugins' config packages)."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from .experiment.config import plugin_overrides, store_schemas, to_container

    store_schemas()
    overrides = plugin_overrides()
    with initialize_config_module(config_module="keepaway_bench.configs", version_base="1.3"):
        cfg = compose(config_name=config_name, overrides=overrides, return_hydra_config=True)
        loader = GlobalHydra.instance().config_loader()
        options = {g: [o for o in loader.get_group_options(g, config_name=config_name, overrides=overrides)
                       if not o.endswith("_schema")] for g in groups}
    choices = dict(cfg.hydra.runtime.choices)
    return to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])), choices, options


def _fields(schema: type, prefix: str = "") -> list[tuple[str, str]]:
    """(key, meaning) of every field of a structured config but its config groups, nested dataclasses dotted;
    the meaning is the field's comment in experiment/config.py."""
    notes = dict(re.findall(r"^\s+(\w+):[^#\n]*#\s*(.+)$", inspect.getsource(schema), re.M))
    hints = typing.get_type_hints(schema)
    rows: list[tuple[str, str]] = []
    for f in dataclasses.fields(schema):
        key = prefix + f.name
        if key in GROUPS:
            continue
        if dataclasses.is_dataclass(hints[f.name]):
            rows += _fields(hints[f.name], key + ".")
        else:
            rows.append((key, notes[f.name]))
    return rows


def _value(cfg: dict[str, Any], key: str) -> Any:
    for part in key.split("."):
        cfg = cfg[part]
    return cfg


def _hydra_options(name: str) -> str:
    """The config groups and options of eval/train/tune, from their structured config (experiment/config.py)."""
    from .experiment.config import SCHEMAS

    schema = SCHEMAS[name]
    groups = tuple(f.name for f in dataclasses.fields(schema) if f.name in GROUPS)
    cfg, choices, options = _composed(name, groups)
    rows = []
    for g in groups:
        settings = " ".join(f"{g}.{k}={show_value(v)}" for k, v in cfg[g].items() if k != "name")
        rows.append((f"{g}={choices[g]}", f"{GROUPS[g]}: {', '.join(options[g])}; then {g}.<key>=<value>, "
                                          f"{choices[g]}'s: {settings}"))
    fields = [(f"{k}={show_value(_value(cfg, k))}", meaning) for k, meaning in _fields(schema)]
    flags = [FLAG_ROWS[1], HELP_ROW] if name in NO_SWEEP else [*FLAG_ROWS, HELP_ROW]
    return (f"config groups (group=default):\n{_table(rows)}\noptions (key=default):\n{_table(fields)}\n"
            f"flags:\n{_table(flags)}")


def _tool_defaults(name: str) -> dict[str, str]:
    module = TOOLS[name][1]
    return importlib.import_module(module).DEFAULTS if module else BENCH_DEFAULTS


def _tool_options(name: str) -> str:
    args, _, meanings = TOOLS[name]
    rows = [FOLDERS] if args.startswith("FOLDER") else []
    rows += [(f"{k}={v}", meanings.get(k, "")) for k, v in _tool_defaults(name).items()]
    return f"options (key=default):\n{_table(rows)}\nflags:\n{_table([HELP_ROW])}"


def command_help(name: str) -> str:
    """``keepaway-bench <name> --help``: what it does, its options with their defaults and meanings, examples."""
    what, examples = ABOUT[name]
    options = _tool_options(name) if name in TOOLS else _hydra_options(name)
    args = TOOLS[name][0] if name in TOOLS else "[--cfg job] [key=value ...]" if name in NO_SWEEP else HYDRA_ARGS
    return f"usage: keepaway-bench {name} {args}\n\n{textwrap.fill(what, WIDTH)}\n\n{options}\n{_examples(examples)}"


def hydra_help(name: str) -> str:
    """``--hydra-help``: the Hydra overrides that matter here (keepaway-bench composes configs itself, so
    Hydra's own app flags are not there)."""
    _, _, options = _composed(name, ("study", "hydra/launcher"))
    rows = [
        FLAG_ROWS[0],
        ("hydra.sweep.dir=<folder>", f"the sweep folder (default outputs/multirun/{name}/<date>_<time>, with +study: "
                                     "outputs/study/<study>/<date>_<time>); it must not exist or be empty"),
        ("+study=<study>", f"a study's sweep (configs/study/): {', '.join(options['study'])}"),
        ("hydra/launcher=<name>", f"where the jobs run: {', '.join(options['hydra/launcher'])}. "
                                  "basic (the default): one after another in this process; local: "
                                  "joblib, all cores (the studies' choice); ray_cluster: a running Ray cluster; slurm: "
                                  "Slurm jobs (submitit)"),
        ("hydra.launcher.<key>=<value>", "a launcher setting, e.g. hydra.launcher.n_jobs=2 (local), "
                                         "hydra.launcher.ray.init.address=<head>:6379 (ray_cluster), "
                                         "hydra.launcher.partition=<partition> (slurm)"),
        FLAG_ROWS[1],
    ]
    head = (f"Hydra overrides of keepaway-bench {name} -m (keepaway-bench composes its configs itself: Hydra's "
            "own flags --info, --shell-completion, -cp, -cn are not there):")
    return f"{textwrap.fill(head, WIDTH)}\n{_table(rows)}"


COMPLETION = """# keepaway-bench completion for bash: eval "$(keepaway-bench --completion bash)" in ~/.bashrc, or the
# output saved as ~/.local/share/bash-completion/completions/keepaway-bench (regenerate it for new plugins)
_keepaway_bench() {
    local cur=${COMP_LINE:0:COMP_POINT} words
    cur=${cur##*[[:space:]]}
    case $COMP_CWORD,${COMP_WORDS[1]} in
        1,*) words="%(commands)s" ;;
        *,--completion) words="bash" ;;
%(keys)s
    esac
    case $cur in
%(choices)s
    esac
    COMPREPLY=($(compgen -W "$words" -- "$cur"))
    COMPREPLY=("${COMPREPLY[@]#"${cur%%"${cur##*=}"}"}")  # bash completes what follows the last '='
    [[ ${COMPREPLY[0]} == *= ]] && compopt -o nospace 2>/dev/null
}
complete -F _keepaway_bench keepaway-bench
"""


def completion(shell: str) -> str:
    """``--completion bash``: a bash completion script for the commands, their keys and flags, and the
    task=/algorithm= choices."""
    if shell != "bash":
        raise ConfigError(f"--completion: {shell!r} is not supported; allowed: bash (zsh: run "
                          "`autoload -U bashcompinit && bashcompinit` first)")
    from .experiment.config import SCHEMAS

    _, _, options = _composed("eval", tuple(GROUPS))
    keys = {name: [*(f"{f.name}=" for f in dataclasses.fields(schema) if f.name in GROUPS),
                   *(f"{k}=" for k, _ in _fields(schema)), *(NO_SWEEP_FLAGS if name in NO_SWEEP else HYDRA_FLAGS)]
            for name, schema in SCHEMAS.items()}
    keys |= {name: [*(f"{k}=" for k in _tool_defaults(name)), *HELP_FLAGS] for name in TOOLS}
    return COMPLETION % {
        "commands": " ".join([*COMMANDS, *HELP_FLAGS, "--version", "--completion"]),
        "keys": "\n".join(f'        *,{name}) words="{" ".join(words)}" ;;' for name, words in keys.items()),
        "choices": "\n".join(f'        {g}=*) words="{" ".join(f"{g}={o}" for o in opts)}" ;;'
                             for g, opts in options.items()),
    }


def _flags(name: str, args: list[str]) -> tuple[dict[str, str], list[str]]:
    """The flags of ``args`` (--cfg with its value) and the other arguments; -m stays among them (the sweep
    code reads it). A flag the command does not have is a ConfigError naming the allowed ones."""
    allowed = HELP_FLAGS if name in TOOLS else NO_SWEEP_FLAGS if name in NO_SWEEP else HYDRA_FLAGS
    flags: dict[str, str] = {}
    rest: list[str] = []
    split = iter([p for a in args for p in (a.split("=", 1) if a.startswith("--cfg=") else [a])])
    for a in split:
        if a.startswith("-") and a not in allowed:
            raise ConfigError(f"{a}: unknown flag of {name}; allowed: {', '.join(allowed)}")
        if not a.startswith("-") or a in MULTIRUN_FLAGS:
            rest.append(a)
        else:
            flags[a] = next(split, "") if a == "--cfg" else ""
    return flags, rest


def show_config(name: str, what: str, args: list[str]) -> int:
    """``--cfg job``: the resolved config as YAML (with -m: every sweep at its first value); nothing runs."""
    from omegaconf import OmegaConf

    from .experiment.config import compose_config
    from .experiment.sweep import first_values

    if what != "job":
        raise ConfigError(f"--cfg{' ' + what if what else ''}: not supported; allowed: --cfg job (the run's config; "
                          "Hydra's own part: --hydra-help)")
    multirun, args = _multirun(args)
    if not multirun:
        _check_conflicts(name, args)
        resume = next((a.split("=", 1)[1] for a in args if a.startswith("resume=")), None)
        if name == "train" and resume:  # a resumed run goes on with its own config (run.json's)
            from .experiment.agents import read_train_run

            print(f"# resume: the config of {resume}'s run.json")
            print(OmegaConf.to_yaml(read_train_run(Path(resume), "resume")["config"]), end="")
            return 0
    if multirun:
        print("# -m: every sweep at its first value (the first job's config)")
    print(OmegaConf.to_yaml(compose_config(name, first_values(args) if multirun else args), resolve=True), end="")
    return 0


def _check_conflicts(name: str, args: list[str]) -> None:
    """Options that exclude each other: ``eval run=`` takes the run's task and algorithm; ``train
    resume=`` keeps the run's configuration."""
    if name == "eval" and any(a.startswith("run=") for a in args):
        other = [a for a in args if a.startswith(("task", "algorithm", "native="))]
        if other:
            raise ConfigError(f"run: a saved agent is evaluated on its own task with its own algorithm; remove {other[0]!r}")
    if name == "train" and any(a.startswith("resume=") for a in args):
        others = [a for a in args if not a.startswith(("resume=", "progress="))]
        if others:
            raise ConfigError(f"resume: a resumed run keeps its own configuration; remove {others[0]!r}")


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
    rest = [a for a in args if a not in MULTIRUN_FLAGS]
    return len(rest) != len(args), rest


def cmd_eval(args: list[str]) -> int:
    from .experiment.evaluate import check_eval, run_eval

    multirun, args = _multirun(args)
    if multirun:
        from .experiment.sweep import run_multirun

        return run_multirun("eval", "eval", args, run_eval, check_eval)
    _check_conflicts("eval", args)
    return _run("eval", args, run_eval, "")


def cmd_train(args: list[str]) -> int:
    from .experiment.train import run_train, validate

    multirun, args = _multirun(args)
    if multirun:
        from .experiment.sweep import run_multirun

        return run_multirun("train", "train", args, run_train, validate)
    _check_conflicts("train", args)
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


def cmd_optimize(args: list[str]) -> int:
    from .experiment.config import compose_config, to_container
    from .experiment.optimize import run_optimize

    out, summary = run_optimize(to_container(compose_config("optimize", args)))
    n = summary["trials"]
    print(f"{summary['config']['algorithm']['name']} search: {n['complete']} complete, {n['pruned']} pruned, "
          f"{n['fail']} failed trials")
    best = summary["best"]
    if best is None:
        print("no trial completed; nothing to recommend")
    else:
        hours = summary["config"]["budget"]["sim_hours"]
        print(f"best: trial {best['k']}, {best['value']:.2f} s (frozen evaluation after {hours:g} simulated hours, "
              f"seed {summary['config']['seed']}), run folder {best['run']}")
        print(best["train"])
    print(f"search folder: {out}")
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


def cmd_validate(args: list[str]) -> int:
    from .validation.validate import main as validate_main

    return validate_main(args)


COMMANDS = {"eval": cmd_eval, "train": cmd_train, "tune": cmd_tune, "optimize": cmd_optimize, "bench": cmd_bench, "leaderboard": cmd_leaderboard,
            "plot": cmd_plot, "render": cmd_render, "validate": cmd_validate}


def _dispatch(argv: list[str]) -> int:
    name, rest = argv[0], argv[1:]
    if name == "--version":
        print(f"keepaway-bench {__version__}")
        return 0
    if name == "--completion":
        print(completion(rest[0] if rest else ""), end="")
        return 0
    if name.startswith("-"):
        raise ConfigError(f"{name}: unknown flag; allowed: -h, --help, --version, --completion bash")
    if name not in COMMANDS:
        raise ConfigError(f"command {name!r} is unknown; allowed: {', '.join(COMMANDS)}")
    flags, rest = _flags(name, rest)
    if "-h" in flags or "--help" in flags:
        print(command_help(name), end="")
        return 0
    if "--hydra-help" in flags:
        print(hydra_help(name), end="")
        return 0
    if "--cfg" in flags:
        return show_config(name, flags["--cfg"], rest)
    return COMMANDS[name](rest)


def main(argv: list[str] | None = None) -> int:
    """The ``keepaway-bench`` command: 0 on success, 2 (one line on stderr) for bad input, 130 when
    interrupted (or the interrupt's own exit_code)."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    try:
        return _dispatch(argv)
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
