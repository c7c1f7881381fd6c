"""The pre-validation dynamics stay reproducible (issue 16): the episodes recorded in tests/data/v0_episodes.json
before any change made to match the real server must come out of the simulator unchanged under version 0 of
the dynamics (TaskSpec.version), for both profiles, every perception mode and the three benchmark policies.
The log must never be re-recorded.

Recorded at commit deb1c7d (2026-12-18, before any change of the dynamics) with ``python -c "import tests.test_v0_dynamics as t; t.record()"``.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from keepaway_bench.algorithms.baselines import HandCodedAgent
from keepaway_bench.sim.native_policy import POLICY_ALWAYS_HOLD, POLICY_HANDCODED, POLICY_RANDOM
from keepaway_bench.experiment.evaluate import play_fields
from keepaway_bench.sim import params as prm_mod
from keepaway_bench.task import TaskSpec

LOG = Path(__file__).parents[1] / "data" / "v0_episodes.json"
POLICIES = {"random": POLICY_RANDOM, "always_hold": POLICY_ALWAYS_HOLD, "handcoded": POLICY_HANDCODED}
CASES = [(profile, perception, policy) for profile in ("classic", "modern")
         for perception in ("full", "unrestricted", "narrow") for policy in POLICIES]
SEED, EPISODES, FIELDS = 7, 24, 4


def _episodes(profile: str, perception: str, policy: str) -> list[list[list]]:
    task = TaskSpec(profile=profile, perception=perception, version=0)
    kw = HandCodedAgent(task.keepers, task.takers).native_params() if policy == "handcoded" else {}
    fields = play_fields(task, SEED, EPISODES, FIELDS, policy=POLICIES[policy], prm=prm_mod.build(task, **kw))
    return [[[e.start, e.end, e.reason] for e in f] for f in fields]


def record() -> None:
    """Write the log (only ever before the first change of the dynamics)."""
    LOG.write_text(json.dumps({f"{a}/{b}/{c}": _episodes(a, b, c) for a, b, c in CASES}) + "\n")


@pytest.mark.parametrize("profile, perception, policy", CASES)
def test_v0_episodes_are_unchanged(profile, perception, policy):
    want = json.loads(LOG.read_text())[f"{profile}/{perception}/{policy}"]
    assert _episodes(profile, perception, policy) == want
