"""The pymunk physics backend (task.physics=pymunk; docs/physics.md): the objects of each field move
in their own pymunk (Chipmunk 7) space, with rigid contacts instead of the server's push-apart (§5.7).

One cycle of a field under this backend (engine.run_field stops the field with EV_PHYSICS in between):

1. ``physics.accelerate`` (compiled, shared with `rcss`): the commands' kick impulse on the ball and the
   dashes' accelerations, as the server computes them (kick-power model, §5.3; dash, §5.4), then the
   speed caps and the velocity noise: the velocity each object moves with this cycle (§5.6).
2. :meth:`PymunkFields.step`: the space takes those velocities and positions and advances one cycle in
   ``SUBSTEPS`` equal steps. Without contacts this moves every object by exactly its velocity, as the
   server does; with contacts Chipmunk's impulse solver changes the velocities (elasticity, friction).
3. ``physics.decay_velocities`` (compiled): every velocity times its decay (0.94, 0.4), once per cycle.

Bodies are circles with the server's sizes (ball 0.085 m, player 0.3 m) and masses in proportion to
their areas (player 1, ball (0.085 / 0.3)^2), with infinite moments of inertia: nothing spins, as
nothing spins in the server; a player's body direction is the server's, not the pymunk body's angle.

A field's space is rebuilt at every episode start and whenever its state is saved or restored
(:meth:`PymunkFields.rebuild`), so an episode's dynamics depend only on the state arrays of the World:
Chipmunk's contact cache and spatial index carry nothing from one episode into the next, and a
checkpoint continues exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch

from .params import BALL_SIZE, PLAYER_SIZE

SUBSTEPS = 10  # Chipmunk steps per cycle: a ball at its top speed (3 m) moves 0.3 m per step
COLLISION_SLOP = 1e-3  # m of overlap Chipmunk leaves uncorrected (its default, 0.1, is a third of a player)
PLAYER_MASS = 1.0
BALL_MASS = PLAYER_MASS * (BALL_SIZE / PLAYER_SIZE) ** 2  # the same density as a player


class PymunkFields:
    """One pymunk space per field of a World: B fields of P players and the ball.

    elasticity, friction: the restitution and friction of every contact (TaskSpec.contact_elasticity,
    contact_friction). Chipmunk multiplies the two shapes' values, so each shape has the square root.
    collisions: False puts every shape in a collision group of its own (no contacts at all), for the
    test that the backend moves objects as the server does (tests/sim/test_pymunk_physics.py).
    """

    def __init__(self, B: int, P: int, elasticity: float, friction: float, collisions: bool = True) -> None:
        self.P = P
        self.elasticity = float(elasticity)
        self.friction = float(friction)
        self.collisions = collisions
        self._fields = pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.VELOCITY
        self._io = np.zeros((B, P + 1, 4))  # per field: ball, then players; x, y, vx, vy
        self._put = []  # per field: a pymunk batch buffer over its row of _io (written into the space)
        for b in range(B):
            buf = pymunk.batch.Buffer()
            buf.set_float_buf(self._io[b].reshape(-1))
            self._put.append(buf)
        self._get = pymunk.batch.Buffer()  # read back into a buffer of its own (pymunk reallocates it)
        self.spaces = [self._new_space() for _ in range(B)]

    def _new_space(self):
        space = pymunk.Space()
        space.collision_slop = COLLISION_SLOP
        e, f = math.sqrt(self.elasticity), math.sqrt(self.friction)
        for i in range(self.P + 1):
            body = pymunk.Body(BALL_MASS if i == 0 else PLAYER_MASS, math.inf)
            shape = pymunk.Circle(body, BALL_SIZE if i == 0 else PLAYER_SIZE)
            shape.elasticity = e
            shape.friction = f
            if not self.collisions:
                shape.filter = pymunk.ShapeFilter(group=i + 1, categories=0, mask=0)
            space.add(body, shape)
        return space

    def rebuild(self, b: int) -> None:
        """A fresh space for field b (module docstring): its bodies take the World's state at the next step."""
        self.spaces[b] = self._new_space()

    def step(self, b: int, players: np.ndarray, ball: np.ndarray) -> None:
        """Move field b's objects one cycle (module docstring, step 2), in place: players (P, >= 4) and
        ball (4,) hold the positions and this cycle's velocities before, the new ones after."""
        io = self._io[b]
        io[0] = ball[:4]
        io[1:] = players[:, :4]
        space = self.spaces[b]
        pymunk.batch.set_space_bodies(space, self._fields, self._put[b])
        dt = 1.0 / SUBSTEPS
        for _ in range(SUBSTEPS):
            space.step(dt)
        get = self._get
        get.clear()
        pymunk.batch.get_space_bodies(space, self._fields, get)
        out = np.frombuffer(get.float_buf()).reshape(self.P + 1, 4)
        ball[:4] = out[0]
        players[:, :4] = out[1:]
