# The article's Fig. 6: v1 = v0 cos(2 pi f t), v2 = v0 sin(2 pi f t), v0 = 2 V,
# P1 = P2 = 1 N.  The torques leave the dead zone (x by 1%): the collar moves.
# The article gives no frequency; 0.5 Hz is this project's choice.
description: Fig. 6, circle input v0 = 2 V, P1 = P2 = 1 N
duration: 4.0
solver: exact
parameters:
  belt_tension_1: 1.0
  belt_tension_2: 1.0
input:
  circle: {amplitude: 2.0, frequency: 0.5, phase: 0.0}
