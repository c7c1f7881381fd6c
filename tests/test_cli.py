"""The command line's exit codes: main turns errors into one line on stderr and an exit code."""

import pytest

from keepaway_bench import cli
from keepaway_bench.experiment import config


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
