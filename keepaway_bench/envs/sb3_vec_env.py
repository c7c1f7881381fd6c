"""Stable-Baselines3 VecEnv over :class:`~keepaway_bench.envs.vector_env.KeepawayVectorEnv`, so SB3
algorithms train on B keepaway fields advanced in one numba call per step."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from ..task import CYCLES_PER_SECOND
from .vector_env import KeepawayVectorEnv


class KeepawaySB3VecEnv(VecEnv):
    """SB3's VecEnv protocol on the batched env: ``dones`` = terminated or truncated; on an episode end
    the returned observation is the next episode's first one and ``infos[i]["terminal_observation"]``
    the ended one's last, with ``infos[i]["TimeLimit.truncated"]`` for a truncation, and
    ``infos[i]["episode"]`` SB3's episode record (``r`` return, ``l`` decisions, ``t`` episode duration
    in seconds), which SB3 logs as ep_rew_mean / ep_len_mean (SB3 conventions).
    ``seed(s)`` seeds the whole batch with s at the next reset (field i = field i of seed s).
    SB3's protocol is the vector env's SAME_STEP autoreset (its default); a NEXT_STEP one is refused."""

    def __init__(self, venv: KeepawayVectorEnv) -> None:
        if not isinstance(venv, KeepawayVectorEnv):
            raise TypeError(f"venv: {type(venv).__name__} is not a KeepawayVectorEnv")
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"venv: autoreset_mode {venv.autoreset_mode} is not allowed; SB3's VecEnv protocol "
                             "needs AutoresetMode.SAME_STEP (KeepawayVectorEnv's default)")
        self.venv = venv
        self.render_mode = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)

    def reset(self) -> VecEnvObs:
        obs, _ = self.venv.reset(seed=self._seeds[0])
        self._reset_seeds()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs).astype(np.int64)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait: step_async was not called")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        infos: list[dict[str, Any]] = []
        for b in range(self.num_envs):
            item = {k: info[k][b] for k in ("cycle", "episode_number", "episode_cycles", "keeper", "elapsed_cycles")}
            if dones[b]:
                final = {k: v[b] for k, v in info["final_info"].items() if not k.startswith("_")}
                item["terminal_observation"] = info["final_obs"][b]
                item["TimeLimit.truncated"] = bool(truncated[b] and not terminated[b])
                item["final_info"] = final
                item["episode"] = {"r": float(self._returns[b]), "l": int(self._lengths[b]),
                                   "t": final["duration"] / CYCLES_PER_SECOND}
                self._returns[b] = 0.0
                self._lengths[b] = 0
            infos.append(item)
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"set_attr: the fields of a KeepawayVectorEnv share one configuration ({attr_name!r})")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        raise AttributeError(f"env_method: {method_name!r} is not available on a batched keepaway env")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> Sequence[bool]:
        return [False] * len(list(self._get_indices(indices)))
