# always hold the ball, spec §11
name: always_hold
