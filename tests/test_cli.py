"""The command line's conventions (keepaway_bench/cli.py): --help per command (derived from the structured
configs), --version, --cfg job, --hydra-help, bash completion, unknown flags, the exit codes of main."""

import dataclasses
import subprocess
import typing

import pytest
import yaml

import keepaway_bench
from keepaway_bench import cli
from keepaway_bench.analysis import leaderboard, plots
from keepaway_bench.experiment import config
from keepaway_bench.render import DEFAULTS as RENDER_DEFAULTS

SCHEMAS = {"eval": config.EvalConfig, "train": config.TrainConfig, "tune": config.TuneConfig,
           "optimize": config.OptimizeConfig}
TOOL_DEFAULTS = {"leaderboard": leaderboard.DEFAULTS, "plot": plots.DEFAULTS, "render": RENDER_DEFAULTS}


def _keys(schema: type, prefix: str = "") -> list[str]:
    """Every option of a structured config, nested ones dotted; the config groups left out."""
    hints = typing.get_type_hints(schema)
    keys = []
    for f in dataclasses.fields(schema):
        if f.name in ("task", "algorithm"):
            continue
        if dataclasses.is_dataclass(hints[f.name]):
            keys += _keys(hints[f.name], f"{prefix}{f.name}.")
        else:
            keys.append(prefix + f.name)
    return keys


def _help(capsys, *argv: str) -> str:
    assert cli.main(list(argv)) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    return captured.out


def _option_lines(text: str) -> dict[str, tuple[str, str]]:
    """key -> (default, meaning) of the help's `  key=default  meaning` lines."""
    out = {}
    for line in text.splitlines():
        head, _, meaning = line.strip().partition("  ")
        if line.startswith("  ") and "=" in head and not head.startswith("-"):
            key, _, default = head.partition("=")
            out[key] = (default, meaning.strip())
    return out


@pytest.mark.parametrize("command", list(cli.COMMANDS))
@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_every_command_has_its_own_help(capsys, command, flag):
    text = _help(capsys, command, flag)
    assert text.startswith(f"usage: keepaway-bench {command} ")
    assert "e.g. keepaway-bench " + command in text


@pytest.mark.parametrize("command", list(SCHEMAS))
def test_the_help_of_a_hydra_command_lists_every_field_of_its_structured_config(capsys, command):
    text = _help(capsys, command, "--help")
    options = _option_lines(text)
    defaults = config.to_container(config.compose_config(command, []))
    for key in _keys(SCHEMAS[command]):
        assert key in options, key
        default, meaning = options[key]
        value = defaults
        for part in key.split("."):
            value = value[part]
        assert default == cli.show_value(value), key
        assert meaning, f"{key}: no meaning (give its field in experiment/config.py a comment)"
    flat = " ".join(text.split())  # the long lines are wrapped
    assert "task=3v2" in flat and "3v2, 4v3, 5v4" in flat and "task.perception=unrestricted" in flat
    if command != "tune":
        default = {"train": "sarsa", "optimize": "dqn"}.get(command, "handcoded")
        assert f"algorithm={default}" in flat and "always_hold, dqn, dqn_tuned, handcoded" in flat
    assert "--cfg job" in flat and ("-m, --multirun" in flat) == (command != "optimize")


@pytest.mark.parametrize("command", list(TOOL_DEFAULTS))
def test_the_help_of_a_tool_lists_its_options_with_their_defaults(capsys, command):
    options = _option_lines(_help(capsys, command, "-h"))
    for key, default in TOOL_DEFAULTS[command].items():
        assert options[key][0] == default and options[key][1], key


def test_the_bench_help_lists_its_options(capsys):
    options = _option_lines(_help(capsys, "bench", "--help"))
    assert options["cycles"][0] == "300000" and options["perception"][0] == "full,unrestricted,narrow"
    assert set(options) == {"cycles", "batch", "compile", "perception"}


