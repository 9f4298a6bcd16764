# The article's Fig. 4: piecewise rectangular voltages, every piece outside the
# article's dead zone (|v1 + v2| > 2.801 V and |v1 - v2| > 1.871 V at P1 = P2 = 1 N),
# then zero: the collar moves, then friction stops it.
description: Fig. 4, piecewise rectangular input, P1 = P2 = 1 N
duration: 5.0
solver: exact
parameters:
  belt_tension_1: 1.0
  belt_tension_2: 1.0
initial: {x: 0.0, y: 0.0}
input:
  rectangular:
    # [t_start [s], v1 [V], v2 [V]]
    steps:
      - [0.0, 3.0, 0.5]
      - [1.0, 0.5, 3.0]
      - [2.0, -3.0, -0.5]
      - [3.0, -0.5, -3.0]
      - [4.0, 0.0, 0.0]
