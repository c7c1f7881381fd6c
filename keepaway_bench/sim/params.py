"""Server and task parameters as one flat float64 array for the numba kernels (spec §4.1, A.1-A.4).

Every kernel receives ``prm`` and reads it through the integer constants below, which numba
folds at compile time. :func:`build` is the only place where a TaskSpec becomes numbers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the task is read by attribute only: the simulator imports nothing outside sim/
    from ..task import TaskSpec


# --- indices into prm -------------------------------------------------------------------------
N_KEEPERS = 0
N_TAKERS = 1
LENGTH = 2
WIDTH = 3
MODERN = 4  # 0.0 classic, 1.0 modern
BALL_SPEED_MAX = 5
PLAYER_SPEED_MAX = 6
DASH_POWER_MIN = 7
KICK_RAND = 8
TURNOVER_CYCLES = 9
POSSESSION_RADIUS = 10
MAX_EPISODE_CYCLES = 11
SOCCER_ARTIFACTS = 12
BALL_STUCK = 13
HC_HOLD_DISTANCE = 14  # hand-coded policy parameters (§11), used by the native policy path
HC_DIST_WEIGHT = 15
HC_HOLD_SCORE = 16
NOISE = 17  # 1.0; 0.0 switches all physics noise off (the §18 checks)
CONTROLLED_BALL_STOPS = 18
PERCEPTION = 19  # PERCEPTION_FULL, PERCEPTION_UNRESTRICTED or PERCEPTION_NARROW (§7.1)
COMMUNICATION = 20  # 1.0: players say and hear messages (§7.6)
SEE_ALIGNED = 21  # 1.0: every see phase is 0 (§7.2 option see_phase = "aligned")
VERSION = 22  # the dynamics: 0 the spec's, 1 the real server's where measured (TaskSpec.version)
PHYSICS = 23  # PHYSICS_RCSS (the server's step, physics.py) or PHYSICS_PYMUNK (pymunk_physics.py)
N_PARAMS = 24

PERCEPTION_FULL, PERCEPTION_UNRESTRICTED, PERCEPTION_NARROW = 0, 1, 2
PHYSICS_RCSS, PHYSICS_PYMUNK = 0, 1
PHYSICS_CODES = {"rcss": PHYSICS_RCSS, "pymunk": PHYSICS_PYMUNK}
PERCEPTION_CODES = {"full": PERCEPTION_FULL, "unrestricted": PERCEPTION_UNRESTRICTED, "narrow": PERCEPTION_NARROW}

# --- constants shared by both profiles (§4.1) -------------------------------------------------
BALL_SIZE = 0.085
BALL_DECAY = 0.94
BALL_RAND = 0.05
BALL_ACCEL_MAX = 2.7
PLAYER_SIZE = 0.3
PLAYER_DECAY = 0.4
PLAYER_RAND = 0.1
PLAYER_ACCEL_MAX = 1.0
INERTIA_MOMENT = 5.0
KICKABLE_MARGIN = 0.7
KICKABLE_R = PLAYER_SIZE + BALL_SIZE + KICKABLE_MARGIN  # 1.085
KICK_POWER_RATE = 0.027
DASH_POWER_RATE = 0.006
POWER_MAX = 100.0
MOMENT_MAX = 180.0  # turn and turn_neck moments
NECK_MAX = 90.0  # neck angle relative to the body, [-90, 90]
COLLISION_BALL = PLAYER_SIZE + BALL_SIZE  # 0.385
COLLISION_PLAYER = 2 * PLAYER_SIZE  # 0.6
COLLISION_VEL_FACTOR = -0.1
BALL_STUCK_AREA = 3.0
DROP_BALL_TIME = 100
PITCH_HALF_LENGTH = 52.5
PITCH_HALF_WIDTH = 34.0
EFFORT = 1.0  # §4.2: effort is 1 for every player and every cycle

# --- skill settings, keepaway-0.6 compiled defaults (A.3) -------------------------------------
PASS_END_SPEED = 1.2
WHEN_TO_KICK = 0.85
WHEN_TO_TURN_ANGLE = 7.0
INTERCEPT_HORIZON = 30
HOLD_RATIO_KEEPER = 0.7
HOLD_RATIO_TAKER = 0.3
REPOSITION_RATIO = 0.16

# --- perception (§7.3, §7.4; rcssserver defaults) ---------------------------------------------
VISIBLE_ANGLE_NARROW = 90.0  # degrees, the server's normal view width
VISIBLE_DISTANCE = 3.0  # "close" sensing outside the view cone (`narrow`)

PROFILE_VALUES = {
    # ball_speed_max, player_speed_max, min dash power, kick_rand, ball-stuck referee
    "classic": (2.7, 1.2, -100.0, 0.0, 0.0),
    "modern": (3.0, 1.05, 0.0, 0.1, 1.0),
}


def build(
    task: TaskSpec,
    hold_distance: float = 5.0,
    dist_weight: float = 4.0,
    hold_score: float = 90.0,
    noise: bool = True,
) -> np.ndarray:
    """Flat parameter array for ``task``, the hand-coded policy parameters (§11) and the noise switch."""
    prm = np.zeros(N_PARAMS, dtype=np.float64)
    prm[N_KEEPERS] = task.keepers
    prm[N_TAKERS] = task.takers
    prm[LENGTH] = task.length
    prm[WIDTH] = task.width
    bsm, psm, dmin, krand, stuck = PROFILE_VALUES[task.profile]
    prm[MODERN] = 1.0 if task.profile == "modern" else 0.0
    prm[BALL_SPEED_MAX] = bsm
    prm[PLAYER_SPEED_MAX] = psm
    prm[DASH_POWER_MIN] = dmin
    prm[KICK_RAND] = krand
    prm[BALL_STUCK] = stuck
    prm[TURNOVER_CYCLES] = task.turnover_cycles
    prm[POSSESSION_RADIUS] = task.possession_radius
    prm[MAX_EPISODE_CYCLES] = task.max_episode_cycles
    prm[SOCCER_ARTIFACTS] = 1.0 if task.soccer_artifacts else 0.0
    prm[HC_HOLD_DISTANCE] = hold_distance
    prm[HC_DIST_WEIGHT] = dist_weight
    prm[HC_HOLD_SCORE] = hold_score
    prm[NOISE] = 1.0 if noise else 0.0
    prm[CONTROLLED_BALL_STOPS] = 1.0 if task.stops_controlled_ball else 0.0
    prm[PERCEPTION] = PERCEPTION_CODES[task.perception]
    prm[COMMUNICATION] = 1.0 if task.communication else 0.0
    prm[SEE_ALIGNED] = 1.0 if task.see_phase == "aligned" else 0.0
    prm[VERSION] = task.version
    prm[PHYSICS] = PHYSICS_CODES[task.physics]
    return prm
