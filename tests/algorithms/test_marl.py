"""ippo and mappo on the PettingZoo parallel env (algorithms/marl.py): training through the CLI, eval run=,
determinism, the per-keeper SMDP advantages and MAPPO's global state (issue 19)."""

import json

import numpy as np
import pytest

from keepaway_bench.algorithms.marl import IPPO, MAPPO, _Rollout, keeper_nets, sample_actions
from keepaway_bench.cli import main
from keepaway_bench.envs.pettingzoo_env import KeepawayParallelEnv
from keepaway_bench.task import TaskSpec


@pytest.mark.parametrize("name, agents", [("ippo", "independent"), ("mappo", "shared")])
def test_a_multi_agent_learner_trains_evaluates_and_repeats(tmp_path, train_tiny, name, agents):
    runs = [train_tiny(tmp_path / f"run{i}", name, f"agents={agents}", hours=0.02) for i in (0, 1)]
    assert (runs[0] / "episodes.kwy").read_bytes() == (runs[1] / "episodes.kwy").read_bytes()
    meta = json.loads((runs[0] / "run.json").read_text())
    assert meta["status"] == "complete" and meta["algorithm"] == name and meta["decisions"] > 100
    assert main(["eval", f"run={runs[0]}", "episodes=6", "progress=false", f"out={tmp_path / 'eval'}"]) == 0
    assert json.loads((tmp_path / "eval" / "run.json").read_text())["summary"]["episodes"] == 6
    cls = {"ippo": IPPO, "mappo": MAPPO}[name]
    learner = cls.load(runs[0] / "checkpoint", TaskSpec(perception="full"), None)
    assert learner.actor.shared == (agents == "shared") and len(learner.actor.nets) == (1 if agents == "shared" else 3)
    other = train_tiny(tmp_path / "seed1", name, f"agents={agents}", hours=0.02, seed=1)
    assert (other / "episodes.kwy").read_bytes() != (runs[0] / "episodes.kwy").read_bytes()


def test_the_advantages_run_over_each_keepers_own_decisions():
    """Two keepers, interleaved: keeper 0 decides at rows 0, 2, 3 (its transition from 3 ends the episode),
    keeper 1 at rows 1 and 4 (4 still runs when the rollout ends: a value, no advantage of its own)."""
    roll = _Rollout()
    for k in (0, 1, 0, 0, 1):
        roll.add(np.zeros(2, np.float32), np.zeros(2, np.float32), k, 0, 0.0)
    roll.end(0, 1.0, False)
    roll.next[0] = 2
    roll.end(1, 5.0, False)
    roll.next[1] = 4
    roll.end(2, 2.0, False)
    roll.next[2] = 3
    roll.end(3, 3.0, True)
    v = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    gamma, lam = 0.9, 0.5
    idx, adv = roll.advantages(v, np.zeros(0), gamma, lam)
    a3 = 3.0 - 40.0
    a2 = 2.0 + gamma * 40.0 - 30.0 + gamma * lam * a3
    a0 = 1.0 + gamma * 30.0 - 10.0 + gamma * lam * a2
    a1 = 5.0 + gamma * 50.0 - 20.0  # row 4's transition has not ended: its value only
    assert idx.tolist() == [0, 1, 2, 3]
    assert np.allclose(adv, [a0, a1, a2, a3])


def test_a_transition_the_rollout_cut_bootstraps_from_the_waiting_decision():
    roll = _Rollout()
    roll.add(np.zeros(2, np.float32), np.zeros(2, np.float32), 0, 1, 0.0)
    roll.end(0, 4.0, False)
    roll.bootstrap(0, np.ones(2, np.float32), 0)
    idx, adv = roll.advantages(np.array([7.0]), np.array([9.0]), 1.0, 0.9)
    assert idx.tolist() == [0] and np.allclose(adv, [4.0 + 9.0 - 7.0])


@pytest.mark.parametrize("task", [dict(perception="unrestricted"), dict(keepers=4, takers=3, length=30, width=30,
                                                                            perception="narrow")])
def test_the_global_state_is_every_players_true_position_in_the_regions_frame(task):
    env = KeepawayParallelEnv(**task)
    _, infos = env.reset(seed=4)
    for _ in range(30):
        _, _, ended, _, infos = env.step({a: 1 for a in env.agents if infos[a]["deciding"]})
        if all(ended.values()):
            _, infos = env.reset()
    w = env._field.game.world
    n, m, size = env.task.keepers, env.task.takers, max(env.task.length, env.task.width)
    s = env.state()
    assert s.shape == env.state_space.shape == (2 * (n + m) + 4,) and s.dtype == np.float32
    assert np.allclose(s[:2 * (n + m)], w.players[0, :, :2].ravel() / size)
    assert np.allclose(s[-4:], np.concatenate([w.ball[0, :2] / size, w.ball[0, 2:4]]))


@pytest.mark.parametrize("extra, message", [
    (["agents=crowd"], "agents: 'crowd' is unknown; allowed: independent, shared"),
    (["teammates=handcoded"], "teammates: 'mappo' trains inside its framework"),
    (["algorithm.minibatch_size=0"], "algorithm.minibatch_size: 0 is out of range; allowed: integers > 0"),
    (["algorithm.gae_lambda=2"], "algorithm.gae_lambda: 2 is out of range; allowed: a number in [0, 1]"),
])
def test_bad_mappo_settings_are_one_line_and_write_nothing(tmp_path, capsys, extra, message):
    out = tmp_path / "run"
    assert main(["train", "algorithm=mappo", "budget.sim_hours=0.01", "progress=false", *extra, f"out={out}"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not out.exists()


def test_training_draws_its_actions_from_the_policy_not_its_mode():
    """The collection draws each action (a ProbabilisticActor called outside a collector would take the
    mode: an untrained actor then holds or passes the same way every time), with its log-probability."""
    import torch
    from tensordict.nn import TensorDictModule
    from torchrl.data import Categorical
    from torchrl.modules import ProbabilisticActor

    torch.manual_seed(0)
    net = keeper_nets(13, 3, 3, [16], shared=True)
    actor = ProbabilisticActor(TensorDictModule(net, in_keys=["observation", "keeper"], out_keys=["logits"]),
                               in_keys=["logits"], spec=Categorical(3), return_log_prob=True,
                               distribution_class=torch.distributions.Categorical)
    x = np.full((600, 13), 0.3, dtype=np.float32)
    keepers = np.zeros(600, dtype=np.int64)
    acts, logps = sample_actions(actor, x, keepers)
    probs = torch.softmax(net(torch.from_numpy(x[:1]), torch.tensor([0])), -1)[0].detach().numpy()
    counts = np.bincount(acts, minlength=3) / 600
    assert np.all(np.abs(counts - probs) < 0.07), (counts, probs)
    assert np.allclose(logps, np.log(probs[acts]), atol=1e-5)


def test_mappo_critic_obs_must_be_a_flag(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "algorithm=mappo", "algorithm.critic_obs=maybe", "budget.sim_hours=0.01", "progress=false",
                 f"out={out}"]) == 2
    err = capsys.readouterr().err
    assert "algorithm.critic_obs: 'maybe' is not allowed; allowed: true, false" in err and err.count("\n") == 1
    assert not out.exists()
