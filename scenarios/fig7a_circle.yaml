# The article's Fig. 7a: v0 = 1 V, P1 = P2 = 2 N.  With the literal friction arm
# (1 m) the collar does not move at all, under either solver.  The article says
# it stops in x and moves in y: fig7a_circle_arm_0.3.yaml shows that with a 0.3 m
# arm and the article's solver.
description: Fig. 7a, circle input v0 = 1 V, P1 = P2 = 2 N, friction arm 1 m
duration: 4.0
solver: exact
parameters:
  belt_tension_1: 2.0
  belt_tension_2: 2.0
  friction_arm: 1.0
input:
  circle: {amplitude: 1.0, frequency: 0.5}