def test_config_groups_list_the_options_of_plugins_too(capsys, tmp_path, monkeypatch):
    """A plugin's config package on Hydra's search path (how compose_config finds it) adds its algorithms."""
    (tmp_path / "plugin_cfgs" / "algorithm").mkdir(parents=True)
    (tmp_path / "plugin_cfgs" / "__init__.py").write_text("")
    (tmp_path / "plugin_cfgs" / "algorithm" / "my_learner.yaml").write_text("name: my_learner\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(config, "plugin_overrides", lambda: ["hydra.searchpath=[pkg://plugin_cfgs]"])
    assert "my_learner" in _help(capsys, "train", "--help")
    assert "algorithm=my_learner" in _help(capsys, "--completion", "bash")


def test_version(capsys):
    assert _help(capsys, "--version") == f"keepaway-bench {keepaway_bench.__version__}\n"


def test_cfg_job_prints_the_resolved_config_and_runs_nothing(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = yaml.safe_load(_help(capsys, "train", "--cfg", "job", "algorithm=dqn", "seed=3", "task.perception=full"))
    assert cfg["seed"] == 3 and cfg["algorithm"]["name"] == "dqn" and cfg["task"]["perception"] == "full"
    assert cfg["budget"]["sim_hours"] == 40.0 and "hydra" not in cfg
    text = _help(capsys, "eval", "-m", "--cfg=job", "seed=4,5", "+study=benchmarks")
    assert text.startswith("# -m:") and yaml.safe_load(text)["seed"] == 4
    assert yaml.safe_load(_help(capsys, "tune", "--cfg", "job", "top=2"))["top"] == 2
    assert list(tmp_path.iterdir()) == []  # no outputs/ folder


def test_cfg_job_checks_the_same_conflicts_and_shows_a_resumed_runs_own_config(capsys, tmp_path):
    """--cfg job printed a composed config for `eval run=<x> task=4v3` and for `train resume=<x>`, which
    the runs themselves refuse or ignore."""
    import json

    assert cli.main(["eval", "--cfg", "job", "run=somewhere", "task=4v3"]) == 2
    assert "error: run: a saved agent is evaluated on its own task" in capsys.readouterr().err
    assert cli.main(["train", "--cfg", "job", "resume=somewhere", "seed=2"]) == 2
    assert "error: resume: a resumed run keeps its own configuration; remove 'seed=2'" in capsys.readouterr().err
    run = tmp_path / "run"
    run.mkdir()
    own = {"seed": 7, "task": {"keepers": 3}, "budget": {"sim_hours": 1.5}}
    (run / "run.json").write_text(json.dumps({"command": "train", "config": own, "status": "running"}))
    text = _help(capsys, "train", "--cfg", "job", f"resume={run}")
    assert text.startswith(f"# resume: the config of {run}'s run.json") and yaml.safe_load(text) == own


@pytest.mark.parametrize("argv, words", [
    (["train", "--cfg", "all"], "--cfg all"),
    (["train", "--cfg", "hydra"], "--cfg hydra"),
    (["train", "--cfg"], "--cfg"),
    (["train", "--cfg", "job", "task.perceptio=full"], "perceptio"),
    (["train", "--foo"], "--foo"),
    (["eval", "-x", "seed=1"], "-x"),
    (["bench", "-m"], "-m"),
    (["leaderboard", "results/", "--cfg", "job"], "--cfg"),
    (["--foo"], "--foo"),
    (["--completion", "zsh"], "zsh"),
])
def test_a_bad_flag_is_one_line_naming_it_and_exit_code_2(capsys, argv, words):
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("error: ") and captured.err.count("\n") == 1
    assert words in captured.err
    if argv[-1] in ("--foo", "-x", "-m"):
        assert "allowed: " in captured.err and "--help" in captured.err


def test_hydra_help_lists_the_sweep_overrides_and_launchers(capsys):
    text = _help(capsys, "train", "--hydra-help")
    assert "hydra.sweep.dir=" in text and "+study=" in text and "vision" in text
    assert "ray_cluster" in text and "local" in text and "--cfg job" in text


def _complete(script: str, line: str) -> list[str]:
    """What bash completes for ``line`` (the cursor at its end) with the completion script."""
    words = line.split(" ")
    test = (f"{script}\nCOMP_LINE='{line}'; COMP_POINT={len(line)}; COMP_WORDS=({' '.join(map(repr, words))}); "
            f"COMP_CWORD={len(words) - 1}; _keepaway_bench; printf '%s\\n' \"${{COMPREPLY[@]}}\"")
    out = subprocess.run(["bash", "-c", test], capture_output=True, text=True, check=True).stdout
    return out.split()


def test_the_bash_completion_completes_commands_keys_and_group_choices(capsys):
    script = _help(capsys, "--completion", "bash")
    assert "complete " in script and len(script.splitlines()) < 40
    assert _complete(script, "keepaway-bench tr") == ["train"]
    assert _complete(script, "keepaway-bench --v") == ["--version"]
    assert "budget.sim_hours=" in _complete(script, "keepaway-bench train bu")
    assert _complete(script, "keepaway-bench eval alg") == ["algorithm="]
    assert _complete(script, "keepaway-bench train task=") == ["3v2", "4v3", "5v4"]  # bash splits at '='
    assert _complete(script, "keepaway-bench eval algorithm=ha") == ["handcoded", "handcoded_tuned"]
    assert _complete(script, "keepaway-bench tune --c") == ["--cfg"]
    assert _complete(script, "keepaway-bench render f") == ["fps="]


class _Terminated(KeyboardInterrupt):
    exit_code = 143


@pytest.mark.parametrize("error, code, line", [
    (PermissionError(13, "Permission denied", "/x/run.json"), 2, "error: out: "),
    (NotADirectoryError(20, "Not a directory", "/f/run"), 2, "error: out: "),
    (IsADirectoryError(21, "Is a directory", "/d"), 2, "error: out: "),
    (FileExistsError("out: '/x' already exists and is not empty"), 2, "error: out: '/x' already exists"),
    (config.ConfigError("seed: bad"), 2, "error: seed: bad"),
    (KeyboardInterrupt(), 130, "interrupted"),
    (_Terminated("terminated (SIGTERM)"), 143, "terminated (SIGTERM)"),
])
def test_main_turns_errors_into_one_line_and_an_exit_code(capsys, monkeypatch, error, code, line):
    def fail(args):
        raise error

    monkeypatch.setitem(cli.COMMANDS, "eval", fail)
    assert cli.main(["eval", "seed=1"]) == code
    err = capsys.readouterr().err
    assert err.startswith(line) and err.count("\n") == 1
