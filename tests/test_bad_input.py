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


def test_readme_sb3_ppo_snippet_collects_what_it_says() -> None:
    """docs/python.md's SB3 line: PPO collects whole rollouts of n_envs x n_steps, so learn(10_000) with the
    default n_steps=2048 on 64 fields collected 131 072 steps; the line now states 10 240 and does so."""
    import re
    from pathlib import Path

    from stable_baselines3 import PPO

    from keepaway_bench.envs.sb3_vec_env import KeepawaySB3VecEnv
    from keepaway_bench.envs.vector_env import KeepawayVectorEnv

    readme = (Path(__file__).resolve().parents[1] / "docs" / "python.md").read_text()
    line = next(x for x in readme.splitlines() if x.startswith('PPO("MlpPolicy", KeepawaySB3VecEnv('))
    found = re.search(r"KeepawayVectorEnv\((\d+)\)\), n_steps=(\d+)\)\.learn\(([\d_]+)\).* = ([\d ]+) steps", line)
    n_envs, n_steps, total, claimed = (int(g.replace(" ", "")) for g in found.groups())
    model = PPO("MlpPolicy", KeepawaySB3VecEnv(KeepawayVectorEnv(n_envs)), n_steps=n_steps, n_epochs=1,
                device="cpu", seed=0)
    model.learn(total)
    assert model.num_timesteps == claimed == -(-total // (n_envs * n_steps)) * n_envs * n_steps


@pytest.mark.parametrize("kwargs, message", [
    (dict(controlled_ball_stops=False), r"^task.controlled_ball_stops: false acts only with task.perception=full"),
    (dict(perception="narrow", controlled_ball_stops=False), r"^task.controlled_ball_stops: false acts only"),
    (dict(perception="full", communication=False), r"^task.communication: False acts only in the noisy"),
    (dict(perception="full", see_phase="aligned"), r"^task.see_phase: 'aligned' acts only in the noisy"),
])
def test_options_a_perception_mode_cannot_honour_are_refused(kwargs: dict, message: str) -> None:
    """The README's former controlled_ball_stops example printed its number only with task.perception=full and
    silently ignored the switch under the default perception (issue 14)."""
    from keepaway_bench.task import TaskSpec

    with pytest.raises(ConfigError, match=message):
        TaskSpec(**kwargs)
    assert TaskSpec(perception="full", controlled_ball_stops=False).controlled_ball_stops is False
    assert TaskSpec(perception="unrestricted", communication=False, see_phase="aligned").see_phase == "aligned"


def test_controlled_ball_stops_defaults_to_the_versions_own_value() -> None:
    """None (the default) is on in version 0 and off in version 1 (docs/fidelity.md 6: the real player acts
    on the exact, moving ball under full state); an explicit value wins; None is accepted with every mode."""
    from keepaway_bench.sim.params import CONTROLLED_BALL_STOPS, build
    from keepaway_bench.task import TaskSpec

    for perception in ("full", "unrestricted", "narrow"):
        assert TaskSpec(perception=perception, version=0).controlled_ball_stops is None
        assert TaskSpec(perception=perception, version=0).stops_controlled_ball is True
        assert TaskSpec(perception=perception, version=1).stops_controlled_ball is False
    for version in (0, 1):
        assert TaskSpec(perception="full", version=version, controlled_ball_stops=True).stops_controlled_ball is True
        assert TaskSpec(perception="full", version=version, controlled_ball_stops=False).stops_controlled_ball is False
        assert TaskSpec(version=version, controlled_ball_stops=True).stops_controlled_ball is True
    assert build(TaskSpec(perception="full", version=0))[CONTROLLED_BALL_STOPS] == 1.0
    assert build(TaskSpec(perception="full", version=1))[CONTROLLED_BALL_STOPS] == 0.0
    assert build(TaskSpec(perception="full", version=1, controlled_ball_stops=True))[CONTROLLED_BALL_STOPS] == 1.0
    assert compose_config("eval", ["task.controlled_ball_stops=null"])["task"]["controlled_ball_stops"] is None
    with pytest.raises(ConfigError, match=r"^task.controlled_ball_stops: 'yes' is not allowed; allowed: true, false, null"):
        TaskSpec(controlled_ball_stops="yes")


@pytest.mark.parametrize("version", [2, -1, True, "1", 1.5])
def test_an_unknown_dynamics_version_is_refused(version) -> None:
    from keepaway_bench.task import TaskSpec

    with pytest.raises(ConfigError, match=r"^task.version: .* is unknown; allowed: 0, 1$"):
        TaskSpec(version=version)
    assert TaskSpec(profile="classic", version=1).name == "3v2-20x20/classic/unrestricted/v1"
    assert TaskSpec().name == "3v2-20x20/modern/unrestricted/v1"  # the default: profile modern, version 1
    assert TaskSpec(profile="classic", version=0).name == "3v2-20x20/classic/unrestricted"  # the names of every run before it


@pytest.mark.parametrize("args, message", [
    (["eval", "task=null"], "error: task: 'null' is not allowed; allowed: a name from configs/task/"),
    (["train", "algorithm=null"], "error: algorithm: 'null' is not allowed; allowed: a name from configs/algorithm/"),
    (["train", "algorithm=dqn", "algorithm.learning_rate=nan"],
     "error: algorithm.learning_rate: nan is out of range; allowed: finite numbers > 0"),
    (["train", "algorithm=ppo", "algorithm.max_grad_norm=inf"],
     "error: algorithm.max_grad_norm: inf is out of range; allowed: finite numbers > 0"),
    (["train", "algorithm=torchrl_ppo", "algorithm.learning_rate=nan"],
     "error: algorithm.learning_rate: nan is out of range; allowed: finite numbers > 0"),
])
def test_null_groups_and_non_finite_framework_settings_are_one_line(args: list[str], message: str, tmp_path,
                                                                    capsys) -> None:
    """task=null was Hydra's bare ValueError traceback; nan and inf passed the frameworks' `< 0` checks."""
    out = tmp_path / "run"
    assert main([*args, f"out={out}", "progress=false"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(message)
    assert not out.exists()


@pytest.mark.parametrize("kwargs", [dict(teammates="random"), dict(learner=2)])
def test_learner_mode_options_are_refused_in_shared_mode(kwargs: dict) -> None:
    """KeepawayEnv(mode="shared", teammates=...) ignored teammates (every keeper is the agent there)."""
    from keepaway_bench.envs.gym_env import KeepawayEnv

    name = next(iter(kwargs))
    with pytest.raises(ConfigError, match=rf"^{name}: .* is not allowed in mode='shared'"):
        KeepawayEnv(**kwargs)
    assert KeepawayEnv(mode="learner", **kwargs).mode == "learner"
