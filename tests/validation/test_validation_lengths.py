"""python -m keepaway_bench.validation.lengths: the simulator's episode lengths beside recorded real games."""

import re
from pathlib import Path

import numpy as np
import pytest

from keepaway_bench.experiment.records import read_kwy
from keepaway_bench.validation import lengths

REAL = Path(__file__).parents[2] / "results" / "validation" / "v1" / "policies" / "real"


def test_real_lengths_are_each_games_kept_episodes_in_seconds():
    games = lengths.real_lengths([REAL], "hold360", 340)
    assert len(games) == 3
    first = read_kwy(REAL / "hold360-g1" / "keepaway.kwy").episodes["duration"].to_numpy()
    assert len(games[0]) == 340
    np.testing.assert_array_equal(games[0], first[1:341] / 10.0)  # episode 1 dropped


def test_the_command_prints_one_row_per_cell_and_the_same_numbers_twice(capsys):
    args = [f"real={REAL}", "cells=hold360,rand90", "fields=2", "episodes=10"]
    assert lengths.main(args) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("| hold360 ") or line.startswith("| rand90 ")]
    assert len(rows) == 2 and rows[0].startswith("| hold360 | 3 x 10 | ")
    assert lengths.main(args) == 0
    assert capsys.readouterr().out == out


def test_the_issues_test_uses_the_wider_of_the_interval_and_five_percent():
    games = [np.full(10, 10.0), np.full(10, 10.0)]  # no spread: the 5% rule decides
    r = lengths.compare_cell("hold360", games, fields=2, seed=0, version=1)
    assert r["real"][:2] == (10.0, 0.0) and r["passes"] is False  # always_hold lasts about 3 s, not 10


@pytest.mark.parametrize("args,message", [
    ([], r"^error: lengths: real: required"),
    (["real=/nonexistent/folder"], r"^error: lengths: real: /nonexistent/folder is not a folder"),
    ([f"real={REAL}", "cells=hold45"], r"^error: validate: cells: 'hold45' is unknown; allowed: rand360"),
    ([f"real={REAL}", "version=7"], r"^error: lengths: version: 7 is unknown; allowed: 0, 1"),
    ([f"real={REAL}", "fields=two"], r"^error: lengths: fields: 'two' is not allowed; allowed: integers >= 1"),
    ([f"real={REAL}", "speed=2"], r"^error: lengths: 'speed=2' is not allowed; allowed: real="),
    ([f"real={REAL.parent}", "cells=hold360"], r"^error: lengths: real: no hold360-g<k>/keepaway.kwy in"),
])
def test_bad_options_are_one_line_errors(args, message, capsys):
    assert lengths.main(args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert re.match(message, err)
