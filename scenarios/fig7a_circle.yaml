# The article's Fig. 7a: v0 = 1 V, P1 = P2 = 2 N.  With the literal friction arm
# (1 m) and the exact solver the collar does not move at all.  The article says
# it stops in x and moves slightly in y: set solver: article to see that (y moves
# about 1 mm while x stays stuck).  fig7a_circle_arm_0.3.yaml uses a 0.3 m arm.
description: Fig. 7a, circle input v0 = 1 V, P1 = P2 = 2 N, friction arm 1 m
duration: 4.0
solver: exact
parameters:
  belt_tension_1: 2.0
  belt_tension_2: 2.0
  friction_arm: 1.0
input:
  circle: {amplitude: 1.0, frequency: 0.5}
