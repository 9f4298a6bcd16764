# The article's Fig. 5: v1 rises at 1 V/s, v2 = 0.  The article's test lets y go
# at v1 = 1.871 V and x at 2.801 V; the exact holding set lets the collar go
# along motor 1's belt direction (1, 1) at 1.4665 V.
description: Fig. 5, ramp on motor 1, v2 = 0, P1 = P2 = 1 N
duration: 4.0
solver: exact
parameters:
  belt_tension_1: 1.0
  belt_tension_2: 1.0
input:
  ramp:
    rate: [1.0, 0.0]      # [V/s]
    start: 0.0            # [s]
    offset: [0.0, 0.0]    # [V]
