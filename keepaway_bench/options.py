"""The one option grammar of every subcommand and tool: ``key=value`` arguments.

``train``, ``eval`` and ``tune`` take Hydra overrides, which are ``key=value`` too (with dotted keys,
``+key=``, and sweeps under ``-m``). Every other subcommand and ``python -m`` tool (leaderboard, plot,
render, bench, validate, reproduce, fidelity, the validation build / server / probes tools, benchmarks/)
reads its arguments here: ``key=value`` with a fixed set of keys, lists comma-separated, flags ``true`` or
``false``; an unknown key, a missing required one or a value of the wrong type is one ConfigError that
names the tool, the key and the allowed values.
"""

from __future__ import annotations

import math
from typing import Iterable, Mapping

from .task import ConfigError


def parse_options(args: list[str], defaults: Mapping[str, str], tool: str,
                  required: Mapping[str, str] | None = None) -> dict[str, str]:
    """``key=value`` arguments: ``defaults`` updated. ``required`` maps the keys without a default to the
    value shape their message names (``{"prefix": "DIR"}``). An unknown key or a missing required one is a
    ConfigError naming the allowed keys."""
    required = dict(required or {})
    keys = [*required, *defaults]
    out = dict(defaults)
    for a in args:
        k, sep, v = a.partition("=")
        if not sep or k not in keys:
            raise ConfigError(f"{tool}: {a!r} is not allowed; allowed: {', '.join(k + '=' for k in keys)}")
        out[k] = v
    missing = [k for k in required if k not in out]
    if missing:
        raise ConfigError(f"{tool}: missing {missing[0]}={required[missing[0]]}; required: "
                          + ", ".join(f"{k}={v}" for k, v in required.items()))
    return out


def int_or_text(value: str) -> int | str:
    """A tool's option as an int where it is one, else the text as given, so that TaskSpec's own check
    names the field and its allowed values (e.g. ``version=two``)."""
    try:
        return int(value)
    except ValueError:
        return value


def int_option(tool: str, key: str, value: str, lo: int | None = None) -> int:
    """``value`` as an integer >= ``lo``; else a ConfigError naming ``key`` and the allowed values."""
    allowed = "integers" + (f" >= {lo}" if lo is not None else "")
    try:
        v = int(value)
    except ValueError:
        raise ConfigError(f"{tool}: {key}: {value!r} is not allowed; allowed: {allowed}") from None
    if lo is not None and v < lo:
        raise ConfigError(f"{tool}: {key}: {v} is not allowed; allowed: {allowed}")
    return v


def float_option(tool: str, key: str, value: str, above: float | None = None) -> float:
    """``value`` as a finite number > ``above`` (if given); else a ConfigError naming ``key``."""
    allowed = "a finite number" + (f" > {above:g}" if above is not None else "")
    try:
        v = float(value)
    except ValueError:
        v = math.nan
    if not math.isfinite(v) or (above is not None and v <= above):
        raise ConfigError(f"{tool}: {key}: {value!r} is not allowed; allowed: {allowed}")
    return v


def choice_option(tool: str, key: str, value: str, allowed: Iterable[str]) -> str:
    """``value`` if it is one of ``allowed``; else a ConfigError naming ``key`` and the allowed values."""
    allowed = list(allowed)
    if value not in allowed:
        raise ConfigError(f"{tool}: {key}: {value!r} is not allowed; allowed: {', '.join(allowed)}")
    return value


def bool_option(tool: str, key: str, value: str) -> bool:
    """``true`` or ``false``; else a ConfigError naming ``key``."""
    if value not in ("true", "false"):
        raise ConfigError(f"{tool}: {key}: {value!r} is not allowed; allowed: true, false")
    return value == "true"
