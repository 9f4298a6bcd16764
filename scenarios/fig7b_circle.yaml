# The article's Fig. 7b: v0 = 1 V, P1 = P2 = 3 N: the inputs stay inside the dead
# zone and the collar never moves.
description: Fig. 7b, circle input v0 = 1 V, P1 = P2 = 3 N
duration: 4.0
solver: exact
parameters:
  belt_tension_1: 3.0
  belt_tension_2: 3.0
input:
  circle: {amplitude: 1.0, frequency: 0.5}
