"""The one option grammar of the tools (keepaway_bench/options.py): key=value, typed values, one-line errors."""

import pytest

from keepaway_bench.options import bool_option, choice_option, float_option, int_option, parse_options
from keepaway_bench.task import ConfigError


def test_parse_options_fills_defaults_and_takes_required_keys():
    opts = parse_options(["out=/o", "reps=4"], {"reps": "200", "seed": "0"}, "probes", required={"out": "DIR"})
    assert opts == {"reps": "4", "seed": "0", "out": "/o"}
    assert parse_options(["a=x=y"], {"a": ""}, "t") == {"a": "x=y"}  # the value is everything after the first '='


@pytest.mark.parametrize("args, message", [
    (["colour=red"], "probes: 'colour=red' is not allowed; allowed: prefix=, reps="),
    (["reps"], "probes: 'reps' is not allowed; allowed: prefix=, reps="),
    ([], "probes: missing prefix=DIR; required: prefix=DIR"),
])
def test_parse_options_errors_name_the_tool_and_the_allowed_keys(args, message):
    with pytest.raises(ConfigError, match=f"^{message}$"):
        parse_options(args, {"reps": "200"}, "probes", required={"prefix": "DIR"})


@pytest.mark.parametrize("call, message", [
    (lambda: int_option("t", "jobs", "two", lo=1), "t: jobs: 'two' is not allowed; allowed: integers >= 1"),
    (lambda: int_option("t", "jobs", "0", lo=1), "t: jobs: 0 is not allowed; allowed: integers >= 1"),
    (lambda: float_option("t", "length", "nan", above=0), "t: length: 'nan' is not allowed; allowed: a finite number > 0"),
    (lambda: float_option("t", "length", "0", above=0), "t: length: '0' is not allowed; allowed: a finite number > 0"),
    (lambda: bool_option("t", "rcg", "yes"), "t: rcg: 'yes' is not allowed; allowed: true, false"),
    (lambda: choice_option("t", "task", "6v5", ("3v2", "4v3")), "t: task: '6v5' is not allowed; allowed: 3v2, 4v3"),
])
def test_typed_values_are_checked(call, message):
    with pytest.raises(ConfigError, match=f"^{message}$"):
        call()


def test_typed_values_convert():
    assert int_option("t", "k", "-3") == -3 and int_option("t", "k", "5", lo=5) == 5
    assert float_option("t", "k", "2.5", above=0) == 2.5 and float_option("t", "k", "-1") == -1.0
    assert bool_option("t", "k", "true") is True and bool_option("t", "k", "false") is False
    assert choice_option("t", "k", "4v3", ("3v2", "4v3")) == "4v3"
