# Fig. 7a with a friction arm of 0.3 m (inside the range where the article's
# per-axis bounds hold x and not y) and the article's solver: x stays stuck
# while y slides, the article's description.  With solver: exact both move (once
# y slides, the u and w pulls on x cancel and c_x alone cannot hold x).
description: Fig. 7a, circle input v0 = 1 V, P1 = P2 = 2 N, friction arm 0.3 m, article solver
duration: 4.0
solver: article
parameters:
  belt_tension_1: 2.0
  belt_tension_2: 2.0
  friction_arm: 0.3
input:
  circle: {amplitude: 1.0, frequency: 0.5}
