"""Bad input is refused in one line before anything runs (issue 14): keys Hydra's ``+key=`` would add."""

from __future__ import annotations

import pytest

from keepaway_bench.cli import main
from keepaway_bench.experiment.config import compose_config
from keepaway_bench.task import ConfigError


@pytest.mark.parametrize("config_name, override, name", [
    ("eval", "+episods=10", "episods"),
    ("eval", "+task.lenght=30", "task.lenght"),
    ("train", "+budget.hours=3", "budget.hours"),
    ("tune", "+grid.hold=[1]", "grid.hold"),
])
def test_added_keys_are_refused(config_name: str, override: str, name: str) -> None:
    with pytest.raises(ConfigError, match=rf"^{name}: unknown option; allowed: "):
        compose_config(config_name, [override])


def test_added_key_on_the_command_line_writes_nothing(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["eval", "+episods=10", "episodes=2", f"out={out}", "progress=false"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [err[0]] and err[0].startswith("error: episods: unknown option; allowed: task, algorithm, episodes")
    assert not out.exists()


def test_known_keys_and_studies_still_compose() -> None:
    assert compose_config("eval", ["episodes=3"])["episodes"] == 3
    assert compose_config("train", ["+study=vision"])["budget"]["sim_hours"] == 40
