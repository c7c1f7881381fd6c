"""TaskSpec: what one keepaway configuration is (spec §3.1, §6, Appendix A.1).

A TaskSpec is validated on construction; a bad value raises :class:`ConfigError`
with a one-line message naming the field and the allowed values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from importlib import resources
from typing import Any

PROFILES = ("classic", "modern")
PERCEPTIONS = ("full", "unrestricted", "narrow")
SEE_PHASES = ("random", "aligned")
VERSIONS = (0, 1)  # the dynamics (TaskSpec.version)
PHYSICS_BACKENDS = ("rcss", "pymunk")
# pymunk's rigid contacts (docs/physics.md): the restitution and the Coulomb friction of every contact
# between two objects; modelling choices, not measurements
CONTACT_DEFAULTS = {"contact_elasticity": 0.1, "contact_friction": 0.5}
CYCLES_PER_SECOND = 10  # one server cycle is 100 ms (§2.3): an episode of d cycles lasts d / CYCLES_PER_SECOND s
CYCLES_PER_HOUR = 36000  # one simulated hour (§3.2)
# the pitch (spec §2.1: |x| <= 52.5, |y| <= 34): a larger region has play the skills cannot follow off the
# pitch, and takers that need a run across the whole region for each episode (1e9 m: ~28 000 simulated hours)
PITCH_LENGTH, PITCH_WIDTH = 105.0, 68.0


class ConfigError(ValueError):
    """A configuration value is invalid. The message is one line naming the field."""


def _fmt_len(x: float) -> str:
    """Region length as the .kwy header writes it: integers without a decimal point (§14.1)."""
    return str(int(x)) if float(x).is_integer() else repr(float(x))


@dataclass(frozen=True)
class TaskSpec:
    """One keepaway configuration.

    keepers, takers: n >= 3, m >= 2 (§3.1). length, width: region in metres, > 8 (§3.1) and within the
        pitch (length <= 105, width <= 68).
    profile: physics profile `modern` (default: rcssserver 19's parameters) or `classic` (rcssserver
        9.4.5-era parameters, the paper-era profile; not validated against a real server) (§4.1).
    perception: `unrestricted` (default: 360-degree noisy vision), `narrow` (90-degree cone with
        close sensing and neck control) or `full` (exact state every cycle) (§7.1).
    communication: players say and hear one message per cycle in the noisy modes (§7.6).
    see_phase: `random` (each player's see phase drawn at reset) or `aligned` (all 0) (§7.2).
    turnover_cycles, possession_radius: the keepaway referee (§6.1, §6.4).
    max_episode_cycles: optional truncation, 0 = off (§3.2).
    soccer_artifacts: reproduce the UvA soccer heuristics (§17, Q13).
    controlled_ball_stops: project rule for `full` perception (docs/fidelity.md 5.11): a player without
        the ball acts on a ball that an opponent has within kickable distance as stopped. The noisy
        modes have the same rule in their world model (§7.5), so the switch only acts in `full`; false
        with another mode is refused, as are communication=false and see_phase=aligned with `full`.
        None (the default): the version's own value, :attr:`stops_controlled_ball`: on in version 0,
        off in version 1 (the real player acts on the exact, moving ball under full state;
        docs/fidelity.md 6). True or false overrides it.
    version: the dynamics. 1 (default, with profile `modern` the validated configuration): the mechanisms
        measured on rcssserver 19 with the keepaway-0.6 players replace the spec's (docs/fidelity.md lists
        each change and its evidence; version 1 may still change until issue 16 is closed). 0: as the spec
        gives them, before the comparison with the real server (every result committed before the default
        changed, the `-v0` env ids). The configuration name ends in `/v1` for version 1.
    physics: the step that moves the objects. `rcss` (default): the soccer server's (§5: decay, noise,
        overlaps pushed apart and velocities times -0.1). `pymunk`: the same commands, speed caps, noise
        and decay, but objects move in a pymunk (Chipmunk) space and overlaps are rigid contacts between
        circles with the server's sizes and masses in proportion to their areas (docs/physics.md). The
        players' skills still predict with the server's model. The configuration name ends in `/pymunk`.
    contact_elasticity, contact_friction: the restitution and the friction of pymunk's contacts, null
        for the defaults (0.1 and 0.5; docs/physics.md); only with physics=pymunk.
    """

    keepers: int = 3
    takers: int = 2
    length: float = 20.0
    width: float = 20.0
    profile: str = "modern"
    perception: str = "unrestricted"
    turnover_cycles: int = 4
    possession_radius: float = 1.085
    max_episode_cycles: int = 0
    soccer_artifacts: bool = True
    controlled_ball_stops: bool | None = None
    communication: bool = True
    see_phase: str = "random"
    version: int = 1
    physics: str = "rcss"
    contact_elasticity: float | None = None
    contact_friction: float | None = None

    def __post_init__(self) -> None:
        _check_int("task.keepers", self.keepers, 3, 11)
        _check_int("task.takers", self.takers, 2, 11)
        for name, most in (("length", PITCH_LENGTH), ("width", PITCH_WIDTH)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 8 < v <= most:
                raise ConfigError(f"task.{name}: {v!r} is not allowed; allowed: a number in (8, {most:g}] metres "
                                  f"(the ball starts 4 m in from a corner; the region lies on the "
                                  f"{PITCH_LENGTH:g} x {PITCH_WIDTH:g} m pitch)")
            object.__setattr__(self, name, float(v))
        if self.profile not in PROFILES:
            raise ConfigError(f"task.profile: {self.profile!r} is unknown; allowed: {', '.join(PROFILES)}")
        if self.perception not in PERCEPTIONS:
            raise ConfigError(f"task.perception: {self.perception!r} is unknown; allowed: {', '.join(PERCEPTIONS)}")
        if self.see_phase not in SEE_PHASES:
            raise ConfigError(f"task.see_phase: {self.see_phase!r} is unknown; allowed: {', '.join(SEE_PHASES)}")
        if isinstance(self.version, bool) or self.version not in VERSIONS:
            raise ConfigError(f"task.version: {self.version!r} is unknown; allowed: {', '.join(map(str, VERSIONS))}")
        if self.physics not in PHYSICS_BACKENDS:
            raise ConfigError(f"task.physics: {self.physics!r} is unknown; allowed: {', '.join(PHYSICS_BACKENDS)}")
        for name, (lo, hi) in (("contact_elasticity", (0.0, 1.0)), ("contact_friction", (0.0, 10.0))):
            v = getattr(self, name)
            if v is None:
                continue
            if self.physics != "pymunk":
                raise ConfigError(f"task.{name}: {v!r} acts only with task.physics=pymunk (the server's collisions "
                                  f"push overlaps apart, §5.7); this task has {self.physics!r}")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
                raise ConfigError(f"task.{name}: {v!r} is not allowed; allowed: a number in [{lo:g}, {hi:g}], "
                                  f"or null ({CONTACT_DEFAULTS[name]:g})")
            object.__setattr__(self, name, float(v))
        _check_int("task.turnover_cycles", self.turnover_cycles, 1, 1000)
        r = self.possession_radius
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not (0 < r <= 10):
            raise ConfigError(f"task.possession_radius: {r!r} is not allowed; allowed: a number in (0, 10] metres")
        object.__setattr__(self, "possession_radius", float(r))
        _check_int("task.max_episode_cycles", self.max_episode_cycles, 0, 10**9)
        for name in ("soccer_artifacts", "communication"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"task.{name}: {getattr(self, name)!r} is not allowed; allowed: true, false")
        if self.controlled_ball_stops is not None and not isinstance(self.controlled_ball_stops, bool):
            raise ConfigError(f"task.controlled_ball_stops: {self.controlled_ball_stops!r} is not allowed; "
                              "allowed: true, false, null (the version's own value)")
        # an option that does not act in this perception mode is refused, not ignored
        if self.perception != "full" and self.controlled_ball_stops is False:
            raise ConfigError(f"task.controlled_ball_stops: false acts only with task.perception=full (the noisy "
                              f"modes' world model stops the ball itself, §7.5); this task has {self.perception!r}")
        if self.perception == "full":
            for name, default in (("communication", True), ("see_phase", "random")):
                if getattr(self, name) != default:
                    raise ConfigError(f"task.{name}: {getattr(self, name)!r} acts only in the noisy perception modes "
                                      f"(§7.2, §7.6); with task.perception=full leave it at {default!r}")

    @property
    def stops_controlled_ball(self) -> bool:
        """The acting value of ``controlled_ball_stops``: the explicit one, or with None the version's
        own (on in version 0, off in version 1). It acts only with ``perception="full"``."""
        if self.controlled_ball_stops is None:
            return self.version == 0
        return self.controlled_ball_stops

    @property
    def n_players(self) -> int:
        return self.keepers + self.takers

    @property
    def n_features(self) -> int:
        """Length of the state vector, 4n + 2m - 3 (§10)."""
        return 4 * self.keepers + 2 * self.takers - 3

    @property
    def task_id(self) -> str:
        """Task id of §3.1, e.g. `3v2-20x20`."""
        return f"{self.keepers}v{self.takers}-{_fmt_len(self.length)}x{_fmt_len(self.width)}"

    @property
    def name(self) -> str:
        """Full configuration name of §3.1, e.g. `3v2-20x20/classic/unrestricted` (version 0); `/v1`
        appended for version 1 of the dynamics (the default: `3v2-20x20/modern/unrestricted/v1`), and
        `/pymunk` for the pymunk backend."""
        return (f"{self.task_id}/{self.profile}/{self.perception}" + (f"/v{self.version}" if self.version else "")
                + (f"/{self.physics}" if self.physics != "rcss" else ""))

    def with_physics(self, physics: str) -> "TaskSpec":
        """The same task under another physics backend (a trained policy evaluated under the other one):
        the contact fields are dropped when leaving pymunk, and take their defaults when entering it."""
        if physics not in PHYSICS_BACKENDS:
            raise ConfigError(f"physics: {physics!r} is unknown; allowed: {', '.join(PHYSICS_BACKENDS)}")
        if physics == self.physics:
            return self
        return replace(self, physics=physics, contact_elasticity=None, contact_friction=None)

    def contact(self, name: str) -> float:
        """The acting value of a contact field (``contact_elasticity``, ``contact_friction``) under pymunk:
        the explicit one, or its default (CONTACT_DEFAULTS)."""
        v = getattr(self, name)
        return CONTACT_DEFAULTS[name] if v is None else v

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_mapping(cls, cfg: Any) -> "TaskSpec":
        """Build from a dict or OmegaConf node; unknown keys are refused."""
        if not isinstance(cfg, Mapping):
            raise ConfigError(f"task: {cfg!r} is not allowed; allowed: a task configuration (task=3v2, task=4v3, "
                              "task=5v4, or task.<field>=<value>)")
        data = dict(cfg)
        allowed = {f.name for f in fields(cls)}
        extra = sorted(set(data) - allowed)
        if extra:
            raise ConfigError(f"task.{extra[0]}: unknown field; allowed: {', '.join(sorted(allowed))}")
        return cls(**data)


def _standard_tasks() -> dict[str, tuple[int, int, float]]:
    """configs/task/<name>.yaml's players and square region, read where they are written (the Hydra
    task group; the other fields of those files' tasks are TaskSpec's defaults)."""
    import yaml

    tasks = {}
    for path in sorted(resources.files("keepaway_bench.configs").joinpath("task").iterdir(), key=lambda p: p.name):
        if path.name.endswith(".yaml"):
            data = yaml.safe_load(path.read_text("utf-8"))
            tasks[path.name[:-5]] = (int(data["keepers"]), int(data["takers"]), float(data["length"]))
    return tasks


STANDARD_TASKS = _standard_tasks()
"""The standard tasks of spec §3.1: name -> (keepers, takers, side of the square region in m)."""

ENV_VERSIONS = {"v0": {"profile": "classic", "version": 0}, "v1": {"profile": "modern", "version": 1}}
"""The dynamics of each env-id suffix, as TaskSpec fields (:func:`env_version` gives a task's suffix):
v0, the pre-validation dynamics with the classic profile; v1, the real server's mechanisms (version 1)
with the modern profile (rcssserver 19's parameters). Both fields are explicit, so that a change of
TaskSpec's defaults cannot move an id."""

ENV_IDS = {f"keepaway_bench/Keepaway-{name}-{suffix}": {"keepers": n, "takers": m, "length": size, "width": size,
                                                        **dynamics}
           for suffix, dynamics in ENV_VERSIONS.items() for name, (n, m, size) in STANDARD_TASKS.items()}
"""The registered gymnasium ids -> the KeepawayEnv keywords (TaskSpec fields) they stand for."""


def env_version(task: TaskSpec | int) -> str:
    """The gymnasium-style id suffix of a task's dynamics (a TaskSpec, or its ``version``): ``"v0"`` for
    version 0, ``"v1"`` for version 1: the ``keepaway_bench/Keepaway-<n>v<m>-v<k>`` ids, run.json's
    ``env_version`` and the leaderboard's ``env`` column."""
    version = task if isinstance(task, int) else task.version
    return f"v{version}"


def _check_int(name: str, v: Any, lo: int, hi: int) -> None:
    if isinstance(v, bool) or not isinstance(v, int) or not (lo <= v <= hi):
        raise ConfigError(f"{name}: {v!r} is out of range; allowed: integers {lo}..{hi}")
