"""game.py, the SMDP bookkeeping every interface shares: rewards are cycles since a keeper's own decision
(spec §13), and the agents a run is given are checked."""

import pytest

from keepaway_bench.algorithms.baselines import HandCodedAgent
from keepaway_bench.game import Game
from keepaway_bench.sim.native_policy import POLICY_EXTERNAL
from keepaway_bench.task import TaskSpec


class Recorder:
    """Agent that records its calls and holds."""

    def __init__(self, log, k):
        self.log, self.k = log, k

    def start_episode(self, obs):
        self.log.append(("start", self.k, None, obs.shape))
        return 0

    def step(self, reward, obs):
        self.log.append(("step", self.k, reward, obs.shape))
        return 0

    def end_episode(self, reward):
        self.log.append(("end", self.k, reward, None))


def test_agent_protocol_rewards_are_cycles_since_own_decision():
    task = TaskSpec()
    log = []
    agents = [[Recorder(log, k) for k in range(3)]]
    game = Game(task, 2)
    eps = []
    game.run(agents, POLICY_EXTERNAL, lambda ep: (eps.append(ep), len(eps) < 3)[1])
    assert all(e[3] == (13,) for e in log if e[0] != "end")
    # every keeper that started an episode ends it exactly once per episode; rewards are positive cycles
    for k in range(3):
        seq = [e[0] for e in log if e[1] == k]
        starts, ends = seq.count("start"), seq.count("end")
        assert starts == ends
        assert all(e[2] >= 1 for e in log if e[1] == k and e[0] in ("step", "end"))
    # the sum of one keeper's rewards in an episode = end cycle - its first decision cycle <= duration
    total = {}
    for e in log:
        if e[0] in ("step", "end"):
            total[e[1]] = total.get(e[1], 0) + e[2]
    assert sum(ep.duration for ep in eps) >= max(total.values())


def test_game_refuses_missing_or_wrong_number_of_agents():
    game = Game(TaskSpec(), 0)
    with pytest.raises(ValueError, match="agents: expected 1 sequence"):
        game.run(None, POLICY_EXTERNAL, lambda ep: False)
    with pytest.raises(ValueError, match="of 3 agents"):
        game.run([[HandCodedAgent(3, 2)] * 2], POLICY_EXTERNAL, lambda ep: False)


def test_agent_returning_a_bad_action_is_named():
    class Bad(HandCodedAgent):
        def start_episode(self, obs):
            return 7

    with pytest.raises(ValueError, match="action: 7 from the agent of keeper"):
        Game(TaskSpec(), 0).run([[Bad(3, 2) for _ in range(3)]], POLICY_EXTERNAL, lambda ep: True)
